"""ODE 0.16 (the paper's engine) through ctypes: the parity bench's third engine, built here.

Needs ODE's shared library, double precision, as Debian packages it (``apt-get install
libode-dev``, 0.16.2 on bookworm: the fixture's version). Nothing else; the model comes from
``physics.model.BipedModel`` exactly as ``bench/mjcf.py`` builds MuJoCo's, so that the
three engines simulate one body.

The set-up is the one the fixture's header states (``../shared/fixtures/*/network.toml``):

- ``dWorldStep`` (ODE's direct LCP solver, not quickstep), gravity 9.81, world ERP 0.2 and
  CFM 1e-5, which the contacts and the joint stops use too (contact surface mode 0).
- One ODE body per model body, in maximal coordinates: placed at the body's centre of mass,
  in the body frame's orientation, with the model's mass and inertia tensor (never derived
  from the geoms). Geoms are attached at their offsets (boxes, cylinders, capsules, spheres
  of the model's sizes).
- A hinge per model joint (anchor: the child frame's origin; axis: ``joint_axis`` in the
  child frame; body 1 the child, body 2 the parent, so ODE's angle and rate are ours) with
  stops at the joint limits, and a separate one-axis ``dAMotorUser`` AMotor on the same
  axis for the drive (``dParamVel`` = the commanded rate, ``dParamFMax`` = the torque
  bound). No armature: ODE has none.
- Ground: one plane through the origin tilted by ``slope_deg`` about y (rising along +x),
  or flat plus a second plane of that slope rising from ``transition_x`` (the ground is
  the higher of the two). Every geom is collided with every plane each step by
  ``dCollide`` (up to ``max_contacts`` points per pair, 8 by default); each point becomes a
  contact joint with friction ``mu`` (infinite by default: ``dInfinity``), ODE's box
  friction (no ``dContactApprox1``). Geoms never collide with each other.

``OdeBiped`` is one biped; ``ode_run`` drives it like ``bench.engines.mujoco_run`` does
MuJoCo and returns an ``engines.Trace``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import cache

import numpy as np

dReal = ctypes.c_double
_V3 = dReal * 4  # dVector3: 4 dReals (the fourth is padding)
_ID = ctypes.c_void_p

# enum D_ALL_PARAM_NAMES(0) of ode/common.h
PARAM_LO_STOP, PARAM_HI_STOP, PARAM_VEL, PARAM_FMAX = 0, 1, 2, 5
PARAM_CFM, PARAM_STOP_CFM = 8, 10
AMOTOR_USER = 0
CONTACT_SOFT_ERP, CONTACT_SOFT_CFM, CONTACT_SLIP1, CONTACT_SLIP2 = 0x008, 0x010, 0x100, 0x200
MAX_CONTACTS = 8
_FALLBACK = "libode.so.8"  # the soname, when ctypes.util.find_library finds none


class _SurfaceParameters(ctypes.Structure):
    _fields_ = [("mode", ctypes.c_int)] + [
        (n, dReal)
        for n in (
            "mu mu2 rho rho2 rhoN bounce bounce_vel soft_erp soft_cfm "
            "motion1 motion2 motionN slip1 slip2"
        ).split()
    ]


class _ContactGeom(ctypes.Structure):
    _fields_ = [
        ("pos", _V3),
        ("normal", _V3),
        ("depth", dReal),
        ("g1", _ID),
        ("g2", _ID),
        ("side1", ctypes.c_int),
        ("side2", ctypes.c_int),
    ]


class _Contact(ctypes.Structure):
    _fields_ = [("surface", _SurfaceParameters), ("geom", _ContactGeom), ("fdir1", _V3)]


class _Mass(ctypes.Structure):
    _fields_ = [("mass", dReal), ("c", _V3), ("I", dReal * 12)]


# name: (restype, argtypes)
_R, _I = dReal, ctypes.c_int
_API = {
    "dInitODE2": (_I, [ctypes.c_uint]),
    "dGetConfiguration": (ctypes.c_char_p, []),
    "dWorldCreate": (_ID, []),
    "dWorldDestroy": (None, [_ID]),
    "dWorldSetGravity": (None, [_ID, _R, _R, _R]),
    "dWorldSetERP": (None, [_ID, _R]),
    "dWorldSetCFM": (None, [_ID, _R]),
    "dWorldStep": (_I, [_ID, _R]),
    "dWorldQuickStep": (_I, [_ID, _R]),
    "dWorldSetQuickStepNumIterations": (None, [_ID, _I]),
    "dBodySetGyroscopicMode": (None, [_ID, _I]),
    "dSimpleSpaceCreate": (_ID, [_ID]),
    "dSpaceDestroy": (None, [_ID]),
    "dCreatePlane": (_ID, [_ID, _R, _R, _R, _R]),
    "dCreateBox": (_ID, [_ID, _R, _R, _R]),
    "dCreateCylinder": (_ID, [_ID, _R, _R]),
    "dCreateCapsule": (_ID, [_ID, _R, _R]),
    "dCreateSphere": (_ID, [_ID, _R]),
    "dGeomSetBody": (None, [_ID, _ID]),
    "dGeomDestroy": (None, [_ID]),
    "dGeomSetOffsetPosition": (None, [_ID, _R, _R, _R]),
    "dGeomSetOffsetQuaternion": (None, [_ID, ctypes.POINTER(dReal)]),
    "dCollide": (_I, [_ID, _ID, _I, ctypes.POINTER(_ContactGeom), _I]),
    "dBodyCreate": (_ID, [_ID]),
    "dMassSetParameters": (None, [ctypes.POINTER(_Mass)] + [_R] * 10),
    "dBodySetMass": (None, [_ID, ctypes.POINTER(_Mass)]),
    "dBodySetPosition": (None, [_ID, _R, _R, _R]),
    "dBodySetQuaternion": (None, [_ID, ctypes.POINTER(dReal)]),
    "dBodyGetPosition": (ctypes.POINTER(dReal), [_ID]),
    "dBodyGetQuaternion": (ctypes.POINTER(dReal), [_ID]),
    "dBodyGetLinearVel": (ctypes.POINTER(dReal), [_ID]),
    "dBodyGetAngularVel": (ctypes.POINTER(dReal), [_ID]),
    "dJointCreateHinge": (_ID, [_ID, _ID]),
    "dJointCreateAMotor": (_ID, [_ID, _ID]),
    "dJointCreateContact": (_ID, [_ID, _ID, ctypes.POINTER(_Contact)]),
    "dJointAttach": (None, [_ID, _ID, _ID]),
    "dJointSetHingeAnchor": (None, [_ID, _R, _R, _R]),
    "dJointSetHingeAxis": (None, [_ID, _R, _R, _R]),
    "dJointSetHingeParam": (None, [_ID, _I, _R]),
    "dJointGetHingeAngle": (_R, [_ID]),
    "dJointGetHingeAngleRate": (_R, [_ID]),
    "dJointGetHingeAnchor": (None, [_ID, ctypes.POINTER(dReal)]),
    "dJointGetHingeAnchor2": (None, [_ID, ctypes.POINTER(dReal)]),
    "dJointSetAMotorMode": (None, [_ID, _I]),
    "dJointSetAMotorNumAxes": (None, [_ID, _I]),
    "dJointSetAMotorAxis": (None, [_ID, _I, _I, _R, _R, _R]),
    "dJointSetAMotorParam": (None, [_ID, _I, _R]),
    "dJointGroupCreate": (_ID, [_I]),
    "dJointGroupEmpty": (None, [_ID]),
    "dJointGroupDestroy": (None, [_ID]),
}


@cache
def ode_library():
    """ODE's shared library with the prototypes set, initialised once; a clear error if
    it is not installed or is not built in double precision."""
    name = ctypes.util.find_library("ode") or _FALLBACK
    try:
        lib = ctypes.CDLL(name)
    except OSError as e:
        raise RuntimeError(
            f"ODE's shared library is not installed ({e}); on Debian: apt-get install libode-dev"
        ) from None
    for fn, (res, args) in _API.items():
        f = getattr(lib, fn)
        f.restype, f.argtypes = res, args
    lib.dInitODE2(0)
    if b"ODE_double_precision" not in lib.dGetConfiguration():
        raise RuntimeError(f"{name} is not built in double precision")
    return lib


def _quat(q) -> ctypes.Array:
    return (dReal * 4)(*[float(x) for x in q])


def _mat_to_quat(r: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0] * 4
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


class OdeBiped:
    """One ``BipedModel`` in an ODE world, standing in ``pose`` (base_pos, base_quat, q;
    default: ``model.standing_pose(slope_deg)``). Module docstring: the set-up."""

    def __init__(
        self,
        model,
        *,
        dt: float = 0.01,
        slope_deg: float = 0.0,
        transition_x: float | None = None,
        friction: float = np.inf,
        erp: float = 0.2,
        cfm: float = 1e-5,
        gravity: float = 9.81,
        max_contacts: int = MAX_CONTACTS,
        pose=None,
        contact_erp: float | None = None,
        contact_cfm: float | None = None,
        gyroscopic: bool = True,
        quickstep: int = 0,
        row_cfm: float | None = None,
        motor_cfm: float | None = None,
        stop_cfm: float | None = None,
        friction_cfm: float | None = None,
    ):
        if np.any(np.asarray(model.joint_armature) != 0.0):
            raise ValueError("ODE has no armature: build the model with joint_armature=0")
        lib = self.lib = ode_library()
        self.model, self.dt = model, dt
        self.max_contacts = max_contacts
        self.quickstep = int(quickstep)  # > 0: dWorldQuickStep with that many iterations
        # erp, cfm: the world's, so the joints', the stops' and (unless contact_erp,
        # contact_cfm: a contact's normal row only, ODE's soft_erp / soft_cfm) the contacts'.
        # ODE copies the world CFM into a joint's motor and stop rows when it is made; the
        # world CFM at step time goes to the hinges' positional rows and the friction
        # rows. row_cfm: the world CFM after the joints are made (motors and stops keep
        # cfm); motor_cfm, stop_cfm: the AMotors' dParamCFM, the hinges' dParamStopCFM;
        # friction_cfm: the friction rows' (ODE's force-dependent slip, slip1 = slip2).
        c = self._contact = _Contact()  # every contact's surface; step() sets its geom
        c.surface.mu = float("inf") if friction >= 1e6 else float(friction)
        for flag, name, value in (
            (CONTACT_SOFT_ERP, "soft_erp", contact_erp),
            (CONTACT_SOFT_CFM, "soft_cfm", contact_cfm),
            (CONTACT_SLIP1, "slip1", friction_cfm),
            (CONTACT_SLIP2, "slip2", friction_cfm),
        ):
            if value is not None:
                c.surface.mode |= flag
                setattr(c.surface, name, value)
        w = self.world = lib.dWorldCreate()
        lib.dWorldSetGravity(w, 0.0, 0.0, -gravity)
        lib.dWorldSetERP(w, erp)
        lib.dWorldSetCFM(w, cfm)
        self.space = lib.dSimpleSpaceCreate(None)
        self.group = lib.dJointGroupCreate(0)
        self.planes = []
        s = np.deg2rad(slope_deg)
        normal = (-np.sin(s), 0.0, np.cos(s))
        if transition_x is None:
            self.planes.append(lib.dCreatePlane(None, *normal, 0.0))
        else:
            self.planes.append(lib.dCreatePlane(None, 0.0, 0.0, 1.0, 0.0))
            # n . p = n . (transition_x, 0, 0): the ramp's line through (transition_x, 0)
            self.planes.append(lib.dCreatePlane(None, *normal, normal[0] * transition_x))
        if pose is None:
            pose = model.standing_pose(0.0 if transition_x is not None else slope_deg)
        base_pos, base_quat, q0 = pose
        # Bodies and hinges are made at q = 0 (ODE's hinge angle is 0 where its axis is
        # set), then every body is moved to the pose, so the angles read q0.
        self.bodies = []
        self._place(base_pos, base_quat, np.zeros(model.n_joints), create=True)
        pos, rot = model.body_world_poses(base_pos, base_quat, np.zeros(model.n_joints))
        self.hinges, self.motors = [], []
        for j in range(model.n_joints):
            c = int(model.joint_body[j])
            p = int(model.body_parent[c])
            h = lib.dJointCreateHinge(w, None)
            lib.dJointAttach(h, self.bodies[c], self.bodies[p] if p >= 0 else None)
            lib.dJointSetHingeAnchor(h, *pos[c])
            axis = rot[c] @ model.joint_axis[j]
            lib.dJointSetHingeAxis(h, *axis)
            lo, hi = float(model.joint_limit_lo[j]), float(model.joint_limit_hi[j])
            if max(abs(lo), abs(hi)) < 100.0:  # the model's free hinges have no stops
                lib.dJointSetHingeParam(h, PARAM_LO_STOP, lo)
                lib.dJointSetHingeParam(h, PARAM_HI_STOP, hi)
            m = lib.dJointCreateAMotor(w, None)
            lib.dJointAttach(m, self.bodies[c], self.bodies[p] if p >= 0 else None)
            lib.dJointSetAMotorMode(m, AMOTOR_USER)
            lib.dJointSetAMotorNumAxes(m, 1)
            lib.dJointSetAMotorAxis(m, 0, 1, *axis)
            lib.dJointSetAMotorParam(m, PARAM_FMAX, float(model.joint_max_torque[j]))
            if motor_cfm is not None:
                lib.dJointSetAMotorParam(m, PARAM_CFM, motor_cfm)
            if stop_cfm is not None:
                lib.dJointSetHingeParam(h, PARAM_STOP_CFM, stop_cfm)
            self.hinges.append(h)
            self.motors.append(m)
        self._place(base_pos, base_quat, q0)
        if row_cfm is not None:
            lib.dWorldSetCFM(w, row_cfm)
        if not gyroscopic:
            for b in self.bodies:
                lib.dBodySetGyroscopicMode(b, 0)
        if self.quickstep:
            lib.dWorldSetQuickStepNumIterations(w, self.quickstep)
        self._contacts = (_ContactGeom * max_contacts)()
        self.geom_body = list(model.geom_body)

    def _place(self, base_pos, base_quat, q, create=False):
        lib, m = self.lib, self.model
        pos, rot = m.body_world_poses(base_pos, base_quat, q)
        for b in range(m.n_bodies):
            com = pos[b] + rot[b] @ m.body_com[b]
            if create:
                body = lib.dBodyCreate(self.world)
                mass = _Mass()
                i3 = m.body_inertia[b]
                lib.dMassSetParameters(
                    ctypes.byref(mass), float(m.body_mass[b]), 0.0, 0.0, 0.0,
                    i3[0, 0], i3[1, 1], i3[2, 2], i3[0, 1], i3[0, 2], i3[1, 2],
                )  # fmt: skip
                lib.dBodySetMass(body, ctypes.byref(mass))
                self.bodies.append(body)
            lib.dBodySetPosition(self.bodies[b], *com)
            lib.dBodySetQuaternion(self.bodies[b], _quat(_mat_to_quat(rot[b])))
        if create:
            self.geoms = []
            for g in range(m.n_geoms):
                self.geoms.append(self._geom(g))

    def _geom(self, g: int):
        lib, m = self.lib, self.model
        t, size = m.geom_type[g], m.geom_size[g]
        if t == "box":
            geom = lib.dCreateBox(None, *(2.0 * size[:3]))
        elif t == "cylinder":
            geom = lib.dCreateCylinder(None, size[0], 2.0 * size[1])
        elif t == "capsule":
            geom = lib.dCreateCapsule(None, size[0], 2.0 * size[1])
        elif t == "sphere":
            geom = lib.dCreateSphere(None, size[0])
        else:
            raise ValueError(f"geom type {t!r} has no ODE geom")
        b = int(m.geom_body[g])
        lib.dGeomSetBody(geom, self.bodies[b])
        lib.dGeomSetOffsetPosition(geom, *(m.geom_pos[g] - m.body_com[b]))
        lib.dGeomSetOffsetQuaternion(geom, _quat(m.geom_quat[g]))
        return geom

    # -- reading the state

    def angles(self) -> np.ndarray:
        return np.array([self.lib.dJointGetHingeAngle(h) for h in self.hinges])

    def body_com(self) -> np.ndarray:
        """(n_bodies, 3) m: the bodies' centres of mass (ODE's body positions)."""
        out = np.empty((len(self.bodies), 3))
        for b, body in enumerate(self.bodies):
            p = self.lib.dBodyGetPosition(body)
            out[b] = p[0], p[1], p[2]
        return out

    def body_state(self) -> dict:
        """The bodies' maximal coordinates: {"com": (n_bodies, 3) m, "quat": (n_bodies, 4)
        (w, x, y, z), "vel": (n_bodies, 3) m/s of the COM, "omega": (n_bodies, 3) rad/s,
        world frame}, and the hinges' {"q", "qd"} (n_joints,)."""
        lib, n = self.lib, len(self.bodies)
        out = {k: np.empty((n, 4 if k == "quat" else 3)) for k in ("com", "quat", "vel", "omega")}
        for b, body in enumerate(self.bodies):
            for k, get, m in (
                ("com", lib.dBodyGetPosition, 3),
                ("quat", lib.dBodyGetQuaternion, 4),
                ("vel", lib.dBodyGetLinearVel, 3),
                ("omega", lib.dBodyGetAngularVel, 3),
            ):
                p = get(body)
                out[k][b] = p[:m]
        out["q"] = self.angles()
        out["qd"] = np.array([lib.dJointGetHingeAngleRate(h) for h in self.hinges])
        return out

    def com(self) -> np.ndarray:
        return self.model.body_mass @ self.body_com() / self.model.body_mass.sum()

    def hinge_separation(self) -> float:
        """m: the largest distance between a hinge's anchor on its two bodies (maximal
        coordinates let them part under load; the joint ERP pulls them back)."""
        a1, a2 = _V3(), _V3()
        sep = 0.0
        for h in self.hinges:
            self.lib.dJointGetHingeAnchor(h, a1)
            self.lib.dJointGetHingeAnchor2(h, a2)
            sep = max(sep, float(np.linalg.norm(np.array(a1[:3]) - np.array(a2[:3]))))
        return sep

    # -- stepping

    def step(self, rates) -> dict:
        """One ``dWorldStep`` with the motors' target rates (rad/s). Returns this step's
        contacts: {"body": (n,) the model body each point touches, "depth": (n,) m}."""
        lib, c = self.lib, self._contact
        for m, r in zip(self.motors, rates, strict=True):
            lib.dJointSetAMotorParam(m, PARAM_VEL, float(r))
        bodies, depths = [], []
        for g, geom in enumerate(self.geoms):
            for plane in self.planes:
                n = lib.dCollide(
                    geom, plane, self.max_contacts, self._contacts, ctypes.sizeof(_ContactGeom)
                )
                for i in range(n):
                    c.geom = self._contacts[i]
                    j = lib.dJointCreateContact(self.world, self.group, ctypes.byref(c))
                    lib.dJointAttach(j, self.bodies[self.geom_body[g]], None)
                    bodies.append(self.geom_body[g])
                    depths.append(self._contacts[i].depth)
        if self.quickstep:
            lib.dWorldQuickStep(self.world, self.dt)
        else:
            lib.dWorldStep(self.world, self.dt)
        lib.dJointGroupEmpty(self.group)
        return {"body": np.array(bodies, int), "depth": np.array(depths)}

    def close(self) -> None:
        if self.world:
            for g in self.geoms + self.planes:
                self.lib.dGeomDestroy(g)
            self.lib.dJointGroupDestroy(self.group)
            self.lib.dSpaceDestroy(self.space)
            self.lib.dWorldDestroy(self.world)
            self.world = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def ode_run(
    model,
    o,
    *,
    name="ODE",
    n_steps=None,
    slope_deg=0.0,
    transition_x=None,
    friction=1e6,
    band=None,
    height=None,
    height_of="com",
    erp=0.2,
    cfm=1e-5,
    max_contacts=MAX_CONTACTS,
    engine=None,
    **mapping,
):
    """ODE driven by the outputs o (T, n_joints) through the mapping, as
    ``bench.engines.mujoco_run`` drives MuJoCo: from the standing pose, for o's steps (at
    most ``n_steps``) or until the pose leaves the band. Returns an ``engines.Trace``
    (notes: "max_depth_mm", "max_sep_mm", the largest hinge-anchor separation).
    ``engine``: more ``OdeBiped`` keywords (contact_erp, contact_cfm, gyroscopic,
    quickstep)."""
    from bench.engines import BAND, _feet, engine_trace, servo_rate, z_height

    band = BAND if band is None else band
    sim = OdeBiped(
        model, slope_deg=slope_deg, transition_x=transition_x, friction=friction,
        erp=erp, cfm=cfm, max_contacts=max_contacts, **(engine or {}),
    )  # fmt: skip
    feet = list(_feet(model))
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    height = z_height if height is None else height
    n = len(o) if n_steps is None else min(n_steps, len(o))
    com, q, foot_z, contacts = [], [], [], [np.zeros(2, int)]
    other, ended, h0, depth, sep = 0, "time", None, 0.0, 0.0
    try:
        for k in range(n + 1):
            if k:
                got = sim.step(servo_rate(o[k - 1], sim.angles(), lo, hi, **mapping))
                count = np.array([(got["body"] == f).sum() for f in feet])
                contacts.append(count)
                other += len(got["body"]) - int(count.sum())
                depth = max(depth, float(got["depth"].max(initial=0.0)))
                sep = max(sep, sim.hinge_separation())
            coms = sim.body_com()
            c = model.body_mass @ coms / model.body_mass.sum()
            com.append(c)
            q.append(sim.angles())
            foot_z.append(coms[feet, 2])
            h = float(height(coms[0] if height_of == "base" else c))
            h0 = h if h0 is None else h0
            if h < band[0] * h0 or h > band[1] * h0:
                ended = "low" if h < band[0] * h0 else "high"
                break
    finally:
        sim.close()
    tr = engine_trace(name, com, q, foot_z, contacts, o[:n], ended, other)
    tr.notes["max_depth_mm"] = 1e3 * depth
    tr.notes["max_sep_mm"] = 1e3 * sep
    return tr
