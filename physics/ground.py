"""The ground: one plane (flat or the paper's slope) or a piecewise-planar profile along x.

The solid ground is the union of up to ``MAX_PLANES`` half-spaces ``n_k . p <= d_k``. Every
plane contains the world's y axis (its normal lies in the x-z plane), so the ground is a
profile along the walking direction x, and each plane's tangents are its own up-the-slope
direction ``t1_k`` and +y. A union of half-spaces is exactly the region under a profile
whose slope never decreases along x (every corner a valley), which is what "flat, then
uphill" is; a ridge (a slope that decreases) is an intersection and is refused.

A point's separation from the ground is ``min_k (n_k . p - d_k)``: exact for a point above
the ground (the distance to a union is the smallest distance to its parts), and for a point
inside it the depth below the nearest surface it must cross. The plane that attains it is
the one its contact pushes along (``physics.contacts``).
"""

from dataclasses import dataclass

import numpy as np

MAX_PLANES = 4


@dataclass(frozen=True)
class Ground:
    """Planes ``n_k . p = d_k`` of a ground profile, listed along +x.

    Attributes:
        slopes_deg: (k,) each plane's slope, degrees, rising along +x.
        offsets: (k,) m, d_k.
    """

    slopes_deg: tuple[float, ...]
    offsets: tuple[float, ...]

    def __post_init__(self):
        k = len(self.slopes_deg)
        if not 1 <= k <= MAX_PLANES or len(self.offsets) != k:
            raise ValueError(f"a ground needs 1 to {MAX_PLANES} planes, each with an offset")
        if any(b < a for a, b in zip(self.slopes_deg, self.slopes_deg[1:], strict=False)):
            raise ValueError(
                "a ground profile's slope must not decrease along x (a ridge is not a union "
                f"of half-spaces): {list(self.slopes_deg)} degrees"
            )

    @classmethod
    def plane(cls, slope_deg: float = 0.0) -> "Ground":
        """One plane through the origin rising along +x by ``slope_deg`` (0: flat)."""
        return cls((float(slope_deg),), (0.0,))

    @classmethod
    def transition(cls, slope_deg: float, x: float) -> "Ground":
        """Flat ground (z = 0) up to ``x`` m, then a slope of ``slope_deg`` (>= 0) rising
        from the line (x, ., 0). A 0 deg slope is the flat plane itself: two coincident
        planes would make every contact point touch the ground twice."""
        if slope_deg < 0.0:
            raise ValueError(f"a flat-to-slope transition needs an uphill slope, got {slope_deg}")
        if slope_deg == 0.0:
            return cls.plane(0.0)
        s = np.deg2rad(slope_deg)
        return cls((0.0, float(slope_deg)), (0.0, float(-np.sin(s) * x)))

    @property
    def n_planes(self) -> int:
        return len(self.slopes_deg)

    def normals(self) -> np.ndarray:
        """(k, 3) unit normals, (-sin s, 0, cos s)."""
        s = np.deg2rad(np.asarray(self.slopes_deg, dtype=np.float64))
        return np.stack([-np.sin(s), np.zeros_like(s), np.cos(s)], axis=1)

    def tangents(self) -> np.ndarray:
        """(k, 3) unit up-the-slope directions, (cos s, 0, sin s)."""
        s = np.deg2rad(np.asarray(self.slopes_deg, dtype=np.float64))
        return np.stack([np.cos(s), np.zeros_like(s), np.sin(s)], axis=1)

    def separation(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(separation (...,) m, plane index (...,)) of world points (..., 3)."""
        d = np.asarray(points, dtype=np.float64) @ self.normals().T - np.asarray(self.offsets)
        k = np.argmin(d, axis=-1)
        return np.take_along_axis(d, k[..., None], axis=-1)[..., 0], k

    def height_of_plane(self, k: int, x: float) -> float:
        """z (m) of plane k at x: n . (x, 0, z) = d  ->  z = (d + sin s x) / cos s."""
        s = np.deg2rad(self.slopes_deg[k])
        return float((self.offsets[k] + np.sin(s) * x) / np.cos(s))

    def slope_at(self, x: float) -> float:
        """Degrees: the slope of the ground at x (of the highest plane there)."""
        z = [self.height_of_plane(k, x) for k in range(self.n_planes)]
        return float(self.slopes_deg[int(np.argmax(z))])

    def height(self, x: float) -> float:
        """Ground height z (m) at x (the profile: the highest plane at x)."""
        return max(self.height_of_plane(k, x) for k in range(self.n_planes))
