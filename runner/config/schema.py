"""The experiment config: one frozen dataclass per TOML table.

Every field is declared with its doc, unit and bounds (``meta``); the generic
loader in ``runner.config.loader`` does the checking. Cross-field checks are in
``check()`` methods returning (key, message) pairs, keys relative to the table.
Derived values are properties, never stored.

Network time is the CTRNN's own unit (``ctrnn.dt`` = 0.1 per Euler step);
Santos & Campo 2012, Sect. 2-3 (Eqs. 1-4) and Figs. 1-2.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from ctrnn.settings import ADAPTATION_RULES
from ctrnn.settings import Settings as _CTRNNSettings
from runner.config import loader as _config
from runner.config import sweep as config_sweep
from runner.config.kinds import EPISODE_KINDS, EVOLUTION_KINDS, EXPERIMENTS, SWEEP_KINDS, TABLES
from runner.config.loader import meta
from runner.config.schema_body import Physics
from runner.config.schema_execution import Execution
from runner.config.schema_modulation import CoefSchedule, Modulation, as_schedule, speeds_per_knot
from runner.config.schema_networks import NTU as _NTU
from runner.config.schema_networks import Census, CensusSetting, Fig1, Fig2  # noqa: F401 (re-exported)
from runner.config.schema_perturbation import Perturbation, Robustness
from runner.config.schema_sensors import Feedback, Sensors
from runner.config.strategies import STRATEGIES
from runner.experiments import ignored_keys

_CTRNN_DEFAULTS = _CTRNNSettings()  # ctrnn owns the defaults of dt and coef
MAX_EPISODE_STEPS = 2**30  # physics steps; warm-up and launch bounds add to it in int32
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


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
    sweep_zip: tuple[tuple[str, ...], ...] = field(
        default=(),
        metadata=meta(
            doc="groups of swept keys whose lists are taken together, as one sweep axis, "
            'e.g. [["physics.biped", "ctrnn.n_neurons"]] (the others: cross product)'
        ),
    )
    profile: str = field(
        default="",
        metadata=meta(
            doc="a named reading laid over this file before --set (runner/config/profiles.py): "
            "experiments/profiles/<profile>.toml, e.g. walkable; empty: none"
        ),
    )
    resolved: bool = field(
        default=False,
        compare=False,  # how the file was loaded, not a setting: configs equal either way
        metadata=meta(
            doc="true in a run's config.toml and a champion file (cpg writes it): every value "
            "is final, so the profile it names is a record and is not laid over them again"
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if not _NAME_RE.match(self.name):
            errors.append(("name", f"must be letters, digits, '.', '_' or '-', got {self.name!r}"))
        for i, group in enumerate(self.sweep_zip):
            if len(group) < 2:
                errors.append((f"sweep_zip[{i}]", f"a group needs two keys or more, got {group}"))
        return errors


@dataclass(frozen=True)
class CTRNN:
    """CTRNN parameters (Eq. 1) and the adaptive-bias rule (Eqs. 3-4); which bias variant
    a network uses is its strategy's (``evolution.strategies``, ``runner.evolution.genome``) or the
    study's (Figs. 1-2 and the census compare all three)."""

    n_neurons: int = field(
        default=6,
        metadata=meta(
            doc="neurons per network (kernels unroll over neurons: compile time grows as N^2)",
            ge=1,
            le=16,
        ),
    )
    dt: float = field(default=_CTRNN_DEFAULTS.dt, metadata=meta(doc="Euler step", unit=_NTU, gt=0))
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
    adaptation: str = field(
        default="literal",
        metadata=meta(
            doc="adaptive bias rule: literal (Eq. 4 as printed) or relax",
            choices=ADAPTATION_RULES,
        ),
    )
    coef: float | CoefSchedule = field(
        default=_CTRNN_DEFAULTS.coef,
        metadata=meta(
            doc="bias adaptation rate (Eq. 4), applied per Euler step; or a schedule over "
            "episode time, {times = [0, 4], values = [0.3, 0.6]} "
            "(runner/config/schema_modulation.py)",
            unit="1/step",
            ge=0,
        ),
    )
    clip_bias: bool = field(default=False, metadata=meta(doc="clip adapted biases to +-bias_range"))
    noise_variance: float = field(
        default=0.0, metadata=meta(doc="variance of Gaussian node noise per step", ge=0)
    )
    net_steps: int = field(
        default=1,
        metadata=meta(
            doc="network (Euler) steps per physics step in the evolution's episodes (Sect. 6 "
            "gives one iteration each; 2 runs the rhythm twice as fast against the body)",
            ge=1,
            le=10,
        ),
    )

    @property
    def schedule(self) -> CoefSchedule:
        """coef as a schedule (a number is a one-knot schedule)."""
        return as_schedule(self.coef)

    @property
    def coef0(self) -> float:
        """coef at the episode's start (and of the network-only studies)."""
        return self.schedule.values[0]


@dataclass(frozen=True)
class Evolution:
    """The genetic algorithm (Sect. 6) and the runs of an experiment (Sect. 7.1)."""

    strategies: tuple[str, ...] = field(
        default=tuple(STRATEGIES),
        metadata=meta(doc="genome strategies compared (Sect. 7.1)", choices=STRATEGIES),
    )
    runs: int = field(default=50, metadata=meta(doc="independent GA runs per strategy", ge=1))
    population: int = field(default=100, metadata=meta(doc="individuals per run", ge=2))
    generations: int = field(default=120, metadata=meta(doc="generations per run", ge=1))
    truncation: float = field(
        default=0.25,
        metadata=meta(doc="fraction of best individuals replicated into the next", gt=0, le=1),
    )
    elite: int = field(default=1, metadata=meta(doc="best individuals copied unchanged", ge=0))
    mutation: Literal["gene", "vector"] = field(
        default="gene",
        metadata=meta(
            doc="gene: each gene mutated with mutation_probability; vector: one Gaussian "
            "displacement of the whole genome (Mathayomchan & Beer 2002)"
        ),
    )
    mutation_variance: float = field(
        default=0.05, metadata=meta(doc="variance of the Gaussian displacement (sigma^2)", gt=0)
    )
    mutation_probability: float = field(
        default=0.1,
        metadata=meta(doc="per-gene mutation probability (mutation = gene)", gt=0, le=1),
    )
    bounds: Literal["clip", "reflect"] = field(
        default="reflect", metadata=meta(doc="how mutated genes are kept in [-1, 1]")
    )
    batch_bipeds: int = field(
        default=2400,
        metadata=meta(
            doc="bipeds per kernel launch: the field capacity, kept fixed so that the compiled "
            "kernel is reused (offline cache) whatever the experiment's size",
            ge=1,
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if not self.strategies:
            errors.append(("strategies", "must not be empty"))
        elif len(set(self.strategies)) != len(self.strategies):
            errors.append(("strategies", f"must not repeat, got {list(self.strategies)}"))
        if self.elite >= self.population:
            errors.append(("elite", f"must be < population = {self.population}, got {self.elite}"))
        return errors

    @property
    def n_parents(self) -> int:
        """Individuals replicated into the next generation: round(truncation * population)."""
        return max(1, int(round(self.truncation * self.population)))


@dataclass(frozen=True)
class Fitness:
    """Fitness: distance walked forward in a given time (Sect. 6)."""

    episode: float = field(default=8.0, metadata=meta(doc="evaluated time", unit="s", gt=0))
    warmup_steps: int = field(
        default=100,
        metadata=meta(doc="network steps before it takes the joints (biped held)", ge=0),
    )
    height_lo: float = field(
        default=0.9,
        metadata=meta(doc="episode ends when the COM height falls below this fraction", ge=0),
    )
    height_hi: float = field(
        default=1.1,
        metadata=meta(doc="episode ends when the COM height rises above this fraction", gt=0),
    )
    height_of: Literal["com", "base"] = field(
        default="com",
        metadata=meta(
            doc="whose height the band checks: com (the whole body's centre of mass) or base "
            "(the hip or trunk body's own centre of mass, as ODE's body position)"
        ),
    )
    on_termination: Literal["distance", "zero"] = field(
        default="distance",
        metadata=meta(
            doc="score of an episode ended by the height bounds: the distance walked so far, or 0"
        ),
    )
    kind: Literal["distance", "speed_tracking"] = field(
        default="distance",
        metadata=meta(
            doc="distance: the forward distance walked (Sect. 6); speed_tracking: follow "
            "target_speed through the segments of the ctrnn.coef schedule, score = sum over "
            "segments of v T - |d - v T| (d walked, v T commanded; the commanded distance "
            "when followed exactly)"
        ),
    )
    target_speed: tuple[float, ...] = field(
        default=(),
        metadata=meta(
            doc="speed_tracking: the commanded forward speed in each segment of the ctrnn.coef "
            "schedule, one per knot",
            unit="m/s",
            ge=0,
        ),
    )
    trials: int = field(
        default=1,
        metadata=meta(
            doc="episodes per genome, each under its own draw of the perturbations "
            "(ctrnn.noise_variance, [perturbation]); every genome of a generation gets the same "
            "draws, each generation new ones (runner.evolution.trials)",
            ge=1,
        ),
    )
    aggregate: Literal["mean", "min", "quantile"] = field(
        default="mean",
        metadata=meta(doc="a genome's fitness from its trials' scores: mean, min or quantile"),
    )
    quantile: float = field(
        default=0.25,
        metadata=meta(doc="aggregate = quantile: which quantile of the trials' scores", ge=0, le=1),
    )

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if self.height_hi <= self.height_lo:
            errors.append(
                ("height_hi", f"must be > height_lo = {self.height_lo}, got {self.height_hi}")
            )
        if self.kind == "speed_tracking" and not self.target_speed:
            errors.append(
                ("target_speed", "fitness.kind = 'speed_tracking' needs one speed per knot")
            )
        if self.kind != "speed_tracking" and self.target_speed:
            errors.append(("target_speed", "acts only with fitness.kind = 'speed_tracking'"))
        return errors


@dataclass(frozen=True)
class Coupling:
    """Neuron outputs to joint motors, one neuron per joint (Sect. 5, Fig. 4)."""

    mapping: Literal["velocity", "servo", "servo_stand", "spring"] = field(
        default="servo",
        metadata=meta(
            doc="velocity: target rate = max_velocity (2 o - 1); servo: target angle "
            "lo + o (hi - lo), rate = gain (target - q) clamped to +-max_velocity; "
            "servo_stand: the servo with o = 1/2 at the standing pose (q = 0), linear from "
            "lo to 0 and from 0 to hi; spring: a torsional spring-damper toward the servo's "
            "target angle (stiffness, damping), torque bounded by physics.motor_max_torque"
        ),
    )
    max_velocity: float = field(
        default=6.0, metadata=meta(doc="largest commanded joint rate", unit="rad/s", gt=0)
    )
    gain: float = field(
        default=10.0, metadata=meta(doc="servo gain (mapping = servo)", unit="1/s", gt=0)
    )
    stiffness: float = field(
        default=100.0,
        metadata=meta(doc="spring stiffness (mapping = spring)", unit="N m/rad", gt=0),
    )
    damping: float = field(
        default=1.0,
        metadata=meta(doc="spring damping (mapping = spring)", unit="N m s/rad", ge=0),
    )


@dataclass(frozen=True)
class Analysis:
    """What the paper experiments measure on evolved champions (Sect. 7.1 end, 7.2)."""

    claim: Literal["", "fig6", "fig7", "fig8", "fig9", "fig10", "mass"] = field(
        default="",
        metadata=meta(doc="the paper's claim this run tests (cpg report); empty: none"),
    )
    walker_distance: float = field(
        default=2.0,
        metadata=meta(
            doc="a champion is a walker when its episode runs all of fitness.episode inside "
            "the height band, with walker_steps alternating steps, and walks at least this far",
            unit="m",
            ge=0,
        ),
    )
    walker_steps: int = field(
        default=6,
        metadata=meta(
            doc="alternating steps (touchdowns) a walker needs (runner.measure.gait)", ge=1
        ),
    )
    lunge_distance: float = field(
        default=0.25,
        metadata=meta(
            doc="an episode ended early by the band after at least this far is a lunger, "
            "short of it a faller",
            unit="m",
            ge=0,
        ),
    )
    replay_frames: bool = field(
        default=True,
        metadata=meta(
            doc="replay each point's best champion frame by frame (gait filmstrip, the body's "
            "cycle; costs episode^2 / 2 physics steps)"
        ),
    )
    snapshots: int = field(
        default=8, metadata=meta(doc="poses in a gait filmstrip (Figs. 6-8)", ge=1, le=40)
    )


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration of a run."""

    experiment: Experiment = field(metadata=meta(doc="what to run"))
    ctrnn: CTRNN = field(default_factory=CTRNN, metadata=meta(doc="the networks"))
    fig1: Fig1 = field(default_factory=Fig1, metadata=meta(doc="Fig. 1 study"))
    fig2: Fig2 = field(default_factory=Fig2, metadata=meta(doc="Fig. 2 study"))
    census: Census = field(default_factory=Census, metadata=meta(doc="oscillation census"))
    physics: Physics = field(default_factory=Physics, metadata=meta(doc="body and world"))
    evolution: Evolution = field(default_factory=Evolution, metadata=meta(doc="the GA"))
    fitness: Fitness = field(default_factory=Fitness, metadata=meta(doc="fitness"))
    coupling: Coupling = field(default_factory=Coupling, metadata=meta(doc="neurons to joints"))
    analysis: Analysis = field(
        default_factory=Analysis, metadata=meta(doc="measurements on evolved champions")
    )
    modulation: Modulation = field(
        default_factory=Modulation, metadata=meta(doc="run-time gait modulation study")
    )
    sensors: Sensors = field(
        default_factory=Sensors, metadata=meta(doc="body sensors into the networks (closed loop)")
    )
    perturbation: Perturbation = field(
        default_factory=Perturbation, metadata=meta(doc="body perturbations of each trial")
    )
    robustness: Robustness = field(
        default_factory=Robustness, metadata=meta(doc="how champions' robustness is measured")
    )
    feedback: Feedback = field(
        default_factory=Feedback, metadata=meta(doc="closed-loop vs open-loop study")
    )
    execution: Execution = field(  # where, never what: configs compare equal either way
        default_factory=Execution, compare=False, metadata=meta(doc="where runs are computed")
    )
    sweep: tuple[tuple[str, tuple], ...] = field(
        default=(),
        init=False,
        metadata=meta(
            doc="swept keys and their values, ((dotted key, values), ...) in schema order: "
            "set by the loader from lists given where one value is expected "
            "(runner.config.sweep; sweep_points gives the concrete configs)"
        ),
    )

    @classmethod
    def sweep_refusal(cls, raw: dict) -> str | None:
        """Why the raw config takes no sweep (its kind runs one configuration), or None."""
        experiment = raw.get("experiment")
        kind = experiment.get("kind") if isinstance(experiment, dict) else None
        if isinstance(kind, str) and kind in EXPERIMENTS and kind not in SWEEP_KINDS:
            return f"experiment.kind {kind!r} runs one configuration; sweeps: " + ", ".join(
                SWEEP_KINDS
            )
        return None

    def sweep_groups(self) -> tuple[tuple[str, ...], ...]:
        """Swept keys taken together (``experiment.sweep_zip``)."""
        return self.experiment.sweep_zip

    def check_sweep(self) -> list[tuple[str, str]]:
        """The sweep's own errors (keys are full dotted paths)."""
        swept = dict(self.sweep)
        errors = [
            (k, "cannot be swept")
            for k in swept
            if k.startswith(("experiment.", "execution.")) and k != "experiment.seed"
        ]
        zipped: set[str] = set()
        for i, group in enumerate(self.experiment.sweep_zip):
            for j, key in enumerate(group):
                where = f"experiment.sweep_zip[{i}][{j}]"
                if key not in swept:
                    errors.append((where, f"{key!r} is not swept (give it a list of values)"))
                elif key in zipped:
                    errors.append((where, f"{key!r} is in two groups"))
                zipped.add(key)
            lengths = {k: len(swept[k]) for k in group if k in swept}
            if len(set(lengths.values())) > 1:
                got = ", ".join(f"{k} ({n})" for k, n in lengths.items())
                errors.append((f"experiment.sweep_zip[{i}]", f"lists of unequal length: {got}"))
        for key, values in swept.items():
            if key not in zipped and len(set(values)) != len(values):
                errors.append((key, f"swept values must not repeat, got {_toml(values)}"))
        for i, group in enumerate(self.experiment.sweep_zip):
            rows = list(zip(*(swept[k] for k in group if k in swept), strict=False))
            dup = next((r for j, r in enumerate(rows) if r in rows[:j]), None)
            if dup is not None:
                errors.append((f"experiment.sweep_zip[{i}]", f"values {_toml(dup)} repeat"))
        return errors

    def check(self) -> list[tuple[str, str]]:
        errors = []
        for key in ("fig1", "fig2", "census"):
            window = getattr(self, key).window
            if window < self.ctrnn.dt:
                errors.append(
                    (f"{key}.window", f"must be at least ctrnn.dt = {self.ctrnn.dt}, got {window}")
                )
        if isinstance(self.ctrnn.coef, CoefSchedule) and self.experiment.kind not in EPISODE_KINDS:
            errors.append(
                (
                    "ctrnn.coef",
                    f"a schedule acts in episodes only ({', '.join(EPISODE_KINDS)}); "
                    f"experiment.kind {self.experiment.kind!r} needs a number",
                )
            )
        n_steps = steps(self.fitness.episode, self.physics.dt)
        if self.experiment.kind in EVOLUTION_KINDS and n_steps > MAX_EPISODE_STEPS:
            errors.append(
                (
                    "fitness.episode",
                    f"{n_steps:.3g} physics steps of physics.dt = {self.physics.dt:g} s exceed "
                    f"the episode kernel's {MAX_EPISODE_STEPS:.3g} (its step counter is 32-bit)",
                )
            )
        mismatch = speeds_per_knot(self.fitness.target_speed, self.ctrnn.schedule, "ctrnn.coef")
        if mismatch:
            errors.append(("fitness.target_speed", mismatch))
        has_feet = self.physics.body.has_feet
        for key, message in self.sensors.check_network(self.ctrnn.n_neurons, has_feet):
            errors.append((f"sensors.{key}", message))
        for key, message in self.perturbation.check_episode(self.fitness.episode):
            errors.append((f"perturbation.{key}", message))
        if self.experiment.kind == "feedback":
            for key, message in self.feedback.controller_errors(self.sensors):
                errors.append((f"feedback.{key}", message))
        if self.experiment.kind in EVOLUTION_KINDS and self.ctrnn.n_neurons != (
            self.physics.n_joints
        ):
            errors.append(
                (
                    "ctrnn.n_neurons",
                    f"must equal the joints of physics.biped = {self.physics.biped!r} "
                    f"({self.physics.n_joints}: one neuron per joint), got {self.ctrnn.n_neurons}",
                )
            )
        return errors


def _toml(values: tuple) -> str:
    return _config._toml_value(list(values))


def sweep_points(cfg: Config) -> list[tuple[str, Config]]:
    """(label, concrete config) per point of ``cfg.sweep`` (``runner.config.sweep``);
    ``[("", cfg)]`` when nothing is swept."""
    return config_sweep.points(cfg)


def steps(duration: float, dt: float) -> int:
    """Number of Euler steps of size ``dt`` covering ``duration`` (rounded)."""
    return int(round(duration / dt))


RETIRED = (("physics", "chain_links"),)
"""Keys that configs written by earlier versions (a run's or a champion's config.toml)
hold and that never acted on a body a config can name today: dropped from written
configs (``drop_retired``), unknown keys in any other file."""


def drop_retired(raw: dict) -> None:
    """Remove the ``RETIRED`` keys from ``raw``, a config that a run or ``champion_toml``
    wrote."""
    for table, key in RETIRED:
        if isinstance(raw.get(table), dict):
            raw[table].pop(key, None)


def _prepare(raw: dict, path: Path) -> None:
    experiment = raw.get("experiment")
    if isinstance(experiment, dict) and "name" not in experiment:
        experiment["name"] = path.stem
    if isinstance(experiment, dict) and experiment.get("resolved") is True:
        drop_retired(raw)


def load_config(
    path: str | Path, overrides: list[str] | tuple[str, ...] = (), champion: bool = False
) -> Config:
    """Load and validate an experiment TOML file (raises ``ConfigError``); its
    ``experiment.profile`` (or ``--set experiment.profile=NAME``) is laid over it first
    (``runner.config.profiles``). ``champion``: the file is a champion file
    (``runner.evolution.champions``), a config that ``cpg champion`` wrote, final as a
    resolved one even when written before ``experiment.resolved`` existed (no profile laid
    over it, its ``RETIRED`` keys dropped), plus a ``[champion]`` table that is not the
    config's."""
    from runner.config import profiles

    def prepare(raw: dict, file: Path) -> None:
        if champion:
            raw.pop(CHAMPION_TABLE, None)
            drop_retired(raw)
        _prepare(raw, file)

    layer = None if champion else profiles.apply
    return _config.load(path, Config, overrides, prepare=prepare, layer=layer)


def table_warnings(path: str | Path, cfg: Config, overrides=()) -> list[str]:
    """One line per table that the file (or a --set) gives and ``cfg.experiment.kind``
    does not read (``runner.experiments.TABLES``), and per key it gives that the kind
    does not use (``runner.experiments.IGNORED``): it has no effect. None for a resolved
    config (a run's config.toml holds every table and key)."""
    kind = cfg.experiment.kind
    reads = TABLES.get(kind)
    if cfg.experiment.resolved or reads is None:  # (a kind registered without its tables)
        return []
    raw, _ = _config.read_toml(path)
    set_keys = {o.partition("=")[0].strip() for o in overrides if "." in o}
    given = {k for k, v in raw.items() if isinstance(v, dict)}
    given |= {k.split(".")[0] for k in set_keys}
    tables = [f.name for f in dataclasses.fields(Config) if f.init and f.name != "experiment"]
    lines = [
        f"{path}: warning: [{t}] has no effect on experiment.kind {kind!r} "
        f"(it reads {', '.join(f'[{r}]' for r in reads)})"
        for t in tables
        if t in given and t not in reads
    ]
    # A swept config: a key is unused when no point of the sweep uses it.
    unused = [ignored_keys(kind, point) for _, point in sweep_points(cfg)]
    for key, why in unused[0].items():
        if any(key not in u for u in unused[1:]):
            continue
        table, _, name = key.partition(".")
        if key in set_keys or name in (raw.get(table) or {}):
            lines.append(
                f"{path}: warning: {key} has no effect on experiment.kind {kind!r} ({why})"
            )
    return lines


def same_config(text: str, cfg: Config) -> bool:
    """Whether ``text``, a config once written by ``dump_config`` (a checkpoint's), is
    ``cfg`` under today's schema: keys added since with their defaults count as the same,
    a key since removed or a changed value does not. Its values are taken as final (no
    profile laid over them)."""
    toml = _config.tomllib
    try:
        raw = toml.loads(text)
        drop_retired(raw)
        return _config.build(Config, raw, _config.Source("checkpoint", text, ())) == cfg
    except (toml.TOMLDecodeError, _config.ConfigError):
        return False


def dump_config(cfg: Config) -> str:
    """The resolved config as TOML, marked ``experiment.resolved = true`` (loads back to
    ``cfg`` so marked, its profile not laid again over values that a --set or a sweep
    point may have changed)."""
    final = dataclasses.replace(cfg, experiment=dataclasses.replace(cfg.experiment, resolved=True))
    object.__setattr__(final, "sweep", cfg.sweep)  # not an init field: replace drops it
    return _config.dump_toml(
        final, header="Resolved configuration (every field, defaults included)."
    )


CHAMPION_TABLE = "champion"  # a champion file's table of the network (runner.evolution.champions)
