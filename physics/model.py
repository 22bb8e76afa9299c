"""The bipeds of Santos & Campo (2012), Sect. 5 and Table 1, as plain NumPy arrays.

A model is static data only (topology, shapes, masses, limits); it holds no state and
knows nothing of Taichi. Arrays follow MuJoCo's ``<element>_<quantity>`` naming so the
MuJoCo benchmark can write an MJCF from them.

Frames: world z up, walking direction +x, lateral +y. Every body frame sits at the joint
that moves it (the floating base at its own centre), and at q = 0 every body frame is
parallel to the world (``body_quat`` is identity for the bipeds). Quaternions are
(w, x, y, z).

Hinge sign convention (all hinges turn about the lateral axis, so the paper's ranges
read anatomically):

- hip and shoulder: axis -y, so a positive angle swings the limb *forward*
  (flexion up to 0.75 pi, extension to -pi/6);
- knee: axis -y, so the negative range [-0.75 pi, 0] swings the shank *backward*;
- ankle: axis +y, so the negative range [-0.25 pi, 0] lifts the toe (dorsiflexion),
  which is what a foot needs to clear the ground in swing and to stand on the
  uphill slope with the legs vertical;
- neck (complete biped, 9th joint): axis -y, positive nods the head forward, range
  [-pi/6, pi/6] (our choice; the paper gives none).

Body order puts each parent before its children and body ``b >= 1`` is moved by joint
``b - 1`` (the solver relies on it). Joint order is the CTRNN neuron order: left hip,
left knee, left ankle, right hip, right knee, right ankle, then for the complete biped
left shoulder, right shoulder and the neck.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import numpy as np

GEOM_TYPES = ("box", "cylinder", "capsule", "sphere")
KINDS = ("simple", "complete", "box", "pendulum", "chain")

_PI = np.pi
_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])
_LEFT, _RIGHT = 1.0, -1.0  # sign of y for the left and right side


@dataclass(frozen=True)
class BipedModel:
    """Static articulated model: a base (floating or fixed) plus actuated hinges.

    Attributes:
        kind: "simple" | "complete" | "box" | "pendulum" | "chain".
        n_bodies, n_joints, n_geoms: counts.
        n_base_dofs: 6 for a floating base, 0 for a base welded to the world.
        n_dofs: n_base_dofs + n_joints.
        body_name: (n_bodies,) str.
        body_parent: (n_bodies,) int, -1 for the base.
        body_pos: (n_bodies, 3) m, body frame origin in the parent frame at q = 0
            (for the base: its default world position).
        body_quat: (n_bodies, 4) body frame orientation in the parent frame, (w, x, y, z).
        body_mass: (n_bodies,) kg.
        body_com: (n_bodies, 3) m, centre of mass in the body frame.
        body_inertia: (n_bodies, 3, 3) kg m^2, about the com, body frame axes.
        joint_name: (n_joints,) str.
        joint_body: (n_joints,) int, the child body the hinge moves (= joint index + 1).
        joint_axis: (n_joints, 3) unit hinge axis in the child body frame (through its origin).
        joint_limit_lo, joint_limit_hi: (n_joints,) rad.
        joint_max_torque: (n_joints,) N m, the motor's torque bound (ODE's FMax).
        joint_armature: (n_joints,) kg m^2, rotor inertia added to the hinge's diagonal of
            the mass matrix (MuJoCo's armature; ODE has none, the default is small).
        geom_body: (n_geoms,) int.
        geom_type: (n_geoms,) str, one of GEOM_TYPES.
        geom_pos: (n_geoms, 3) m, body frame.
        geom_quat: (n_geoms, 4) body frame, (w, x, y, z).
        geom_size: (n_geoms, 3) m; box: half-extents; cylinder and capsule: radius,
            half-length along the geom's local z, 0; sphere: radius, 0, 0.
        density: kg/m^3 used for every body (mass proportional to volume).
        mass_scale: factor applied to every mass and inertia.
        params: the keyword arguments the model was built with.
    """

    kind: str
    n_base_dofs: int
    body_name: tuple
    body_parent: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    body_mass: np.ndarray
    body_com: np.ndarray
    body_inertia: np.ndarray
    joint_name: tuple
    joint_body: np.ndarray
    joint_axis: np.ndarray
    joint_limit_lo: np.ndarray
    joint_limit_hi: np.ndarray
    joint_max_torque: np.ndarray
    joint_armature: np.ndarray
    geom_body: np.ndarray
    geom_type: tuple
    geom_pos: np.ndarray
    geom_quat: np.ndarray
    geom_size: np.ndarray
    density: float
    mass_scale: float
    params: dict = field(default_factory=dict)

    @property
    def n_bodies(self) -> int:
        return len(self.body_name)

    @property
    def n_joints(self) -> int:
        return len(self.joint_name)

    @property
    def n_geoms(self) -> int:
        return len(self.geom_type)

    @property
    def n_dofs(self) -> int:
        return self.n_base_dofs + self.n_joints

    @property
    def total_mass(self) -> float:
        return float(self.body_mass.sum())

    def body_world_poses(self, base_pos, base_quat, joint_q):
        """Forward kinematics in NumPy (float64).

        Args:
            base_pos: (3,) m. base_quat: (4,) (w, x, y, z). joint_q: (n_joints,) rad.
        Returns:
            (pos (n_bodies, 3) m, rot (n_bodies, 3, 3)) of each body frame in the world.
        """
        pos = np.zeros((self.n_bodies, 3))
        rot = np.zeros((self.n_bodies, 3, 3))
        pos[0] = base_pos
        rot[0] = quat_to_mat(np.asarray(base_quat, float))
        for b in range(1, self.n_bodies):
            p = self.body_parent[b]
            j = b - 1
            r_local = quat_to_mat(self.body_quat[b]) @ axis_angle_mat(
                self.joint_axis[j], float(joint_q[j])
            )
            pos[b] = pos[p] + rot[p] @ self.body_pos[b]
            rot[b] = rot[p] @ r_local
        return pos, rot

    def standing_pose(self, slope_deg: float = 0.0, joint_offset=None):
        """A pose with the model resting on the ground plane, touching it (z up).

        The bipeds stand upright with hips and knees straight; on a slope (rising
        along +x) the ankles dorsiflex by the slope angle so the soles lie flat on it.
        ``joint_offset`` (n_joints,) rad is added to those angles, clipped to the joint
        limits, and the body is lifted until its lowest point touches the plane (a
        perturbed initial pose). The ground plane passes through the world origin.

        Returns:
            (base_pos (3,) m, base_quat (4,) (w, x, y, z), joint_q (n_joints,) rad).
        """
        s = np.deg2rad(slope_deg)
        q = np.zeros(self.n_joints)
        for j, name in enumerate(self.joint_name):
            if name.endswith("ankle"):
                q[j] = -s if s != 0.0 else 0.0
        if joint_offset is not None:
            q = np.clip(q + np.asarray(joint_offset, dtype=np.float64),
                        self.joint_limit_lo, self.joint_limit_hi)  # fmt: skip
        base_quat = _IDENTITY_QUAT.copy()
        base_pos = self.body_pos[0].copy()
        if self.n_base_dofs == 0:
            return base_pos, base_quat, q
        base_pos[0] = base_pos[1] = 0.0
        base_pos[2] = 0.0
        normal = np.array([-np.sin(s), 0.0, np.cos(s)])
        pos, rot = self.body_world_poses(base_pos, base_quat, q)
        dist = []
        for g in range(self.n_geoms):
            b = self.geom_body[g]
            for p_local, radius in geom_sample_points(
                self.geom_type[g], self.geom_pos[g], self.geom_quat[g], self.geom_size[g]
            ):
                dist.append(normal @ (pos[b] + rot[b] @ p_local) - radius)
        # Lift along z until the lowest point touches the tilted plane.
        base_pos[2] = -min(dist) / np.cos(s)
        return base_pos, base_quat, q


# ----------------------------------------------------------------------------- maths


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` rad about ``axis``."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * a])


def axis_angle_mat(axis, angle: float) -> np.ndarray:
    return quat_to_mat(axis_angle_quat(axis, angle))


def geom_volume(gtype: str, size: np.ndarray) -> float:
    """Volume (m^3) of a geom from its size (see BipedModel.geom_size)."""
    if gtype == "box":
        return 8.0 * size[0] * size[1] * size[2]
    if gtype == "cylinder":
        return _PI * size[0] ** 2 * 2.0 * size[1]
    if gtype == "capsule":
        return _PI * size[0] ** 2 * 2.0 * size[1] + 4.0 / 3.0 * _PI * size[0] ** 3
    if gtype == "sphere":
        return 4.0 / 3.0 * _PI * size[0] ** 3
    raise ValueError(f"unknown geom type {gtype!r}; valid: {', '.join(GEOM_TYPES)}")


def geom_inertia_local(gtype: str, size: np.ndarray, mass: float) -> np.ndarray:
    """Inertia (3, 3) kg m^2 of a solid geom about its centre, in the geom frame."""
    if gtype == "box":
        a, b, c = 2.0 * size
        return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    if gtype == "cylinder":
        r, h = size[0], 2.0 * size[1]
        ixx = mass * (3 * r * r + h * h) / 12.0
        return np.diag([ixx, ixx, mass * r * r / 2.0])
    if gtype == "sphere":
        return np.eye(3) * 0.4 * mass * size[0] ** 2
    if gtype == "capsule":
        # Cylinder plus two hemispheres (parallel-axis theorem for the caps).
        r, hl = size[0], size[1]
        vc, vs = _PI * r * r * 2 * hl, 4.0 / 3.0 * _PI * r**3
        mc, ms = mass * vc / (vc + vs), mass * vs / (vc + vs)
        ic_xx = mc * (3 * r * r + 4 * hl * hl) / 12.0
        is_xx = ms * (0.4 * r * r + hl * hl + 0.75 * hl * r)
        izz = mc * r * r / 2.0 + 0.4 * ms * r * r
        return np.diag([ic_xx + is_xx, ic_xx + is_xx, izz])
    raise ValueError(f"unknown geom type {gtype!r}; valid: {', '.join(GEOM_TYPES)}")


def geom_sample_points(gtype: str, pos, quat, size, n_rim: int = 8):
    """Candidate contact points of a geom in its body frame: list of (point (3,), radius).

    Box: the 8 corners (radius 0). Cylinder: ``n_rim`` points on each end rim (radius 0).
    Capsule: the two end-sphere centres (radius = capsule radius). Sphere: the centre.
    """
    r = quat_to_mat(np.asarray(quat, float))
    pos = np.asarray(pos, float)
    out = []
    if gtype == "box":
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    out.append((pos + r @ (np.array([sx, sy, sz]) * size), 0.0))
    elif gtype == "cylinder":
        for sz in (-1, 1):
            for k in range(n_rim):
                a = 2 * _PI * k / n_rim
                p = np.array([size[0] * np.cos(a), size[0] * np.sin(a), sz * size[1]])
                out.append((pos + r @ p, 0.0))
    elif gtype == "capsule":
        for sz in (-1, 1):
            out.append((pos + r @ np.array([0.0, 0.0, sz * size[1]]), float(size[0])))
    elif gtype == "sphere":
        out.append((pos.copy(), float(size[0])))
    else:
        raise ValueError(f"unknown geom type {gtype!r}; valid: {', '.join(GEOM_TYPES)}")
    return out


# ----------------------------------------------------------------------------- builder


class _Builder:
    def __init__(self, density: float, mass_scale: float, armature: float = 0.0):
        self.density, self.mass_scale, self.armature = density, mass_scale, armature
        self.bodies: list[dict] = []
        self.joints: list[dict] = []
        self.geoms: list[dict] = []

    def body(self, name, parent, pos, joint=None):
        self.bodies.append(dict(name=name, parent=parent, pos=np.asarray(pos, float)))
        if joint is not None:
            self.joints.append(dict(joint, body=len(self.bodies) - 1))
        return len(self.bodies) - 1

    def geom(self, body, gtype, pos, size, quat=_IDENTITY_QUAT):
        self.geoms.append(
            dict(
                body=body,
                type=gtype,
                pos=np.asarray(pos, float),
                quat=np.asarray(quat, float),
                size=np.asarray(size, float),
            )
        )

    def build(self, kind, n_base_dofs, params) -> BipedModel:
        nb = len(self.bodies)
        mass = np.zeros(nb)
        com = np.zeros((nb, 3))
        inertia = np.zeros((nb, 3, 3))
        for b in range(nb):
            gs = [g for g in self.geoms if g["body"] == b]
            ms = [self.density * geom_volume(g["type"], g["size"]) for g in gs]
            m = sum(ms)
            c = sum(mi * g["pos"] for mi, g in zip(ms, gs, strict=True)) / m
            inert = np.zeros((3, 3))
            for mi, g in zip(ms, gs, strict=True):
                r = quat_to_mat(g["quat"])
                d = g["pos"] - c
                inert += r @ geom_inertia_local(g["type"], g["size"], mi) @ r.T
                inert += mi * (d @ d * np.eye(3) - np.outer(d, d))
            mass[b], com[b], inertia[b] = m, c, inert
        mass *= self.mass_scale
        inertia *= self.mass_scale
        for j, jt in enumerate(self.joints):
            if jt["body"] != j + 1:
                raise ValueError("internal: body b must be moved by joint b - 1")
        return BipedModel(
            kind=kind,
            n_base_dofs=n_base_dofs,
            body_name=tuple(b["name"] for b in self.bodies),
            body_parent=np.array([b["parent"] for b in self.bodies], dtype=np.int32),
            body_pos=np.array([b["pos"] for b in self.bodies]),
            body_quat=np.tile(_IDENTITY_QUAT, (nb, 1)),
            body_mass=mass,
            body_com=com,
            body_inertia=inertia,
            joint_name=tuple(j["name"] for j in self.joints),
            joint_body=np.array([j["body"] for j in self.joints], dtype=np.int32),
            joint_axis=np.array([j["axis"] for j in self.joints], float).reshape(-1, 3),
            joint_limit_lo=np.array([j["lo"] for j in self.joints], float),
            joint_limit_hi=np.array([j["hi"] for j in self.joints], float),
            joint_max_torque=np.array([j["fmax"] for j in self.joints], float),
            joint_armature=np.array([j.get("armature", self.armature) for j in self.joints], float),
            geom_body=np.array([g["body"] for g in self.geoms], dtype=np.int32),
            geom_type=tuple(g["type"] for g in self.geoms),
            geom_pos=np.array([g["pos"] for g in self.geoms]),
            geom_quat=np.array([g["quat"] for g in self.geoms]),
            geom_size=np.array([g["size"] for g in self.geoms]),
            density=self.density,
            mass_scale=self.mass_scale,
            params=dict(params),
        )


# Table 1 dimensions (m).
HIP_LENGTH, HIP_RADIUS = 0.2, 0.05
LEG_LENGTH, LEG_RADIUS = 0.5, 0.05
TRUNK_SIZE = (0.1, 0.2, 0.7)  # ODE box lengths (x, y, z): depth, width, height
HEAD_RADIUS = 0.08
ARM_LENGTH = 0.5
FOOT_BOX = (0.005, 0.1, 0.01)  # ODE box lengths (x, y, z) of one sole segment
N_FOOT_BOXES = 6
CONTACT_POINTS = ("hull", "all")  # which geom sample points are contact candidates

HIP_RANGE = (-_PI / 6, 0.75 * _PI)
KNEE_RANGE = (-0.75 * _PI, 0.0)
ANKLE_RANGE = (-0.25 * _PI, 0.0)
SHOULDER_RANGE = (-_PI / 6, 0.75 * _PI)
NECK_RANGE = (-_PI / 6, _PI / 6)

_AXIS_FLEX = (0.0, -1.0, 0.0)  # hip, knee, shoulder, neck: positive swings forward
_AXIS_ANKLE = (0.0, 1.0, 0.0)  # ankle: negative lifts the toe


def _add_leg(bld: _Builder, side: str, parent: int, hip_pos, fmax: float, foot, leg):
    thigh_length, shank_length, radius = leg
    lo, hi = HIP_RANGE
    thigh = bld.body(
        f"{side}_thigh",
        parent,
        hip_pos,
        joint=dict(name=f"{side}_hip", axis=_AXIS_FLEX, lo=lo, hi=hi, fmax=fmax),
    )
    bld.geom(thigh, "cylinder", (0.0, 0.0, -thigh_length / 2), (radius, thigh_length / 2, 0.0))
    lo, hi = KNEE_RANGE
    shank = bld.body(
        f"{side}_shank",
        thigh,
        (0.0, 0.0, -thigh_length),
        joint=dict(name=f"{side}_knee", axis=_AXIS_FLEX, lo=lo, hi=hi, fmax=fmax),
    )
    bld.geom(shank, "cylinder", (0.0, 0.0, -shank_length / 2), (radius, shank_length / 2, 0.0))
    lo, hi = ANKLE_RANGE
    foot_arc_deg, segment_length = foot
    foot_body = bld.body(
        f"{side}_foot",
        shank,
        (0.0, 0.0, -shank_length),
        joint=dict(name=f"{side}_ankle", axis=_AXIS_ANKLE, lo=lo, hi=hi, fmax=fmax),
    )
    half = np.array([segment_length, FOOT_BOX[1], FOOT_BOX[2]]) / 2
    for pos, quat in foot_segments(foot_arc_deg, segment_length):
        bld.geom(foot_body, "box", pos, half, quat)


def foot_segments(foot_arc_deg: float, segment_length: float = FOOT_BOX[0]):
    """Poses (pos, quat) in the foot frame of the sole's 6 boxes.

    Table 1's box lengths are read as ODE's (lx, ly, lz), as for the trunk: 5 mm along
    the foot (``segment_length``), 10 cm across it, 1 cm thick, so the six segments make
    a 3 cm sole. They sit edge to edge on a circular arch whose ends are lower than its
    middle: seen from the ground the sole is concave, so a foot rests on its heel and toe
    segments. Consecutive
    segments turn by ``foot_arc_deg`` about y; the middle of the arch's top touches the
    ankle (the foot frame origin).
    """
    n = N_FOOT_BOXES
    lx, lz = segment_length, FOOT_BOX[2]
    out = []
    if foot_arc_deg <= 0.0:
        for k in range(n):
            out.append((np.array([(k - (n - 1) / 2) * lx, 0.0, -lz / 2]), _IDENTITY_QUAT))
        return out
    delta = np.deg2rad(foot_arc_deg)
    radius = lx / 2 / np.tan(delta / 2)  # segment centre-line radius so edges meet
    centre = np.array([0.0, 0.0, -radius - lz / 2])
    for k in range(n):
        th = (k - (n - 1) / 2) * delta
        pos = centre + radius * np.array([np.sin(th), 0.0, np.cos(th)])
        out.append((pos, axis_angle_quat((0.0, 1.0, 0.0), th)))
    return out


def build_model(
    kind: str = "simple",
    *,
    density: float = 1000.0,
    mass_scale: float = 1.0,
    arm_radius: float = 0.05,
    ninth_joint: str = "neck",
    motor_max_torque: float = 50.0,
    joint_armature: float = 0.01,
    foot_arc_deg: float = 6.0,
    foot_segment_length: float = FOOT_BOX[0],
    leg_spacing: float = HIP_LENGTH,
    thigh_length: float = LEG_LENGTH,
    shank_length: float = LEG_LENGTH,
    leg_radius: float = LEG_RADIUS,
    contact_points: str = "hull",
    box_size=(0.1, 0.1, 0.1),
    pendulum_length: float = 1.0,
    bob_radius: float = 0.05,
    chain_links: int = 3,
) -> BipedModel:
    """Build one of the models.

    Args:
        kind: "simple" (Table 1 simple structure, 6 joints), "complete" (9 joints),
            "box" (one free box, for contact tests), "pendulum" (a sphere on a massless
            rod: a welded base, one hinge), "chain" (welded base, ``chain_links``
            hinged cylinders, no limits; for energy tests).
        density: kg/m^3, the same for every body (mass proportional to volume).
        mass_scale: multiplies every mass and inertia (the paper's massX2, massX5).
        arm_radius: m. Table 1 prints 0.2 m, which would make each arm 63 kg against a
            14 kg trunk; we read it as a typo for the legs' 0.05 m.
        ninth_joint: "neck" (a nodding head hinge) - the only reading implemented.
        motor_max_torque: N m, every motor's torque bound (ODE's dParamFMax).
        joint_armature: kg m^2, rotor inertia of every actuated hinge (0 for the test
            kinds "pendulum" and "chain", whose hinges are passive).
        foot_arc_deg: degrees between consecutive sole segments (0 = flat sole).
        foot_segment_length: m, each sole segment's length along the foot (Table 1: 0.005,
            a 3 cm sole; see docs/interpretation.md, Physics).
        leg_spacing: m, lateral distance between the two hip joints (the hip cylinder's
            length for the simple biped).
        thigh_length, shank_length, leg_radius: m, the legs' cylinders (Table 1: 0.5,
            0.5 and 0.05); the hip (the trunk for "complete") stands 0.02 m above the
            straight legs.
        contact_points: "hull": only the candidate points on each body's convex hull
            (the only ones a plane can touch first); "all": every box corner, rim point
            and sphere, as ODE collides each box geom of a foot with the plane, so that
            a foot sunk into the ground also touches with the arch's inner corners
            (physics/contacts.py).
        box_size: full side lengths (m) of the "box" kind.
        pendulum_length: m, pivot to bob centre for "pendulum"; link length for "chain".
        bob_radius: m, sphere radius of the pendulum bob.
        chain_links: number of links of "chain".
    """
    params = dict(
        kind=kind,
        density=density,
        mass_scale=mass_scale,
        arm_radius=arm_radius,
        ninth_joint=ninth_joint,
        motor_max_torque=motor_max_torque,
        joint_armature=joint_armature,
        foot_arc_deg=foot_arc_deg,
        foot_segment_length=foot_segment_length,
        contact_points=contact_points,
        leg_spacing=leg_spacing,
        thigh_length=thigh_length,
        shank_length=shank_length,
        leg_radius=leg_radius,
    )
    if contact_points not in CONTACT_POINTS:
        raise ValueError(f"contact_points must be one of {CONTACT_POINTS}, not {contact_points!r}")
    if kind in ("pendulum", "chain"):
        joint_armature = 0.0
    bld = _Builder(density, mass_scale, joint_armature)
    fmax = float(motor_max_torque)
    half_w = leg_spacing / 2
    foot = (foot_arc_deg, foot_segment_length)
    leg = (thigh_length, shank_length, leg_radius)
    z_hip = thigh_length + shank_length + 0.02
    if kind == "simple":
        # Base frame at the hip cylinder's centre; the hinges sit at its two ends.
        base = bld.body("hip", -1, (0.0, 0.0, z_hip))
        cyl_y = axis_angle_quat((1.0, 0.0, 0.0), _PI / 2)  # local z -> world y
        bld.geom(base, "cylinder", (0.0, 0.0, 0.0), (HIP_RADIUS, leg_spacing / 2, 0.0), cyl_y)
        _add_leg(bld, "left", base, (0.0, half_w, 0.0), fmax, foot, leg)
        _add_leg(bld, "right", base, (0.0, -half_w, 0.0), fmax, foot, leg)
        return bld.build(kind, 6, params)
    if kind == "complete":
        if ninth_joint != "neck":
            raise ValueError(f"unknown ninth_joint {ninth_joint!r}; valid: neck")
        tx, ty, tz = TRUNK_SIZE
        base = bld.body("trunk", -1, (0.0, 0.0, z_hip + tz / 2))
        bld.geom(base, "box", (0.0, 0.0, 0.0), (tx / 2, ty / 2, tz / 2))
        _add_leg(bld, "left", base, (0.0, half_w, -tz / 2), fmax, foot, leg)
        _add_leg(bld, "right", base, (0.0, -half_w, -tz / 2), fmax, foot, leg)
        lo, hi = SHOULDER_RANGE
        for side, sgn in (("left", _LEFT), ("right", _RIGHT)):
            arm = bld.body(
                f"{side}_arm",
                base,
                (0.0, sgn * (ty / 2 + arm_radius), tz / 2 - arm_radius),
                joint=dict(name=f"{side}_shoulder", axis=_AXIS_FLEX, lo=lo, hi=hi, fmax=fmax),
            )
            bld.geom(arm, "cylinder", (0.0, 0.0, -ARM_LENGTH / 2), (arm_radius, ARM_LENGTH / 2, 0))
        lo, hi = NECK_RANGE
        head = bld.body(
            "head",
            base,
            (0.0, 0.0, tz / 2),
            joint=dict(name="neck", axis=_AXIS_FLEX, lo=lo, hi=hi, fmax=fmax),
        )
        bld.geom(head, "sphere", (0.0, 0.0, HEAD_RADIUS), (HEAD_RADIUS, 0.0, 0.0))
        return bld.build(kind, 6, params)
    if kind == "box":
        base = bld.body("box", -1, (0.0, 0.0, box_size[2] / 2))
        bld.geom(base, "box", (0.0, 0.0, 0.0), np.asarray(box_size, float) / 2)
        return bld.build(kind, 6, params)
    if kind == "pendulum":
        # A welded pivot body (tiny sphere, carries no dynamics) and one hinge about y.
        base = bld.body("pivot", -1, (0.0, 0.0, 2.0))
        bld.geom(base, "sphere", (0.0, 0.0, 0.0), (0.01, 0.0, 0.0))
        big = 1e3
        bob = bld.body(
            "bob",
            base,
            (0.0, 0.0, 0.0),
            joint=dict(name="hinge", axis=(0, 1, 0), lo=-big, hi=big, fmax=0.0),
        )
        bld.geom(bob, "sphere", (0.0, 0.0, -pendulum_length), (bob_radius, 0.0, 0.0))
        return bld.build(kind, 0, params)
    if kind == "chain":
        base = bld.body("anchor", -1, (0.0, 0.0, 1.0 + chain_links * pendulum_length))
        bld.geom(base, "sphere", (0.0, 0.0, 0.0), (0.01, 0.0, 0.0))
        parent, big = base, 1e3
        for k in range(chain_links):
            link = bld.body(
                f"link{k}",
                parent,
                (0.0, 0.0, 0.0 if k == 0 else -pendulum_length),
                joint=dict(name=f"hinge{k}", axis=(0, 1, 0), lo=-big, hi=big, fmax=0.0),
            )
            bld.geom(link, "cylinder", (0, 0, -pendulum_length / 2), (0.05, pendulum_length / 2, 0))
            parent = link
        return bld.build(kind, 0, params)
    raise ValueError(f"unknown model kind {kind!r}; valid: {', '.join(KINDS)}")


# The keyword defaults of build_model, the one place they are written: the run config's
# [physics] table (runner.config.schema_body) takes its defaults from here.
BUILD_DEFAULTS = {
    name: p.default
    for name, p in inspect.signature(build_model).parameters.items()
    if p.default is not inspect.Parameter.empty
}
