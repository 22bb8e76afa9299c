"""Config tables of the network-only studies (Figs. 1 and 2, the oscillation census):
one frozen dataclass per TOML table, declared as ``runner.config.schema`` declares the others.

Network time is the CTRNN's own unit (``ctrnn.dt`` = 0.1 per Euler step); Santos &
Campo 2012, Sect. 2-3 (Eqs. 1-4) and Figs. 1-2.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from runner.config.kinds import EVOLUTION_KINDS
from runner.config.loader import meta
from runner.config.no_effect import inert_on

NTU = "network time units"
# An evolution reads census.activity_threshold only (its oscillating fraction per generation).
_CENSUS_STUDY = inert_on(
    *EVOLUTION_KINDS, why="a setting of the census study; an evolution reads activity_threshold"
)


@dataclass(frozen=True)
class Fig1:
    """Fig. 1: one network's oscillation from many initial states."""

    n_initial_states: int = field(
        default=50,
        metadata=meta(
            doc="initial neuron states tried",
            ge=1,
            no_effect=[
                inert_on(
                    "fig2_noise",
                    why="Fig. 2 runs the first fig2.runs_per_variance of Fig. 1's initial states",
                )
            ],
        ),
    )
    initial_state_range: float = field(
        default=10.0, metadata=meta(doc="initial states drawn uniformly in +-range", gt=0)
    )
    transient: float = field(
        default=500.0, metadata=meta(doc="simulated before measuring", unit=NTU, ge=0)
    )
    window: float = field(default=100.0, metadata=meta(doc="measured span", unit=NTU, gt=0))
    search_seeds: int = field(
        default=2000, metadata=meta(doc="candidate networks the deterministic search tries", ge=1)
    )
    search_starts: int = field(
        default=10,
        metadata=meta(doc="initial states per candidate in the search's screening pass", ge=1),
    )
    min_attractors: int = field(
        default=3,
        metadata=meta(doc="distinct center-crossing attractors the chosen network needs", ge=1),
    )


@dataclass(frozen=True)
class Fig2:
    """Fig. 2: oscillation under node noise of increasing variance."""

    variances: tuple[float, ...] = field(
        default=(0.0, 0.05, 0.1), metadata=meta(doc="node-noise variances compared", ge=0)
    )
    runs_per_variance: int = field(
        default=5, metadata=meta(doc="independent runs per variance", ge=1)
    )
    transient: float = field(
        default=500.0, metadata=meta(doc="simulated before measuring", unit=NTU, ge=0)
    )
    window: float = field(default=100.0, metadata=meta(doc="measured span", unit=NTU, gt=0))
    period_tolerance: float = field(
        default=0.25,
        metadata=meta(
            doc="a noisy run keeps the limit cycle when its period is within this relative "
            "distance of the noise-free period (and its amplitude at least half)",
            gt=0,
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        return [] if self.variances else [("variances", "must not be empty")]


@dataclass(frozen=True)
class CensusSetting:
    """One network size / time-constant range of the census."""

    n_neurons: int = field(
        metadata=meta(
            doc="neurons per network (kernels unroll over neurons: compile time grows as N^2)",
            ge=1,
            le=16,
        )
    )
    tau_range: tuple[float, float] = field(
        metadata=meta(doc="time constants in [lo, hi]", unit=NTU, gt=0, increasing=True)
    )


@dataclass(frozen=True)
class Census:
    """Census: the fraction of random networks that oscillate, per variant."""

    n_networks: int = field(
        default=10000,
        metadata=meta(doc="random networks per setting", ge=1, no_effect=[_CENSUS_STUDY]),
    )
    n_initial_states: int = field(
        default=10,
        metadata=meta(doc="initial states per network", ge=1, no_effect=[_CENSUS_STUDY]),
    )
    transient: float = field(
        default=500.0,
        metadata=meta(doc="simulated before measuring", unit=NTU, ge=0, no_effect=[_CENSUS_STUDY]),
    )
    window: float = field(
        default=50.0,
        metadata=meta(doc="measured span", unit=NTU, gt=0, no_effect=[_CENSUS_STUDY]),
    )
    activity_threshold: float = field(
        default=0.05,
        metadata=meta(
            doc="summed |change of output| over the window above which a neuron is active",
            ge=0,
        ),
    )
    initial_state_range: float = field(
        default=16.0,
        metadata=meta(
            doc="initial states drawn uniformly in +-range", gt=0, no_effect=[_CENSUS_STUDY]
        ),
    )
    adaptive_initial_bias: Literal["random", "center_crossing"] = field(
        default="random",
        metadata=meta(
            doc="where the adaptive networks' biases start (random: as in the GA)",
            no_effect=[_CENSUS_STUDY],
        ),
    )
    settings: tuple[CensusSetting, ...] = field(
        default=(CensusSetting(5, (0.5, 10.0)), CensusSetting(6, (0.5, 5.0))),
        metadata=meta(
            doc="network settings surveyed, one [[census.settings]] each",
            no_effect=[_CENSUS_STUDY],
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        return [] if self.settings else [("settings", "must not be empty")]
