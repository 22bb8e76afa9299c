"""MJCF for MuJoCo from a ``physics.model.BipedModel``: the benchmark's reference model.

The MJCF copies the model exactly where the two engines can agree: the kinematic tree
(body frames at the joints, ``body_pos``/``body_quat``), the inertials (explicit
``<inertial>`` with the model's mass, com and full inertia tensor, never derived from
geoms), hinge axes, limits and armature (``joint_armature``, the rotor inertia our
solver adds to the hinge's diagonal of the mass matrix, as MuJoCo's ``armature`` does),
and the collision geoms. The ground is a plane through
the world origin tilted about y by ``slope_deg`` (rising along +x, as in
``BipedModel.standing_pose``); gravity stays -z.

What cannot be copied is the motor. ODE (and our solver) treat a motor as a velocity
constraint with a torque bound (``dParamVel``/``dParamFMax``): the target velocity is
reached within one step when the bound allows. MuJoCo has no such constraint; the
nearest element is a velocity servo, torque = kv (u - qdot) clamped to
``forcerange = +-joint_max_torque``. We take the stiffest servo each integrator can
carry, up to an ODE-like stiffness that saturates at a velocity error of ``V_SAT``:
kv_j = fmax_j / V_SAT with ``implicitfast`` (which integrates the servo's -kv qdot
implicitly, so any kv is stable), and with ``Euler`` (explicit in actuator forces, stable
only for kv dt / M_jj < 2) additionally capped at kv_j <= EULER_GAIN * M_jj / dt, with
M_jj the joint-space inertia at the standing pose. The feet weigh 30 g, so under Euler
the ankle servos are nearly passive: a known limit of explicit servos, not of the model.

Contacts: only geom-vs-ground, as in our solver (biped geoms have contype 2 and
conaffinity 1, the plane contype 1 and conaffinity 2, so biped geoms never touch each
other). condim 3 (normal + 2 friction directions), friction ``mu`` for
sliding, elliptic friction cone (the pyramidal default fails at large mu; see
``mjcf_string``), MuJoCo's default solref/solimp and impratio unless given.
"""

from __future__ import annotations

import numpy as np

# Joint ranges at or beyond this (rad) are written unlimited (the model's free hinges).
_UNLIMITED_RAD = 100.0
# MuJoCo's defaults for the contact softness (solref: time constant, damping ratio;
# solimp: dmin, dmax, width). timeconst 0.02 s = 2 dt is the stiffest MuJoCo advises.
DEFAULT_SOLREF = (0.02, 1.0)
DEFAULT_SOLIMP = (0.9, 0.95, 0.001)
INTEGRATORS = ("Euler", "implicitfast")
# Velocity error (rad/s) at which the stiff servo reaches its torque bound.
V_SAT = 0.5
# Fraction of a joint's velocity error the servo removes per step (stable below 2).
SERVO_GAIN = 0.5


def _f(values) -> str:
    # repr is the shortest text that reads back to the same float64.
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _full_inertia(i3: np.ndarray) -> str:
    # MuJoCo's fullinertia order: ixx iyy izz ixy ixz iyz.
    return _f([i3[0, 0], i3[1, 1], i3[2, 2], i3[0, 1], i3[0, 2], i3[1, 2]])


def _geom_xml(model, g: int) -> str:
    gtype = model.geom_type[g]
    size = model.geom_size[g]
    if gtype == "box":
        size_s = _f(size[:3])
    elif gtype in ("cylinder", "capsule"):
        size_s = _f(size[:2])
    elif gtype == "sphere":
        size_s = _f(size[:1])
    else:
        raise ValueError(f"unknown geom type {gtype!r}")
    # mass 0: the body's <inertial> is the only source of mass.
    return (
        f'<geom name="g{g}" type="{gtype}" size="{size_s}" pos="{_f(model.geom_pos[g])}" '
        f'quat="{_f(model.geom_quat[g])}" mass="0" contype="2" conaffinity="1"/>'
    )


def _joint_armature(model) -> np.ndarray:
    """(n_joints,) kg m^2 rotor inertia; models from before physics had it have none."""
    return np.asarray(getattr(model, "joint_armature", np.zeros(model.n_joints)), float)


def _is_limited(model, j: int) -> bool:
    lo, hi = model.joint_limit_lo[j], model.joint_limit_hi[j]
    return max(abs(lo), abs(hi)) < _UNLIMITED_RAD


def mjcf_string(
    model,
    *,
    kv=1.0,
    dt: float = 0.01,
    gravity: float = 9.81,
    slope_deg: float = 0.0,
    friction: float = 1.0,
    integrator: str = "Euler",
    solref=DEFAULT_SOLREF,
    solimp=DEFAULT_SOLIMP,
    iterations: int = 100,
    cone: str = "elliptic",
) -> str:
    """The MJCF text of ``model``.

    Args:
        model: a ``physics.model.BipedModel``.
        kv: velocity-servo gain (N m s/rad), a scalar or one per joint.
        dt: timestep (s). gravity: m/s^2 (downwards). slope_deg: ground tilt about y.
        friction: sliding friction coefficient of every contact.
        integrator: "Euler" (MuJoCo's default, semi-implicit) or "implicitfast".
        solref, solimp: contact softness, MuJoCo's parameters.
        iterations: MuJoCo's maximum solver iterations (its default 100).
        cone: "elliptic" (default here) or MuJoCo's default "pyramidal", whose normal
            force collapses for mu >~ 10 (a box sinks through the plane at mu = 30), so
            it cannot stand for the paper's "maximum friction" (ours: mu = 1e6).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}")
    kv = np.broadcast_to(np.asarray(kv, float), (model.n_joints,))
    children: dict[int, list[int]] = {}
    for b in range(model.n_bodies):
        children.setdefault(int(model.body_parent[b]), []).append(b)
    joint_of_body = {int(model.joint_body[j]): j for j in range(model.n_joints)}
    body_geoms: dict[int, list[int]] = {}
    for g in range(model.n_geoms):
        body_geoms.setdefault(int(model.geom_body[g]), []).append(g)

    lines: list[str] = []

    def emit_body(b: int, depth: int) -> None:
        pad = "  " * depth
        lines.append(
            f'{pad}<body name="{model.body_name[b]}" pos="{_f(model.body_pos[b])}" '
            f'quat="{_f(model.body_quat[b])}">'
        )
        if model.body_parent[b] < 0 and model.n_base_dofs == 6:
            lines.append(f'{pad}  <freejoint name="base"/>')
        elif model.body_parent[b] < 0 and model.n_base_dofs != 0:
            raise ValueError(f"unsupported n_base_dofs {model.n_base_dofs}")
        if b in joint_of_body:
            j = joint_of_body[b]
            rng = ""
            if _is_limited(model, j):
                lo, hi = model.joint_limit_lo[j], model.joint_limit_hi[j]
                rng = f' limited="true" range="{_f([lo, hi])}"'
            else:
                rng = ' limited="false"'
            arm = _joint_armature(model)[j]
            arm_s = f' armature="{_f(arm)}"' if arm > 0 else ""
            lines.append(
                f'{pad}  <joint name="{model.joint_name[j]}" type="hinge" pos="0 0 0" '
                f'axis="{_f(model.joint_axis[j])}"{rng}{arm_s}/>'
            )
        lines.append(
            f'{pad}  <inertial pos="{_f(model.body_com[b])}" mass="{_f(model.body_mass[b])}" '
            f'fullinertia="{_full_inertia(model.body_inertia[b])}"/>'
        )
        for g in body_geoms.get(b, []):
            lines.append(f"{pad}  {_geom_xml(model, g)}")
        for c in children.get(b, []):
            emit_body(c, depth + 1)
        lines.append(f"{pad}</body>")

    for root in children.get(-1, []):
        emit_body(root, 2)

    plane_quat = _f(
        [np.cos(-np.deg2rad(slope_deg) / 2), 0.0, np.sin(-np.deg2rad(slope_deg) / 2), 0]
    )
    actuators = []
    for j in range(model.n_joints):
        fmax = float(model.joint_max_torque[j])
        if fmax <= 0.0:
            continue
        actuators.append(
            f'    <velocity name="m_{model.joint_name[j]}" joint="{model.joint_name[j]}" '
            f'kv="{_f(kv[j])}" forcelimited="true" forcerange="{_f([-fmax, fmax])}"/>'
        )
    return "\n".join(
        [
            f'<mujoco model="{model.kind}">',
            f'  <option timestep="{_f(dt)}" gravity="0 0 {_f(-gravity)}" '
            f'integrator="{integrator}" iterations="{iterations}" cone="{cone}"/>',
            '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
            "  <default>",
            f'    <geom condim="3" friction="{_f(friction)} 0.005 0.0001" '
            f'solref="{_f(solref)}" solimp="{_f(solimp)}"/>',
            "  </default>",
            "  <worldbody>",
            f'    <geom name="ground" type="plane" size="0 0 1" quat="{plane_quat}" '
            'contype="1" conaffinity="2"/>',
            *lines,
            "  </worldbody>",
            "  <actuator>",
            *actuators,
            "  </actuator>",
            "</mujoco>",
            "",
        ]
    )


def servo_gains(model, *, dt: float = 0.01, integrator: str = "Euler") -> np.ndarray:
    """Velocity-servo gains kv (n_joints,) N m s/rad, the rule of the module docstring:
    fmax / V_SAT, and under the explicit ``Euler`` integrator also capped for stability
    (the implicit integrators carry any kv).

    The inverse joint-space inertia comes from MuJoCo's mass matrix of the model's own
    inertials at the standing pose.
    """
    import mujoco

    if model.n_joints == 0:
        return np.zeros(0)
    if integrator != "Euler":
        return np.asarray(model.joint_max_torque, float) / V_SAT
    m = mujoco.MjModel.from_xml_string(mjcf_string(model, dt=dt))
    d = mujoco.MjData(m)
    d.qpos[:] = standing_qpos(model)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    minv = np.linalg.inv(full)[model.n_base_dofs :, model.n_base_dofs :]
    kv = np.minimum(
        np.asarray(model.joint_max_torque, float) / V_SAT, SERVO_GAIN / (dt * np.diag(minv))
    )
    # Joints couple: scale down until every mode of the explicit servo is stable too.
    rho = np.max(np.abs(np.linalg.eigvals(dt * minv @ np.diag(kv))))
    return kv * min(1.0, SERVO_GAIN / rho) if rho > 0 else kv


def standing_qpos(model, slope_deg: float = 0.0) -> np.ndarray:
    """MuJoCo qpos of ``model.standing_pose(slope_deg)``: [base pos, base quat, joints]."""
    base_pos, base_quat, q = model.standing_pose(slope_deg)
    if model.n_base_dofs == 6:
        return np.concatenate([base_pos, base_quat, q])
    return np.asarray(q, float).copy()


def build_mujoco(
    model,
    *,
    dt: float = 0.01,
    slope_deg: float = 0.0,
    friction: float = 1.0,
    integrator: str = "Euler",
    **kwargs,
):
    """Compile the MJCF of ``model`` with servo gains from ``servo_gains``.

    Returns:
        (mujoco.MjModel, the MJCF text, kv (n_joints,) N m s/rad).
    """
    import mujoco

    kv = servo_gains(model, dt=dt, integrator=integrator)
    xml = mjcf_string(
        model,
        kv=kv,
        dt=dt,
        slope_deg=slope_deg,
        friction=friction,
        integrator=integrator,
        **kwargs,
    )
    return mujoco.MjModel.from_xml_string(xml), xml, kv
