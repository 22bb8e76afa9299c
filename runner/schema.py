"""The experiment config: one frozen dataclass per TOML table.

Every field is declared with its doc, unit and bounds (``meta``); the generic
loader in ``runner.config`` does the checking. Cross-field checks are in
``check()`` methods returning (key, message) pairs, keys relative to the table.
Derived values are properties, never stored.

Network time is the CTRNN's own unit (``ctrnn.dt`` = 0.1 per Euler step);
Santos & Campo 2012, Sect. 2-3 (Eqs. 1-4) and Figs. 1-2.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from runner import config as _config
from runner.config import meta
from runner.experiments import EXPERIMENTS

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_NTU = "network time units"


@dataclass(frozen=True)
class Experiment:
    """What to run, and the seed everything random derives from."""

    kind: str = field(
        metadata=meta(doc="which experiment to run (runner/experiments)", choices=EXPERIMENTS)
    )
    name: str = field(
        default="",
        metadata=meta(doc="run name, used for the run directory (default: the TOML file's stem)"),
    )
    seed: int = field(default=0, metadata=meta(doc="experiment seed; runs derive theirs", ge=0))
    threads: int = field(default=0, metadata=meta(doc="CPU threads for Taichi, 0 = all", ge=0))

    def check(self) -> list[tuple[str, str]]:
        if not _NAME_RE.match(self.name):
            return [("name", f"must be letters, digits, '.', '_' or '-', got {self.name!r}")]
        return []


@dataclass(frozen=True)
class CTRNN:
    """CTRNN parameters (Eq. 1) and bias variant (Eqs. 2-4)."""

    n_neurons: int = field(default=6, metadata=meta(doc="neurons per network", ge=1, le=32))
    dt: float = field(default=0.1, metadata=meta(doc="Euler step", unit=_NTU, gt=0))
    weight_range: float = field(
        default=16.0, metadata=meta(doc="weights drawn/decoded in +-weight_range", gt=0)
    )
    bias_range: float = field(
        default=16.0, metadata=meta(doc="biases drawn/decoded in +-bias_range", gt=0)
    )
    tau_range: tuple[float, float] = field(
        default=(0.5, 5.0),
        metadata=meta(doc="time constants in [lo, hi]", unit=_NTU, gt=0, increasing=True),
    )
    variant: Literal["plain", "center_crossing", "adaptive"] = field(
        default="adaptive",
        metadata=meta(doc="biases: plain (evolved), center_crossing (Eq. 2), adaptive (Eq. 3/4)"),
    )
    adaptation: Literal["literal", "relax"] = field(
        default="literal",
        metadata=meta(doc="adaptive bias rule: literal (Eq. 4 as printed) or relax"),
    )
    coef: float = field(
        default=0.01, metadata=meta(doc="bias adaptation rate (Eq. 4)", unit=f"1/{_NTU}", ge=0)
    )
    clip_bias: bool = field(default=False, metadata=meta(doc="clip adapted biases to +-bias_range"))
    noise_variance: float = field(
        default=0.0, metadata=meta(doc="variance of Gaussian node noise per step", ge=0)
    )

    @property
    def tau_min(self) -> float:
        return self.tau_range[0]

    @property
    def tau_max(self) -> float:
        return self.tau_range[1]


@dataclass(frozen=True)
class Fig1:
    """Fig. 1: one network's oscillation from many initial states."""

    n_initial_states: int = field(
        default=50, metadata=meta(doc="initial neuron states tried", ge=1)
    )
    initial_state_range: float = field(
        default=10.0, metadata=meta(doc="initial states drawn uniformly in +-range", gt=0)
    )
    transient: float = field(
        default=500.0, metadata=meta(doc="simulated before measuring", unit=_NTU, ge=0)
    )
    window: float = field(default=100.0, metadata=meta(doc="measured span", unit=_NTU, gt=0))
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
        default=500.0, metadata=meta(doc="simulated before measuring", unit=_NTU, ge=0)
    )
    window: float = field(default=100.0, metadata=meta(doc="measured span", unit=_NTU, gt=0))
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

    n_neurons: int = field(metadata=meta(doc="neurons per network", ge=1, le=32))
    tau_range: tuple[float, float] = field(
        metadata=meta(doc="time constants in [lo, hi]", unit=_NTU, gt=0, increasing=True)
    )


@dataclass(frozen=True)
class Census:
    """Census: the fraction of random networks that oscillate, per variant."""

    n_networks: int = field(default=10000, metadata=meta(doc="random networks per setting", ge=1))
    n_initial_states: int = field(default=10, metadata=meta(doc="initial states per network", ge=1))
    transient: float = field(
        default=500.0, metadata=meta(doc="simulated before measuring", unit=_NTU, ge=0)
    )
    window: float = field(default=50.0, metadata=meta(doc="measured span", unit=_NTU, gt=0))
    activity_threshold: float = field(
        default=0.05,
        metadata=meta(
            doc="summed |change of output| over the window above which a neuron is active",
            ge=0,
        ),
    )
    initial_state_range: float = field(
        default=16.0, metadata=meta(doc="initial states drawn uniformly in +-range", gt=0)
    )
    adaptive_initial_bias: Literal["random", "center_crossing"] = field(
        default="random",
        metadata=meta(doc="where the adaptive networks' biases start (random: as in the GA)"),
    )
    settings: tuple[CensusSetting, ...] = field(
        default=(CensusSetting(5, (0.5, 10.0)), CensusSetting(6, (0.5, 5.0))),
        metadata=meta(doc="network settings surveyed, one [[census.settings]] each"),
    )

    def check(self) -> list[tuple[str, str]]:
        return [] if self.settings else [("settings", "must not be empty")]


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration of a run."""

    experiment: Experiment = field(metadata=meta(doc="what to run"))
    ctrnn: CTRNN = field(default_factory=CTRNN, metadata=meta(doc="the networks"))
    fig1: Fig1 = field(default_factory=Fig1, metadata=meta(doc="Fig. 1 study"))
    fig2: Fig2 = field(default_factory=Fig2, metadata=meta(doc="Fig. 2 study"))
    census: Census = field(default_factory=Census, metadata=meta(doc="oscillation census"))

    def check(self) -> list[tuple[str, str]]:
        errors = []
        for key in ("fig1", "fig2", "census"):
            window = getattr(self, key).window
            if window < self.ctrnn.dt:
                errors.append(
                    (f"{key}.window", f"must be at least ctrnn.dt = {self.ctrnn.dt}, got {window}")
                )
        return errors


def steps(duration: float, dt: float) -> int:
    """Number of Euler steps of size ``dt`` covering ``duration`` (rounded)."""
    return int(round(duration / dt))


def _default_name(raw: dict, path: Path) -> None:
    experiment = raw.get("experiment")
    if isinstance(experiment, dict) and "name" not in experiment:
        experiment["name"] = path.stem


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Load and validate an experiment TOML file (raises ``ConfigError``)."""
    return _config.load(path, Config, overrides, prepare=_default_name)


def dump_config(cfg: Config) -> str:
    """The resolved config as TOML (loads back to an equal ``Config``)."""
    return _config.dump_toml(cfg, header="Resolved configuration (every field, defaults included).")
