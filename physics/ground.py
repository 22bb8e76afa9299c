"""The ground: one plane (flat or the paper's slope), a piecewise-planar profile along x, or
stairs.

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

Stairs (``Stairs``) are not a union of half-spaces: a tread's front edge is a ridge. Their
solid is the flat floor z <= 0 and, for each step i < count, the quarter-space x >= a_i,
z <= h_i (a_i = first + i run, h_i = (i + 1) rise; the top step's tread runs on to
+x). A point meets at most two of its surfaces within a contact margin, so each point is
given two surface slots: slot 0 the tread of its column (the step whose x range holds
it; normal +z), slot 1 the step ahead: its riser (normal -x) while the point is below the
next tread, else that step's edge (normal from the edge to the point: a ridge touched as
a line). A point sunk behind a riser belongs to the column before it when the riser is
the nearer face, so it is pushed back out of the riser, not up onto the tread.

Every ground is given to the kernels the same way (``kernel_values``): a kind (planes or
stairs), the number of surface slots per point, the planes (for stairs the floor, whose
tangent is the walking direction) and the stairs' dimensions.
"""

from dataclasses import dataclass

import numpy as np

MAX_PLANES = 4  # surface slots per contact point: the warm-start rows of a candidate
KIND_PLANES, KIND_STAIRS = 0, 1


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

    def kernel_values(self) -> dict:
        """What ``physics.api.SimParams`` loads for the kernels (module docstring)."""
        k = self.n_planes
        pad = np.zeros((MAX_PLANES - k, 3))
        return dict(
            kind=KIND_PLANES, n_surfaces=k, normals=np.concatenate([self.normals(), pad]),
            tangents=np.concatenate([self.tangents(), pad]),
            offsets=np.array(list(self.offsets) + [0.0] * (MAX_PLANES - k)),
            stairs=(0.0, 0.0, 1.0, 0.0),
        )  # fmt: skip


@dataclass(frozen=True)
class Stairs:
    """Flat ground (z = 0), then ``count`` steps up along +x (module docstring).

    Attributes:
        first: m, x of the first riser (> 0: the biped starts at x = 0 on the floor).
        rise: m, each step's height.
        run: m, each tread's depth (the top tread runs on without end).
        count: number of steps.
    """

    first: float
    rise: float
    run: float
    count: int

    def __post_init__(self):
        if not (self.first > 0 and self.rise > 0 and self.run > 0 and self.count >= 1):
            raise ValueError(
                "stairs need first > 0, rise > 0, run > 0 and count >= 1, got "
                f"{self.first}, {self.rise}, {self.run}, {self.count}"
            )

    def riser_x(self, i):
        """x (m) of step i's riser."""
        return self.first + np.asarray(i) * self.run

    def tread_z(self, i):
        """z (m) of step i's tread (i = -1: the floor)."""
        return (np.asarray(i) + 1.0) * self.rise

    def step_at(self, x) -> np.ndarray:
        """(...,) int: the step whose x range holds x (m) (-1: the floor before them)."""
        return np.clip(
            np.floor((np.asarray(x) - self.first) / self.run), -1, self.count - 1
        ).astype(int)

    def column(self, points: np.ndarray) -> np.ndarray:
        """(...,) int: the step whose tread is slot 0 of each point (-1: the floor)."""
        x, z = points[..., 0], points[..., 2]
        j = self.step_at(x)
        behind = (j >= 0) & (z < self.tread_z(j)) & (x - self.riser_x(j) < self.tread_z(j) - z)
        return j - behind

    def surfaces(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance (..., 2) m, normal (..., 2, 3), active (..., 2) bool) of each point
        to its two surface slots, as the kernels compute them (``physics.contacts``)."""
        p = np.asarray(points, dtype=np.float64)
        x, z = p[..., 0], p[..., 2]
        j = self.column(p)
        dist = np.zeros(p.shape[:-1] + (2,))
        normal = np.zeros(p.shape[:-1] + (2, 3))
        dist[..., 0] = z - self.tread_z(j)
        normal[..., 0, 2] = 1.0
        ax, hz = self.riser_x(j + 1), self.tread_z(j + 1)
        dx, dz = x - ax, z - hz
        r = np.sqrt(dx * dx + dz * dz)
        edge = z >= hz
        safe = np.where(r > 1e-12, r, 1.0)
        dist[..., 1] = np.where(edge, r, ax - x)
        normal[..., 1, 0] = np.where(edge, np.where(r > 1e-12, dx / safe, -np.sqrt(0.5)), -1.0)
        normal[..., 1, 2] = np.where(edge, np.where(r > 1e-12, dz / safe, np.sqrt(0.5)), 0.0)
        active = np.stack([np.ones_like(x, bool), j + 1 < self.count], axis=-1)
        return dist, normal, active

    def separation(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(separation (...,) m, surface slot (...,)) of world points (..., 3)."""
        dist, _, active = self.surfaces(points)
        d = np.where(active, dist, np.inf)
        k = np.argmin(d, axis=-1)
        return np.take_along_axis(d, k[..., None], axis=-1)[..., 0], k

    def height(self, x: float) -> float:
        """Ground height z (m) at x: the tread (or floor) there."""
        return float(self.tread_z(self.step_at(x)))

    def slope_at(self, x: float) -> float:
        """Degrees: 0, the treads' (and the floor's) slope."""
        return 0.0

    def steps_under(self, x) -> np.ndarray:
        """How many steps lie behind x (m): the number of risers passed (0 .. count)."""
        return self.step_at(x) + 1

    def kernel_values(self) -> dict:
        """What ``physics.api.SimParams`` loads for the kernels (module docstring)."""
        out = Ground.plane(0.0).kernel_values()
        out.update(kind=KIND_STAIRS, n_surfaces=2, stairs=(self.first, self.rise, self.run,
                                                            float(self.count)))  # fmt: skip
        return out
