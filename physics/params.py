"""SimParams: the scalars of a simulation (dt, gravity, ground, friction, solver settings)
as 0-d fields, so that changing them never recompiles (``physics.api`` re-exports it)."""

import taichi as ti

from physics.ground import MAX_PLANES, Ground, Stairs
from physics.kinematics import F
from physics.settings import (
    DEFAULT_CONTACT_MARGIN,
    DEFAULT_FRICTION_CFM,
    DEFAULT_FRICTION_MODEL,
    DEFAULT_SPECULATIVE_CONTACTS,
    DEFAULT_SPECULATIVE_LIMITS,
    FRICTION_MODELS,
)


@ti.data_oriented
class SimParams:
    """Scalars of a simulation as 0-d fields (read as x[None] in kernels).

    Attributes: dt s; gravity vec3 m/s^2; the ground (``physics.ground``'s
    ``kernel_values``): ground_kind (i32, KIND_PLANES or KIND_STAIRS), n_surfaces (i32,
    surface slots per point), per plane k < MAX_PLANES plane_normal[k], plane_tangent1[k]
    (up its slope) unit vec3 and plane_offset[k] m (the plane n . p = d; for stairs the
    floor), plane_tangent2 (+y, shared by every surface), stairs vec4 (first riser m,
    step height m, tread depth m, step count); mu (friction coefficient); n_iter (PGS
    sweeps, i32); beta (Baumgarte factor); slop m; cfm (row regularisation); contact_margin m and
    speculative_contacts (i32 0/1): which candidate points are contact rows
    (physics/contacts.py); speculative_limits (i32 0/1): limit rows before a stop is
    reached (within LIMIT_MARGIN or one step of it) or only beyond it (physics/solver.py);
    friction_box (i32 0/1): friction rows bounded by mu lambda_n (cone, 0) or by mu dt
    (box, 1: whatever the load; ODE without dContactApprox1); friction_comp = friction_cfm / dt.

    ``values`` holds the settings last set, by ``SimParams.set``'s argument names.
    """

    def __init__(
        self, dt, gravity, ground: Ground | Stairs, friction, n_iter, beta, slop, cfm, **more
    ):
        self.dt = ti.field(F, ())
        self.gravity = ti.Vector.field(3, F, ())
        self.ground_kind = ti.field(ti.i32, ())
        self.n_surfaces = ti.field(ti.i32, ())
        self.stairs = ti.Vector.field(4, F, ())
        self.plane_normal = ti.Vector.field(3, F, MAX_PLANES)
        self.plane_tangent1 = ti.Vector.field(3, F, MAX_PLANES)
        self.plane_offset = ti.field(F, MAX_PLANES)
        self.plane_tangent2 = ti.Vector.field(3, F, ())
        self.mu = ti.field(F, ())
        self.n_iter = ti.field(ti.i32, ())
        self.beta = ti.field(F, ())
        self.slop = ti.field(F, ())
        self.cfm = ti.field(F, ())
        self.contact_margin = ti.field(F, ())
        self.speculative_contacts = ti.field(ti.i32, ())
        self.speculative_limits = ti.field(ti.i32, ())
        self.friction_box = ti.field(ti.i32, ())
        self.friction_comp = ti.field(F, ())
        self.values: dict = {}
        self.set(dt, gravity, ground, friction, n_iter, beta, slop, cfm, **more)

    def set(
        self,
        dt,
        gravity,
        ground: Ground | Stairs,
        friction,
        n_iter,
        beta,
        slop,
        cfm,
        contact_margin=DEFAULT_CONTACT_MARGIN,
        speculative_contacts=DEFAULT_SPECULATIVE_CONTACTS,
        speculative_limits=DEFAULT_SPECULATIVE_LIMITS,
        friction_model=DEFAULT_FRICTION_MODEL,
        friction_cfm=DEFAULT_FRICTION_CFM,
    ) -> None:
        """Set every scalar (no recompile: they are fields)."""
        if friction_model not in FRICTION_MODELS:
            raise ValueError(
                f"friction_model must be one of {FRICTION_MODELS}, not {friction_model!r}"
            )
        self.values = dict(
            dt=dt, gravity=gravity, ground=ground, friction=friction, n_iter=n_iter, beta=beta,
            slop=slop, cfm=cfm, contact_margin=contact_margin,
            speculative_contacts=speculative_contacts, speculative_limits=speculative_limits,
            friction_model=friction_model, friction_cfm=friction_cfm,
        )  # fmt: skip
        self.dt[None] = dt
        self.gravity[None] = (0.0, 0.0, gravity)
        self.set_ground(ground)
        self.mu[None] = friction
        self.n_iter[None] = n_iter
        self.beta[None] = beta
        self.slop[None] = slop
        self.cfm[None] = cfm
        self.contact_margin[None] = contact_margin
        self.speculative_contacts[None] = int(bool(speculative_contacts))
        self.speculative_limits[None] = int(bool(speculative_limits))
        self.friction_box[None] = int(friction_model == "box")
        self.friction_comp[None] = friction_cfm / dt

    def set_ground(self, ground: Ground | Stairs) -> None:
        v = ground.kernel_values()
        self.ground_kind[None] = v["kind"]
        self.n_surfaces[None] = v["n_surfaces"]
        self.stairs[None] = v["stairs"]
        self.plane_normal.from_numpy(v["normals"])
        self.plane_tangent1.from_numpy(v["tangents"])
        self.plane_offset.from_numpy(v["offsets"])
        self.plane_tangent2[None] = (0.0, 1.0, 0.0)
