"""The ``[morphology]`` table: body dimensions as genes beside the network's (issue 25,
the paper's next step, Sect. 8: "cooperative co-evolution between the adaptive networks
and several aspects of the morphology, such as the dimensions of the legs and feet").

With ``mode = "evolved"`` every key of ``evolve`` (a ``[physics]`` dimension of the legs
and feet) is one gene in [-1, 1] at the end of the genome, mapped linearly onto its range
here, and mutated as the network's genes are. Each biped of a batch gets the body its
genes decode to (``physics.api.BipedSim.set_bodies``: one compiled kernel serves every
morphology); its masses and inertias follow from the geometry and ``physics.density``. A
champion's evolved dimensions are written into its ``[physics]`` table (its champion file
and replays show the body it evolved). With ``mode = "fixed"`` (the default) the genome
and the results are exactly those without the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from runner.config.loader import meta
from runner.config.no_effect import inert_with
from runner.config.schema_body import MAX_SOLE_ARC

MORPHOLOGY_KEYS = (
    "foot_segment_length",
    "foot_arc_deg",
    "thigh_length",
    "shank_length",
    "leg_radius",
    "leg_spacing",
)
N_SOLE_ARCS = 6  # physics.model.N_FOOT_BOXES: a sole is 6 arcs long

_FIXED = inert_with("morphology.mode", "fixed", why="no morphology genes (mode = 'fixed')")


def _range(lo: float, hi: float, doc: str, unit: str = "m"):
    return field(
        default=(lo, hi),
        metadata=meta(doc=doc, unit=unit, gt=0, increasing=True, no_effect=[_FIXED]),
    )


@dataclass(frozen=True)
class Morphology:
    """Which body dimensions evolve, and in which ranges."""

    mode: Literal["fixed", "evolved"] = field(
        default="fixed",
        metadata=meta(
            doc="fixed: the [physics] body for every biped; evolved: the keys of evolve are "
            "genes, each biped its own body"
        ),
    )
    evolve: tuple[str, ...] = field(
        default=MORPHOLOGY_KEYS,
        metadata=meta(
            doc="the [physics] dimensions that are genes (one each, in this order after the "
            "network's and the sensors' genes)",
            choices=MORPHOLOGY_KEYS,
            no_effect=[_FIXED],
        ),
    )
    foot_segment_length: tuple[float, float] = _range(
        0.005, 0.15, "range of physics.foot_segment_length (x 6: a 3 to 90 cm sole)"
    )
    foot_arc_deg: tuple[float, float] = _range(
        2.0, 12.0, "range of physics.foot_arc_deg (> 0: a flat sole has other contact points)",
        unit="deg",
    )  # fmt: skip
    thigh_length: tuple[float, float] = _range(0.3, 0.7, "range of physics.thigh_length")
    shank_length: tuple[float, float] = _range(0.3, 0.7, "range of physics.shank_length")
    leg_radius: tuple[float, float] = _range(0.03, 0.07, "range of physics.leg_radius")
    leg_spacing: tuple[float, float] = _range(0.1, 0.4, "range of physics.leg_spacing")

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if len(set(self.evolve)) != len(self.evolve):
            errors.append(("evolve", f"must not repeat, got {list(self.evolve)}"))
        hi = self.foot_segment_length[1]
        if hi > MAX_SOLE_ARC:
            errors.append(
                (
                    "foot_segment_length",
                    f"reaches a {N_SOLE_ARCS * hi:g} m sole ({N_SOLE_ARCS} arcs): at most "
                    f"{MAX_SOLE_ARC:g} per arc (physics.foot_segment_length's bound)",
                )
            )
        for key, limit in (("thigh_length", 1.0), ("shank_length", 1.0), ("leg_spacing", 1.0)):
            if getattr(self, key)[1] > limit:
                errors.append((key, f"must stay within {limit:g} m, got {getattr(self, key)[1]:g}"))
        shortest = min(self.thigh_length[0], self.shank_length[0])
        if self.leg_radius[1] >= shortest:
            errors.append(
                (
                    "leg_radius",
                    f"reaches {self.leg_radius[1]:g} m: a radius must stay below the shortest "
                    f"leg segment ({shortest:g} m)",
                )
            )
        return errors

    @property
    def genes(self) -> tuple[str, ...]:
        """The keys that are genes (none when fixed)."""
        return self.evolve if self.mode == "evolved" else ()

    def n_genes(self) -> int:
        return len(self.genes)

    def encode(self, values) -> np.ndarray:
        """The body genes [n_genes] of dimensions ``values`` (``genes`` order):
        ``decode``'s inverse, to rounding."""
        lo = np.array([getattr(self, k)[0] for k in self.genes])
        hi = np.array([getattr(self, k)[1] for k in self.genes])
        genes = (np.asarray(values, dtype=np.float64) - lo) / (0.5 * (hi - lo)) - 1.0
        return np.clip(genes, -1.0, 1.0)

    def decode(self, genes: np.ndarray) -> np.ndarray:
        """[B, n_genes] body dimensions (``genes`` order) from genes [B, n_genes] in [-1, 1]."""
        genes = np.asarray(genes, dtype=np.float64).reshape(len(genes), self.n_genes())
        lo = np.array([getattr(self, k)[0] for k in self.genes])
        hi = np.array([getattr(self, k)[1] for k in self.genes])
        return lo + (genes + 1.0) * (0.5 * (hi - lo))
