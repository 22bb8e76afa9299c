"""The config tables of the evolution kinds: the genetic algorithm (``[evolution]``), its
fitness (``[fitness]``), the neurons-to-joints coupling (``[coupling]``) and what is
measured on the champions (``[analysis]``); Santos & Campo 2012, Sect. 5-7. Declared as
``runner.config.schema`` declares the others, which assembles them into ``Config``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from runner.config.loader import meta
from runner.config.no_effect import acts_only_with, inert_on, inert_with
from runner.config.strategies import STRATEGIES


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
        metadata=meta(
            doc="per-gene mutation probability (mutation = gene)",
            gt=0,
            le=1,
            no_effect=[
                acts_only_with(
                    "evolution.mutation",
                    "gene",
                    why="vector mutation displaces every gene at once",
                )
            ],
        ),
    )
    bounds: Literal["clip", "reflect"] = field(
        default="reflect", metadata=meta(doc="how mutated genes are kept in [-1, 1]")
    )
    seed_champions: tuple[str, ...] = field(
        default=(),
        metadata=meta(
            doc="champion files (cpg champion) whose networks start every run's generation 0 "
            "(incremental evolution): the population cycles through them, each first copy "
            "as it is, the others mutated; empty: uniform random genes (Sect. 6). A path is "
            "read from the working directory, else from the project root"
        ),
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


_ONE_TRIAL = inert_with(
    "fitness.trials", 1, why="one score per genome, nothing to aggregate"
)  # fmt: skip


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
        metadata=meta(
            doc="a genome's fitness from its trials' scores: mean, min or quantile",
            no_effect=[_ONE_TRIAL],
        ),
    )
    quantile: float = field(
        default=0.25,
        metadata=meta(
            doc="aggregate = quantile: which quantile of the trials' scores",
            ge=0,
            le=1,
            no_effect=[
                acts_only_with(
                    "fitness.aggregate",
                    "quantile",
                    why="the trials' scores are aggregated by another rule",
                ),
                _ONE_TRIAL,
            ],
        ),
    )

    noise_generations: tuple[int, ...] = field(
        default=(),
        metadata=meta(
            doc="a curriculum of the training node noise: knot generations of a linear ramp "
            "of its variance (noise_variances; before the first knot the first value, after "
            "the last the last); empty: ctrnn.noise_variance in every generation",
            ge=0,
            increasing=True,
        ),
    )
    noise_variances: tuple[float, ...] = field(
        default=(),
        metadata=meta(
            doc="the training node noise's variance at each of noise_generations (replaces "
            "ctrnn.noise_variance in evolution's episodes; replays keep ctrnn.noise_variance)",
            ge=0,
        ),
    )

    def noise_at(self, generation: int, default: float) -> float:
        """The training node noise's variance at ``generation``: the linear ramp through
        (``noise_generations``, ``noise_variances``), else ``default``."""
        if not self.noise_generations:
            return float(default)
        return float(np.interp(generation, self.noise_generations, self.noise_variances))

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if self.noise_generations and not self.noise_variances:
            errors.append(("noise_generations", "needs noise_variances, one per generation"))
        elif len(self.noise_variances) != len(self.noise_generations):
            errors.append(
                (
                    "noise_variances",
                    f"needs one variance per generation of noise_generations "
                    f"({len(self.noise_generations)}), got {len(self.noise_variances)}",
                )
            )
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


_SPRING_ONLY = acts_only_with(
    "coupling.mapping", "spring", why="a setting of the spring mapping"
)  # fmt: skip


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
        default=6.0,
        metadata=meta(
            doc="largest commanded joint rate (mapping = velocity, servo, servo_stand)",
            unit="rad/s",
            gt=0,
            no_effect=[
                inert_with(
                    "coupling.mapping",
                    "spring",
                    why="the spring drives the joints by torque, with no commanded rate",
                )
            ],
        ),
    )
    gain: float = field(
        default=10.0,
        metadata=meta(
            doc="servo gain (mapping = servo, servo_stand)",
            unit="1/s",
            gt=0,
            no_effect=[
                acts_only_with(
                    "coupling.mapping",
                    "servo",
                    "servo_stand",
                    why="the gain of the servo mappings",
                )
            ],
        ),
    )
    stiffness: float = field(
        default=100.0,
        metadata=meta(
            doc="spring stiffness (mapping = spring)",
            unit="N m/rad",
            gt=0,
            no_effect=[_SPRING_ONLY],
        ),
    )
    damping: float = field(
        default=1.0,
        metadata=meta(
            doc="spring damping (mapping = spring)",
            unit="N m s/rad",
            ge=0,
            no_effect=[_SPRING_ONLY],
        ),
    )


@dataclass(frozen=True)
class Analysis:
    """What the paper experiments measure on evolved champions (Sect. 7.1 end, 7.2)."""

    claim: Literal["", "fig6", "fig7", "fig8", "fig9", "fig10", "mass"] = field(
        default="",
        metadata=meta(
            doc="the paper's claim this run tests (cpg report, of paper_evolution runs); "
            "empty: none",
            no_effect=[
                inert_on(
                    "table2_strategies",
                    "walkers_screen",
                    "feedback",
                    why="cpg report reads the claim of paper_evolution runs only",
                )
            ],
        ),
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
