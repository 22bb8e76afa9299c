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

from ctrnn.settings import ADAPTATION_RULES
from ctrnn.settings import Settings as _CTRNNSettings
from runner.config import loader as _config
from runner.config import no_effect, seeds
from runner.config import sweep as config_sweep
from runner.config.kinds import EPISODE_KINDS, EVOLUTION_KINDS, EXPERIMENTS, SWEEP_KINDS, TABLES
from runner.config.loader import meta
from runner.config.no_effect import inert_on, inert_with
from runner.config.schema_body import Physics
from runner.config.schema_evolution import Analysis, Coupling, Evolution, Fitness
from runner.config.schema_execution import Execution
from runner.config.schema_modulation import CoefSchedule, Modulation, as_schedule, speeds_per_knot
from runner.config.schema_morphology import Morphology
from runner.config.schema_networks import NTU as _NTU
from runner.config.schema_networks import Census, CensusSetting, Fig1, Fig2  # noqa: F401 (re-exported)
from runner.config.schema_perturbation import Perturbation, Robustness
from runner.config.schema_sensors import Feedback, Sensors

_CTRNN_DEFAULTS = _CTRNNSettings()  # ctrnn owns the defaults of dt and coef
MAX_EPISODE_STEPS = 2**30  # physics steps; warm-up and launch bounds add to it in int32
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_REPLAYS = "replays of committed champions: nothing is drawn"
_NETWORK_STUDIES = ("fig1_initial_conditions", "fig2_noise", "oscillation_census")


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
    seed: int = field(
        default=0,
        metadata=meta(
            doc="experiment seed; runs derive theirs",
            ge=0,
            no_effect=[inert_on("modulation", why=_REPLAYS)],
        ),
    )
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
            "experiments/profiles/<profile>.toml, e.g. walkable; empty: none",
            no_effect=[
                inert_on(
                    "modulation",
                    why="the champion files bring their resolved configs; no profile is laid "
                    "over them",
                )
            ],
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
            no_effect=[
                inert_on("oscillation_census", why="each census.settings entry gives its n_neurons")
            ],
        ),
    )
    dt: float = field(default=_CTRNN_DEFAULTS.dt, metadata=meta(doc="Euler step", unit=_NTU, gt=0))
    weight_range: float = field(
        default=16.0, metadata=meta(doc="weights drawn/decoded in +-weight_range", gt=0)
    )
    bias_range: float = field(
        default=16.0,
        metadata=meta(
            doc="biases drawn/decoded in +-bias_range",
            gt=0,
            no_effect=[
                inert_with(
                    "ctrnn.clip_bias",
                    False,
                    kinds=("fig1_initial_conditions", "fig2_noise"),
                    why="the biases come from Eq. 2; the range clips them only with "
                    "ctrnn.clip_bias",
                )
            ],
        ),
    )
    tau_range: tuple[float, float] = field(
        default=(0.5, 5.0),
        metadata=meta(
            doc="time constants in [lo, hi]",
            unit=_NTU,
            gt=0,
            increasing=True,
            no_effect=[
                inert_on("oscillation_census", why="each census.settings entry gives its tau_range")
            ],
        ),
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
        default=0.0,
        metadata=meta(
            doc="variance of Gaussian node noise per step",
            ge=0,
            no_effect=[
                inert_on(
                    "fig1_initial_conditions", why="Fig. 1 is noise-free; fig2_noise adds the noise"
                ),
                inert_on("fig2_noise", why="fig2.variances gives the noise"),
                inert_on("oscillation_census", why="the census is noise-free"),
            ],
        ),
    )
    net_steps: int = field(
        default=1,
        metadata=meta(
            doc="network (Euler) steps per physics step in the evolution's episodes (Sect. 6 "
            "gives one iteration each; 2 runs the rhythm twice as fast against the body)",
            ge=1,
            le=10,
            no_effect=[
                inert_on(*_NETWORK_STUDIES, why="CTRNN steps per physics step: an episode setting")
            ],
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
    morphology: Morphology = field(
        default_factory=Morphology, metadata=meta(doc="body dimensions as genes (co-evolution)")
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
        # the files a config names, checked in experiment files only: a record (a run's
        # config.toml, a champion file) replays without its seeds and study inputs
        if self.experiment.kind in EVOLUTION_KINDS and not self.experiment.resolved:
            errors += [(f"evolution.{k}", m) for k, m in seeds.seed_errors(self)]
        if self.experiment.kind == "modulation" and not self.experiment.resolved:
            errors += [(f"modulation.{k}", m) for k, m in self.modulation.missing_champions()]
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
    return _config.toml_value(list(values))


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


CHAMPION_TABLE = seeds.CHAMPION_TABLE  # a champion file's table of the network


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
    does not read (``runner.config.kinds.TABLES``), and per key it gives that has no effect
    under ``cfg`` (the ``no_effect`` declarations of the fields, ``runner.config.no_effect``).
    None for a resolved config (a run's config.toml holds every table and key)."""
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
    points = [point for _, point in sweep_points(cfg)]
    declared = no_effect.declarations(Config, ("experiment", *reads))
    for key, reason in no_effect.unused(points, declared).items():
        table, _, name = key.partition(".")
        if key in set_keys or name in (raw.get(table) or {}):
            lines.append(f"{path}: warning: {key} has no effect{reason}")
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
