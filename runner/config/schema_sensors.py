"""The ``[sensors]`` table: body sensors into the CTRNN's external inputs (beyond the paper).

Eq. 1's input term I_i is zero in the paper: the networks run open loop. Here a biped's
sensors may drive it, ``I_i = sum_s w_is scale_s x_s``, with the weights w_is genes: for
every listed sensor s and every neuron i it feeds (``neurons``) one gene, mapped to
+-``weight_range`` and appended to the strategy's genome (``runner.evolution.genome``). The readings
x_s come from the state after the last physics step (``runner.evolution.episode.func_sensors``):

- ``contact_left``, ``contact_right``: 1 while that foot has a contact, else 0;
- ``pitch``: the base body's rotation about the lateral axis from upright (rad);
- ``pitch_rate``: its rate (rad/s);
- ``slope``: the slope of the ground under the body along the walking direction (rad).

A surface-driven coef (Sect. 8's "automatically adjust its cyclic behavior to the current
surface it detects") makes Eq. 4's coef ``max(schedule(t) + gain * slope, 0)``, with
``gain`` given (``coef_slope_gain``) or a gene in +-``coef_gain_range``
(``evolve_coef_gain``). During the warm-up (the biped held) the inputs are 0. With no
sensor listed and no gain the genome and the results are exactly the open-loop ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from runner.config.loader import meta
from runner.config.no_effect import NoEffect, acts_only_with, inert_with

SENSORS = ("contact_left", "contact_right", "pitch", "pitch_rate", "slope")
MAX_SENSORS = len(SENSORS)  # the kernel's per-biped sensor weights are this wide
# Default factor on each raw reading: brings a typical reading near 1 (a contact is 0 or 1;
# pitch swings of a few tenths of a rad; pitch rates of a few rad/s; the 8.6 degree slope
# is 0.15 rad).
DEFAULT_SCALE = {
    "contact_left": 1.0,
    "contact_right": 1.0,
    "pitch": 1.0,
    "pitch_rate": 0.2,
    "slope": 5.0,
}
FOOT_SENSORS = ("contact_left", "contact_right")


def _without(controller: str, why: str) -> NoEffect:
    """No effect on the feedback study unless ``controller`` is one of its controllers."""
    return NoEffect(why, ("feedback",), (("feedback.controllers", lambda c: controller not in c),))


# The feedback study gives each controller its own [sensors] (controller_sensors).
_SENSORY = _without("sensory", "only its 'sensory' controller has sensor inputs")
_SURFACE = _without("surface", "only its 'surface' controller has a surface-driven coef")
_NO_INPUTS = inert_with("sensors.inputs", (), why="no sensor inputs, no sensor weights")


@dataclass(frozen=True)
class Sensors:
    """Body sensors into the networks' inputs I_i, and a surface-driven coef."""

    inputs: tuple[str, ...] = field(
        default=(),
        metadata=meta(
            doc="sensors that feed the networks (empty: open loop, as the paper)",
            choices=SENSORS,
            no_effect=[_SENSORY],
        ),
    )
    neurons: tuple[tuple[int, ...], ...] = field(
        default=(),
        metadata=meta(
            doc="per listed input, the neurons it feeds, e.g. [[0, 3], [1, 4]] (empty: every "
            "input feeds every neuron); one weight gene per (input, neuron)",
            no_effect=[_SENSORY],
        ),
    )
    scales: tuple[float, ...] = field(
        default=(),
        metadata=meta(
            doc="per listed input, the factor on its raw reading (empty: contact 1, pitch 1 "
            "per rad, pitch_rate 0.2 s/rad, slope 5 per rad)",
            no_effect=[_SENSORY],
        ),
    )
    weight_range: float = field(
        default=16.0,
        metadata=meta(
            doc="sensor weight genes map to +-weight_range (as ctrnn's)",
            gt=0,
            no_effect=[_SENSORY, _NO_INPUTS],
        ),
    )
    coef_slope_gain: float = field(
        default=0.0,
        metadata=meta(
            doc="surface-driven coef: Eq. 4's coef = max(ctrnn.coef + gain * sensed slope, 0) "
            "(slope in rad); 0: coef as ctrnn.coef",
            unit="1/(step rad)",
            no_effect=[_SURFACE],
        ),
    )
    evolve_coef_gain: bool = field(
        default=False,
        metadata=meta(
            doc="the gain is a gene in +-coef_gain_range instead of coef_slope_gain",
            no_effect=[_SURFACE],
        ),
    )
    coef_gain_range: float = field(
        default=4.0,
        metadata=meta(
            doc="range of an evolved gain",
            unit="1/(step rad)",
            gt=0,
            no_effect=[
                _SURFACE,
                acts_only_with("sensors.evolve_coef_gain", True, why="no gain is evolved"),
            ],
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        errors = []
        if len(set(self.inputs)) != len(self.inputs):
            errors.append(("inputs", f"must not repeat, got {list(self.inputs)}"))
        for key, values in (("neurons", self.neurons), ("scales", self.scales)):
            if values and len(values) != len(self.inputs):
                errors.append(
                    (key, f"needs one entry per input ({len(self.inputs)}), got {len(values)}")
                )
        for i, group in enumerate(self.neurons):
            if not group:
                errors.append((f"neurons[{i}]", "must not be empty"))
            elif len(set(group)) != len(group):
                errors.append((f"neurons[{i}]", f"must not repeat, got {list(group)}"))
        if self.evolve_coef_gain and self.coef_slope_gain:
            errors.append(("coef_slope_gain", "is unused with evolve_coef_gain = true (set 0)"))
        return errors

    def check_network(self, n_neurons: int, has_feet: bool) -> list[tuple[str, str]]:
        """Errors of the wiring against a network of ``n_neurons`` on a body with or
        without feet (keys relative to the table)."""
        errors = []
        for i, group in enumerate(self.neurons):
            bad = [k for k in group if not 0 <= k < n_neurons]
            if bad:
                errors.append(
                    (
                        f"neurons[{i}]",
                        f"neurons {bad} do not exist: ctrnn.n_neurons = {n_neurons} "
                        f"(0 to {n_neurons - 1})",
                    )
                )
        feet = [s for s in self.inputs if s in FOOT_SENSORS]
        if feet and not has_feet:
            errors.append(("inputs", f"{', '.join(feet)} need a body with feet"))
        return errors

    @property
    def surface_driven(self) -> bool:
        """Whether coef follows the sensed slope (a gain given or evolved)."""
        return self.coef_slope_gain != 0.0 or self.evolve_coef_gain

    @property
    def acts(self) -> bool:
        """Whether the sensors change anything (inputs listed or a coef gain)."""
        return bool(self.inputs) or self.surface_driven

    def wiring(self, n_neurons: int) -> list[tuple[int, int]]:
        """(neuron, sensor index in ``SENSORS``) of every weight gene, in gene order."""
        out = []
        for j, name in enumerate(self.inputs):
            targets = self.neurons[j] if self.neurons else range(n_neurons)
            out += [(int(i), SENSORS.index(name)) for i in targets]
        return out

    def n_genes(self, n_neurons: int) -> int:
        """Genes the sensors add to a genome: one per wired weight, one for an evolved gain."""
        return len(self.wiring(n_neurons)) + int(self.evolve_coef_gain)

    def scale_vector(self) -> np.ndarray:
        """[MAX_SENSORS] the factor on each reading, ``SENSORS`` order."""
        out = np.array([DEFAULT_SCALE[s] for s in SENSORS])
        for j, name in enumerate(self.inputs):
            if self.scales:
                out[SENSORS.index(name)] = self.scales[j]
        return out

    def encode(self, weight: np.ndarray | None, gain: float, n_neurons: int) -> np.ndarray:
        """The sensor genes [n_genes] of one network's sensor weights [n, MAX_SENSORS]
        (None: none) and coef gain: ``decode``'s inverse on the wired pairs, to rounding."""
        genes = [0.0 if weight is None else weight[i, s] / self.weight_range
                 for i, s in self.wiring(n_neurons)]  # fmt: skip
        if self.evolve_coef_gain:
            genes.append(gain / self.coef_gain_range)
        return np.clip(np.array(genes, dtype=np.float64), -1.0, 1.0)

    def decode(self, genes: np.ndarray, n_neurons: int) -> tuple[np.ndarray, np.ndarray]:
        """(sensor_weight [B, n, MAX_SENSORS], coef_gain [B]) from the sensor genes
        [B, n_genes] in [-1, 1] (the tail of a genome)."""
        genes = np.asarray(genes, dtype=np.float64)
        b = len(genes)
        wiring = self.wiring(n_neurons)
        weight = np.zeros((b, n_neurons, MAX_SENSORS))
        for g, (i, s) in enumerate(wiring):
            weight[:, i, s] = self.weight_range * genes[:, g]
        if self.evolve_coef_gain:
            gain = self.coef_gain_range * genes[:, len(wiring)]
        else:
            gain = np.full(b, float(self.coef_slope_gain))
        return weight, gain


CONTROLLERS = ("open_loop", "sensory", "surface")
CONDITIONS = ("flat", "transition", "slope", "mass2", "mass5")


@dataclass(frozen=True)
class Feedback:
    """The closed-loop study (``experiment.kind = "feedback"``): controllers evolved on one
    ground, then tested on others."""

    controllers: tuple[str, ...] = field(
        default=CONTROLLERS,
        metadata=meta(
            doc="open_loop: no sensors (the paper); sensory: [sensors] inputs into the "
            "networks; surface: only the surface-driven coef of [sensors] (its gain given or "
            "evolved)",
            choices=CONTROLLERS,
        ),
    )
    train: Literal["flat", "transition"] = field(
        default="flat",
        metadata=meta(doc="the ground the controllers evolve on (transition: as the tests')"),
    )
    tests: tuple[str, ...] = field(
        default=CONDITIONS,
        metadata=meta(
            doc="where every champion is tested: flat; transition (flat, then slope_deg from "
            "physics.transition_x); slope (slope_deg everywhere); mass2, mass5 (flat, every "
            "mass x2 / x5)",
            choices=CONDITIONS,
        ),
    )
    slope_deg: float = field(
        default=8.6,
        metadata=meta(
            doc="the tests' slope (the paper's Fig. 7)",
            unit="deg",
            ge=0,
            lt=45,
            no_effect=[
                NoEffect(
                    "no slope or transition ground to train or test on",
                    when=(
                        ("feedback.train", lambda t: t == "flat"),
                        ("feedback.tests", lambda t: "slope" not in t and "transition" not in t),
                    ),
                )
            ],
        ),
    )
    replay: bool = field(
        default=True,
        metadata=meta(
            doc="record each controller's best champion on the transition terrain "
            "(replays/<controller>__transition.rrd)"
        ),
    )

    def check(self) -> list[tuple[str, str]]:
        errors = []
        for key in ("controllers", "tests"):
            values = getattr(self, key)
            if not values:
                errors.append((key, "must not be empty"))
            elif len(set(values)) != len(values):
                errors.append((key, f"must not repeat, got {list(values)}"))
        return errors

    def controller_errors(self, sensors: Sensors) -> list[tuple[str, str]]:
        """What each listed controller needs from [sensors] (keys relative to [feedback])."""
        errors = []
        if "sensory" in self.controllers and not sensors.inputs:
            errors.append(("controllers", "'sensory' needs sensors.inputs"))
        if "surface" in self.controllers and not sensors.surface_driven:
            errors.append(
                ("controllers", "'surface' needs sensors.coef_slope_gain or evolve_coef_gain")
            )
        return errors


def controller_sensors(name: str, sensors: Sensors) -> Sensors:
    """The [sensors] of controller ``name`` (``Feedback.controllers``) from the file's."""
    if name == "open_loop":
        return Sensors()
    if name == "sensory":
        return replace(sensors, coef_slope_gain=0.0, evolve_coef_gain=False)
    return replace(sensors, inputs=(), neurons=(), scales=())
