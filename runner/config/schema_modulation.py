"""Config tables of run-time gait modulation (beyond the paper, Sect. 8's next step):
``ctrnn.coef`` as a schedule over episode time, and the ``[modulation]`` study.

Santos & Campo (2012), Sect. 7.2: "the rhythm of the locomotion behavior can be adjusted
dynamically, providing a form of external control" through Eq. 4's coef. A schedule
makes coef change during one episode; the kernel computes its value at every physics step
(``runner.evolution.episode.func_coef_at``), so nothing goes back to the host.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from runner.config.loader import meta

# Knots a schedule may have (the kernel's schedule fields are this long).
MAX_KNOTS = 16

_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class CoefSchedule:
    """Eq. 4's coef over episode time: ``coef = {times = [0, 4], values = [0.3, 0.6]}``."""

    times: tuple[float, ...] = field(
        metadata=meta(
            doc="knot times from the episode's start (the warm-up and any time before the "
            "first knot take the first value)",
            unit="s",
            ge=0,
            increasing=True,
        )
    )
    values: tuple[float, ...] = field(metadata=meta(doc="coef at each knot", unit="1/step", ge=0))
    interpolation: Literal["step", "linear"] = field(
        default="step",
        metadata=meta(
            doc="step: each value holds until the next knot; linear: a ramp between knots"
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if not self.times:
            errors.append(("times", "must not be empty"))
        elif len(self.times) > MAX_KNOTS:
            errors.append(("times", f"at most {MAX_KNOTS} knots, got {len(self.times)}"))
        if len(self.values) != len(self.times):
            errors.append(
                ("values", f"needs one value per time ({len(self.times)}), got {len(self.values)}")
            )
        return errors

    def at(self, t: float) -> float:
        """coef at episode time ``t`` s (the kernel's rule, in float64)."""
        value = self.values[0]
        for k in range(1, len(self.times)):
            t0, t1 = self.times[k - 1], self.times[k]
            if t >= t1:
                value = self.values[k]
            elif t >= t0 and self.interpolation == "linear":
                value = self.values[k - 1] + (self.values[k] - self.values[k - 1]) * (
                    (t - t0) / (t1 - t0)
                )
        return value

    def label(self) -> str:
        """``0.3`` or ``0.3 -> 0.6 at 4 s`` (``~>`` for a ramp)."""
        arrow = "~>" if self.interpolation == "linear" else "->"
        parts = [f"{self.values[0]:g}"]
        for t, v in zip(self.times[1:], self.values[1:], strict=True):
            parts.append(f"{arrow} {v:g} at {t:g} s")
        return " ".join(parts)


def constant(coef: float) -> CoefSchedule:
    return CoefSchedule(times=(0.0,), values=(float(coef),))


def as_schedule(coef: float | CoefSchedule) -> CoefSchedule:
    """``ctrnn.coef`` as a schedule (a number is a one-knot schedule)."""
    return coef if isinstance(coef, CoefSchedule) else constant(coef)


def coef_label(coef: float | CoefSchedule) -> str:
    return coef.label() if isinstance(coef, CoefSchedule) else f"{coef:g}"


def speeds_per_knot(speeds, schedule: CoefSchedule, what: str) -> str | None:
    """The error of commanded speeds that are not one per knot of ``schedule`` (none
    given is no error), else None."""
    n, k = len(speeds), len(schedule.times)
    return f"needs one speed per knot of {what} ({k}), got {n}" if n and n != k else None


def resolve_path(path: str) -> Path:
    """A champion path as written: absolute, else from the working directory, else from
    the project root (where the committed champions live)."""
    p = Path(path)
    if p.is_absolute() or p.exists():
        return p
    return _ROOT / p


@dataclass(frozen=True)
class ModulationSchedule:
    """One coef schedule the modulation study replays every champion under."""

    name: str = field(metadata=meta(doc="label in tables and figures"))
    coef: CoefSchedule = field(metadata=meta(doc="the schedule, as ctrnn.coef takes one"))
    target_speed: tuple[float, ...] = field(
        default=(),
        metadata=meta(
            doc="commanded forward speed per knot: the replay is also scored as "
            "fitness.kind = 'speed_tracking' scores (empty: not scored)",
            unit="m/s",
            ge=0,
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        mismatch = speeds_per_knot(self.target_speed, self.coef, "coef")
        return [("target_speed", mismatch)] if mismatch else []


@dataclass(frozen=True)
class Modulation:
    """The modulation study (``experiment.kind = "modulation"``): committed walker
    champions replayed, not re-evolved, under constant coefs and coef schedules."""

    champions: tuple[str, ...] = field(
        default=(
            "experiments/champions/fig6_flat_walker.toml",
            "experiments/champions/fig7_slope_walker.toml",
            "experiments/champions/table2_center_crossing_walker.toml",
            "experiments/champions/modulation_ramp_lunger.toml",
            "experiments/champions/modulation_step_lunger.toml",
        ),
        metadata=meta(
            doc="champion files (cpg champion) replayed with their own configs; a path is "
            "read from the working directory, else from the project root"
        ),
    )
    constants: tuple[float, ...] = field(
        default=(0.2, 0.25, 0.28, 0.3, 0.32, 0.35, 0.4, 0.5, 0.6),
        metadata=meta(doc="constant coefs for cadence and speed against coef", ge=0),
    )
    episode: float = field(
        default=8.0, metadata=meta(doc="replayed episode length", unit="s", gt=0)
    )
    transient: float = field(
        default=1.5,
        metadata=meta(
            doc="time after the start and after each change left out of the steady numbers "
            "(cadence, speed, hip period)",
            unit="s",
            ge=0,
        ),
    )
    settle_tolerance: float = field(
        default=0.15,
        metadata=meta(
            doc="after a change the gait has settled at the first step from which every "
            "step interval stays within this relative distance of the new steady interval",
            gt=0,
        ),
    )
    schedules: tuple[ModulationSchedule, ...] = field(
        default=(
            ModulationSchedule("step_up", CoefSchedule((0.0, 4.0), (0.3, 0.35))),
            ModulationSchedule("step_down", CoefSchedule((0.0, 4.0), (0.3, 0.25))),
            ModulationSchedule(
                "command_ramp",
                CoefSchedule((0.0, 2.0, 6.0), (0.3, 0.3, 0.4), "linear"),
                (1.0, 1.2, 1.4),
            ),
            ModulationSchedule("command_step", CoefSchedule((0.0, 4.0), (0.3, 0.4)), (1.0, 1.4)),
        ),
        metadata=meta(doc="coef schedules, one [[modulation.schedules]] each"),
    )
    strip: str = field(
        default="command_ramp",
        metadata=meta(doc="the schedule whose first change gets the time-strip figure"),
    )

    def missing_champions(self) -> list[tuple[str, str]]:
        """(key, message) per champion file that does not exist (checked for an experiment
        file of the modulation kind: a record replays without the files its tables name)."""
        missing = [(i, p) for i, p in enumerate(self.champions) if not resolve_path(p).is_file()]
        return [(f"champions[{i}]", f"no such file {path!r}") for i, path in missing]

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if not self.champions:
            errors.append(("champions", "must not be empty"))
        names = [s.name for s in self.schedules]
        for i, name in enumerate(names):
            if name in names[:i]:
                errors.append((f"schedules[{i}].name", f"{name!r} repeats"))
        if self.schedules and self.strip not in names:
            errors.append(("strip", f"unknown schedule {self.strip!r} (valid: {', '.join(names)})"))
        for i, s in enumerate(self.schedules):
            if s.coef.times and s.coef.times[-1] >= self.episode:
                where, bound = f"schedules[{i}].coef.times", f"{self.episode:g} s"
                errors.append((where, f"must end before modulation.episode = {bound}"))
        return errors
