"""The ``[perturbation]`` and ``[robustness]`` tables: evaluation under perturbation (beyond
the paper; issue 21, robust walkers).

A deterministic 8-s episode rewards any trajectory that happens to stay up; in a chaotic
body and CPG that is a trajectory at one float rounding, not a gait. So an evolution may
score each genome over ``fitness.trials`` episodes, each under its own draw of:

- node noise (Fig. 2's, ``ctrnn.noise_variance``: a Gaussian on every node state each
  network step);
- the body perturbations of ``[perturbation]``: initial joint angles and rates, a
  horizontal push, and relative jitter of the motors' torque bounds and of the segments'
  masses (``runner.evolution.trials`` draws them).

``[robustness]`` is how a run's champion is chosen and tested afterwards: ``champion =
"validated"`` picks it among the generations' champions by a score on fresh validation
draws; ``trials`` replays under held-out draws (never the training ones) of node noise of
``noise_variance`` test it, and it is a *robust walker* when at least ``robust_walkers`` of
them are walkers (``runner.measure.gait``). ``cpg robustness`` draws whole robustness
curves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from runner.config.loader import meta
from runner.config.no_effect import acts_only_with, inert_on, inert_with

# A jittered factor 1 + std z is kept in [1 - JITTER_CLIP, 1 + JITTER_CLIP]: a motor or a
# segment never loses more than half its strength or mass (and never turns negative).
JITTER_CLIP = 0.5
_FEEDBACK = inert_on(
    "feedback", why="the feedback study classes its champions' gaits without robustness replays"
)
_NO_REPLAYS = inert_with("robustness.trials", 0, why="no robustness replays")


@dataclass(frozen=True)
class Perturbation:
    """Body perturbations of each trial of an evaluation (``runner.evolution.trials``)."""

    joint_angle_std: float = field(
        default=0.0,
        metadata=meta(
            doc="standard deviation of each joint's initial angle about the standing pose "
            "(clipped to the joint's limits; the body is lifted to touch the ground)",
            unit="rad",
            ge=0,
            le=0.5,
        ),
    )
    joint_rate_std: float = field(
        default=0.0,
        metadata=meta(doc="standard deviation of each joint's initial rate", unit="rad/s", ge=0),
    )
    push_impulse: float = field(
        default=0.0,
        metadata=meta(
            doc="size of one horizontal push through the centre of mass (every body's "
            "velocity changes by impulse / total mass), in a direction drawn uniformly in "
            "the horizontal plane, at a time drawn uniformly in push_window; 0: no push",
            unit="N s",
            ge=0,
        ),
    )
    push_window: tuple[float, float] = field(
        default=(1.0, 7.0),
        metadata=meta(
            doc="episode times between which the push comes",
            unit="s",
            ge=0,
            increasing=True,
            no_effect=[inert_with("perturbation.push_impulse", 0.0, why="no push")],
        ),
    )
    motor_jitter: float = field(
        default=0.0,
        metadata=meta(
            doc="relative standard deviation of each joint motor's torque bound (factor "
            f"1 + std z, kept within 1 +- {JITTER_CLIP})",
            ge=0,
            le=JITTER_CLIP,
        ),
    )
    mass_jitter: float = field(
        default=0.0,
        metadata=meta(
            doc="relative standard deviation of each segment's mass and inertia (factor "
            f"1 + std z, kept within 1 +- {JITTER_CLIP}; the geometry is kept)",
            ge=0,
            le=JITTER_CLIP,
        ),
    )

    @property
    def acts(self) -> bool:
        """Whether any body perturbation is drawn."""
        return any(
            v > 0
            for v in (
                self.joint_angle_std,
                self.joint_rate_std,
                self.push_impulse,
                self.motor_jitter,
                self.mass_jitter,
            )
        )

    def check_episode(self, episode: float) -> list[tuple[str, str]]:
        """The push window must lie inside an episode of ``episode`` s (when a push acts)."""
        if self.push_impulse > 0 and self.push_window[1] > episode:
            return [
                (
                    "push_window",
                    f"must end within fitness.episode = {episode:g} s for the push of "
                    f"perturbation.push_impulse, got [{self.push_window[0]:g}, "
                    f"{self.push_window[1]:g}]",
                )
            ]
        return []


@dataclass(frozen=True)
class Robustness:
    """How each champion's robustness is measured after an evolution (``runner.measure
    .robustness``): replays under held-out node-noise draws."""

    trials: int = field(
        default=16,
        metadata=meta(
            doc="held-out replays of each champion at the test perturbation; 0: not measured",
            ge=0,
            no_effect=[_FEEDBACK],
        ),
    )
    noise_variance: float = field(
        default=1e-4,
        metadata=meta(
            doc="the test perturbation: node noise of this variance (ctrnn.noise_variance) "
            "in every replay, drawn apart from the training draws",
            ge=0,
            no_effect=[_FEEDBACK, _NO_REPLAYS],
        ),
    )
    robust_walkers: int = field(
        default=15,
        metadata=meta(
            doc="a champion is a robust walker when at least this many of its replays are walkers",
            ge=1,
            no_effect=[_FEEDBACK, _NO_REPLAYS],
        ),
    )
    seed: int = field(
        default=0,
        metadata=meta(
            doc="seed of the held-out draws (their own stream)",
            ge=0,
            no_effect=[_FEEDBACK, _NO_REPLAYS],
        ),
    )
    champion: Literal["best", "validated"] = field(
        default="best",
        metadata=meta(
            doc="each run's champion: best, the generation champion of the highest fitness; "
            "validated, every generation's champion scored again on validation_trials fresh "
            "draws of the training perturbations (a stream of their own, neither training nor "
            "held-out) and the best by that score (the maximum of a noisy fitness is biased "
            "toward a lucky draw)"
        ),
    )
    validation_trials: int = field(
        default=16,
        metadata=meta(
            doc="champion = validated: draws each generation champion is scored on",
            ge=1,
            no_effect=[
                acts_only_with(
                    "robustness.champion",
                    "validated",
                    why="the best champion is chosen by its training fitness",
                )
            ],
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        if self.trials and self.robust_walkers > self.trials:
            return [
                ("robust_walkers", f"must be at most trials = {self.trials}, "
                                   f"got {self.robust_walkers}")
            ]  # fmt: skip
        return []
