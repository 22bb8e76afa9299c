"""The ``[physics]`` table: the body and the world (Sect. 5, Table 1), passed to
``physics.model.build_model`` and ``physics.api.SimParams`` (``runner.evolution.episode``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from physics import settings as _solver
from physics.ground import Ground, Stairs
from physics.model import BUILD_DEFAULTS as _M
from runner.config.kinds import EVOLUTION_KINDS
from runner.config.loader import meta
from runner.config.no_effect import NoEffect, inert_with

MAX_SOLE_ARC = 0.16  # m, the longest sole arc: 6 of them make a 0.96 m sole


@dataclass(frozen=True)
class Body:
    """A body that ``physics.biped`` can name: a ``physics.model.build_model`` kind, its
    actuated joints (one CTRNN neuron each, Sect. 6) and any further build keywords."""

    kind: str
    n_joints: int
    doc: str
    has_feet: bool = True  # foot contact sensors ([sensors]) need feet
    options: tuple[tuple[str, Any], ...] = ()  # (build_model keyword, value) pairs
    module: str = ""  # the module that registered it (Dask workers import it first)


BODIES: dict[str, Body] = {
    "simple": Body("simple", 6, "the simple biped of Table 1: 6 actuated joints"),
    "complete": Body("complete", 9, "the complete biped with arms and torso: 9 joints"),
}
"""The bodies of ``physics.biped``; ``register_body`` adds one (the tests add a toy)."""


def register_body(name: str, body: Body) -> None:
    """Make ``body`` a valid ``physics.biped`` under ``name`` in this process; a Dask run
    imports ``body.module`` in its workers first, so that they know it too."""
    BODIES[name] = body


def body_modules() -> tuple[str, ...]:
    """The modules that registered bodies (for workers in other processes)."""
    return tuple(sorted({b.module for b in BODIES.values() if b.module}))


def _bodies_doc() -> str:
    return "; ".join(f"{name}: {b.doc}" for name, b in BODIES.items())


# The feedback study sets each test's ground itself (and the training's, with
# feedback.train = "transition"): runner.experiments.feedback.condition_config.
_OWN_GROUND = tuple(k for k in EVOLUTION_KINDS if k != "feedback")
_OWN_GROUNDS = inert_with(
    "feedback.train",
    "transition",
    kinds=("feedback",),
    why="the transition training and every test set their own ground",
)
_TRANSITION_X = (
    inert_with("physics.ground", "plane", kinds=_OWN_GROUND, why="one plane, no transition"),
    inert_with(
        "physics.slope_deg",
        0.0,
        kinds=_OWN_GROUND,
        why="the ground beyond it is flat too: both planes are z = 0",
    ),
    NoEffect(
        "no ground of the study has a transition",
        ("feedback",),
        (
            ("physics.ground", lambda g: g == "plane"),
            ("feedback.train", lambda t: t != "transition"),
            ("feedback.tests", lambda t: "transition" not in t),
        ),
    ),
)


_STAIRS = (
    NoEffect("no ground of the run is stairs", _OWN_GROUND,
             (("physics.ground", lambda g: g != "stairs"),)),
    NoEffect("no ground of the study is stairs", ("feedback",),
             (("physics.ground", lambda g: g != "stairs"),)),
    _OWN_GROUNDS,
)  # fmt: skip


@dataclass(frozen=True)
class Physics:
    """The body and the world (Sect. 5, Table 1); passed to ``physics.model.build_model``."""

    biped: str = field(
        default="simple",
        metadata=meta(doc="body model: " + _bodies_doc(), choices=BODIES),
    )
    slope_deg: float = field(
        default=0.0,
        metadata=meta(
            doc="ground slope, rising along +x",
            unit="deg",
            ge=0,
            lt=45,
            no_effect=[
                _OWN_GROUNDS,
                inert_with(
                    "physics.ground",
                    "stairs",
                    kinds=_OWN_GROUND,
                    why="the stairs' treads are level",
                ),
            ],  # fmt: skip
        ),
    )
    ground: Literal["plane", "transition", "stairs"] = field(
        default="plane",
        metadata=meta(
            doc="plane: one plane of slope_deg under everything; transition: flat ground up to "
            "transition_x, then slope_deg uphill (the bipeds start on the flat part); "
            "stairs: flat ground up to stairs_first, then stairs_count steps of stairs_rise "
            "and stairs_run (physics/ground.py)",
            no_effect=[_OWN_GROUNDS],
        ),
    )
    transition_x: float = field(
        default=2.0,
        metadata=meta(
            doc="ground = transition: where the slope begins (the biped starts at x = 0; its "
            "soles reach 0.3 m at most)",
            unit="m",
            ge=0.5,
            no_effect=_TRANSITION_X,
        ),
    )
    stairs_first: float = field(
        default=1.0,
        metadata=meta(
            doc="ground = stairs: x of the first riser (the biped starts at x = 0; the "
            "longest sole, 0.96 m, reaches 0.5 m ahead of it)",
            unit="m",
            ge=0.6,
            le=100,
            no_effect=_STAIRS,
        ),
    )
    stairs_rise: float = field(
        default=0.04,
        metadata=meta(doc="ground = stairs: each step's height", unit="m", gt=0, le=0.5,
                      no_effect=_STAIRS),
    )  # fmt: skip
    stairs_run: float = field(
        default=0.5,
        metadata=meta(doc="ground = stairs: each tread's depth (the top one runs on)",
                      unit="m", ge=0.05, le=10, no_effect=_STAIRS),
    )  # fmt: skip
    stairs_count: int = field(
        default=16,
        metadata=meta(doc="ground = stairs: the number of steps", ge=1, le=10000,
                      no_effect=_STAIRS),
    )  # fmt: skip
    mass_scale: float = field(
        default=_M["mass_scale"],
        metadata=meta(doc="factor on every mass and inertia (massX2, massX5)", gt=0),
    )
    density: float = field(
        default=_M["density"],
        metadata=meta(doc="body density (mass proportional to volume)", gt=0),
    )
    friction: float = field(
        default=_solver.FRICTION_MAX,
        metadata=meta(doc="ground friction coefficient (paper: maximum)", ge=0),
    )
    motor_max_torque: float = field(
        default=_M["motor_max_torque"],
        metadata=meta(doc="torque bound of every joint motor", unit="N m", gt=0),
    )
    foot_arc_deg: float = field(
        default=_M["foot_arc_deg"],
        metadata=meta(doc="angle between consecutive sole arcs", unit="deg", ge=0),
    )
    foot_segment_length: float = field(
        default=_M["foot_segment_length"],
        metadata=meta(
            doc="length along the foot of each of the 6 sole arcs (Table 1: 0.005, a 3 cm sole; "
            "at most a 0.96 m sole)",
            unit="m",
            gt=0,
            le=MAX_SOLE_ARC,
        ),
    )
    thigh_length: float = field(
        default=_M["thigh_length"],
        metadata=meta(doc="each thigh cylinder's length (Table 1: 0.5)", unit="m", gt=0, le=1),
    )
    shank_length: float = field(
        default=_M["shank_length"],
        metadata=meta(doc="each shank cylinder's length (Table 1: 0.5)", unit="m", gt=0, le=1),
    )
    leg_radius: float = field(
        default=_M["leg_radius"],
        metadata=meta(doc="the thigh and shank cylinders' radius (Table 1: 0.05)", unit="m", gt=0),
    )
    leg_spacing: float = field(
        default=_M["leg_spacing"],
        metadata=meta(
            doc="lateral distance between the hip joints, the hip cylinder's length for the "
            "simple biped (Table 1: 0.2)",
            unit="m",
            gt=0,
            le=1,
        ),
    )
    dt: float = field(default=0.01, metadata=meta(doc="physics time step", unit="s", gt=0))
    armature: float = field(
        default=_solver.DEFAULT_ARMATURE,
        metadata=meta(
            doc="rotor inertia added to every actuated hinge (MuJoCo's armature; ODE has none)",
            unit="kg m^2",
            ge=0,
        ),
    )
    erp: float = field(
        default=_solver.DEFAULT_BETA,
        metadata=meta(
            doc="fraction of a contact's penetration (or a limit's overshoot) removed per step "
            "(Baumgarte; ODE's ERP)",
            gt=0,
            le=1,
        ),
    )
    cfm: float = field(
        default=_solver.DEFAULT_CFM,
        metadata=meta(
            doc="constraint force mixing added to every constraint row's effective mass "
            "(softer contacts, limits and motors as it grows; ODE's CFM, relative here)",
            ge=0,
            le=1,
        ),
    )
    contact_points: Literal["hull", "all"] = field(
        default=_M["contact_points"],
        metadata=meta(
            doc="contact candidates: hull: the points on each body's convex hull (a plane "
            "touches those first); all: every box corner and rim point, as ODE collides each "
            "sole box with the plane, so a foot sunk into the ground (speculative_contacts = "
            "false) also touches with the arch's inner corners",
        ),
    )
    slop: float = field(
        default=_solver.DEFAULT_SLOP,
        metadata=meta(
            doc="penetration (and limit overshoot) that the erp leaves uncorrected, against "
            "jitter (ODE's contact surface layer: 0)",
            unit="m",
            ge=0,
            le=0.01,
        ),
    )
    contact_margin: float = field(
        default=_solver.DEFAULT_CONTACT_MARGIN,
        metadata=meta(
            doc="candidate points closer to the ground than this are contact rows (ODE: 0, a "
            "point must penetrate); see speculative_contacts",
            unit="m",
            ge=0,
            le=0.05,
        ),
    )
    speculative_contacts: bool = field(
        default=_solver.DEFAULT_SPECULATIVE_CONTACTS,
        metadata=meta(
            doc="also make contact rows of points that one free step would bring within "
            "contact_margin, so a fast foot stops at the surface (ODE: false, a foot swung "
            "into the ground sinks for a step and the erp pushes it out): physics/contacts.py",
        ),
    )
    friction_model: Literal["cone", "box"] = field(
        default=_solver.DEFAULT_FRICTION_MODEL,
        metadata=meta(
            doc="cone: each tangential force at most friction x the normal force (Coulomb); "
            "box: at most friction newtons whatever the normal force (ODE's default, without "
            "dContactApprox1: with maximum friction a contact point holds sideways even "
            "while it carries no load)",
        ),
    )
    friction_cfm: float = field(
        default=_solver.DEFAULT_FRICTION_CFM,
        metadata=meta(
            doc="ODE's constraint force mixing of the friction rows, in ODE's units (the "
            "rows' impulse compliance is this / dt): 0, rigid; ODE's fixtures run at 1e-5, "
            "and their gaits walk there only with it (bench/ode_factors.py, docs/physics.md)",
            ge=0,
            le=1,
        ),
    )
    speculative_limits: bool = field(
        default=_solver.DEFAULT_SPECULATIVE_LIMITS,
        metadata=meta(
            doc="joint-limit rows from 0.05 rad before a stop, or one step before it (ODE: "
            "false, a row only once the joint is past its stop): physics/solver.py",
        ),
    )
    iterations: int = field(
        default=_solver.DEFAULT_ITERATIONS,
        metadata=meta(
            doc="projected Gauss-Seidel sweeps of a step that the direct solve does not settle "
            "(a joint motor saturated or off, as under coupling.mapping = spring, or the "
            "contacts' active set not found: physics/solver.py); a step solved directly "
            "does not read it",
            ge=1,
        ),
    )
    max_contacts: int = field(
        default=_solver.DEFAULT_MAX_CONTACTS,
        metadata=meta(doc="contact points per biped before an overflow error", ge=1),
    )

    def check(self) -> list[tuple[str, str]]:
        shortest = min(self.thigh_length, self.shank_length)
        if self.leg_radius >= shortest:
            return [
                (
                    "leg_radius",
                    f"must be smaller than the shortest leg segment ({shortest:g} m), "
                    f"got {self.leg_radius:g}",
                )
            ]
        return []

    @property
    def body(self) -> Body:
        """The registered ``Body`` that ``biped`` names."""
        return BODIES[self.biped]

    @property
    def n_joints(self) -> int:
        """Actuated joints of the biped: one CTRNN neuron each (Sect. 6, Fig. 4)."""
        return self.body.n_joints

    @property
    def ground_profile(self) -> Ground | Stairs:
        """The ground as ``physics.ground.Ground`` or ``Stairs``."""
        if self.ground == "transition":
            return Ground.transition(self.slope_deg, self.transition_x)
        if self.ground == "stairs":
            return Stairs(self.stairs_first, self.stairs_rise, self.stairs_run, self.stairs_count)
        return Ground.plane(self.slope_deg)
