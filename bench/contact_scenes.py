"""Contact quality for ``bench/physics.py``: both engines on the same three scenes, N = 1,
step by step (a biped dropped from 0.5 m that falls over; a box resting 5 s on the flat and
on the 8.6 degree slope)."""

import numpy as np

from bench.harness import DT, SLOPE_DEG, Ours, init_taichi
from bench.mjcf import build_mujoco
from physics.model import axis_angle_quat, build_model


def _mj_penetration(mujoco, d) -> float:
    depth = [-d.contact[i].dist for i in range(d.ncon)]
    return max([0.0, *depth])


def _mj_scene(model, slope_deg, friction, qpos, qvel, n_steps, integrator="Euler"):
    import mujoco

    mjm, _, _ = build_mujoco(
        model, dt=DT, slope_deg=slope_deg, friction=friction, integrator=integrator
    )
    d = mujoco.MjData(mjm)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    mujoco.mj_forward(mjm, d)
    pen, base = [], []
    for _ in range(n_steps):
        d.ctrl[:] = 0.0
        mujoco.mj_step(mjm, d)
        # mj_step leaves the contacts of the state before the step: detect them at the
        # new state, as ours measures it (mj_forward changes no state variable).
        mujoco.mj_forward(mjm, d)
        pen.append(_mj_penetration(mujoco, d))
        base.append(d.qpos[:3].copy())
    return np.array(pen), np.array(base)


def _ours_scene(model, slope_deg, friction, pose, base_vel, n_steps, **kw):
    ours = Ours(model, 1, slope_deg=slope_deg, friction=friction, **kw)
    ours.reset(*pose, base_vel=base_vel)
    pen, base, errno = [], [], []

    def probe(_t):
        pen.append(ours.penetration())
        base.append(ours.base_pos()[0].copy())
        errno.append(int(ours.errors()[0]))

    ours.run(np.zeros((1, n_steps, model.n_joints)), probe=probe)
    errno = np.array(errno)
    first_err = int(np.argmax(errno != 0)) if errno.any() else None
    return np.array(pen), np.array(base), int(errno[-1]), first_err


def _scenes(friction: float):
    """(name, model, slope_deg, pose, base_vel (world lin, world ang), n_steps)."""
    biped = build_model("simple")
    base_pos, base_quat, q = biped.standing_pose()
    drop = (base_pos + np.array([0.0, 0.0, 0.5]), base_quat, q)
    tip = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])  # 1 rad/s pitch: it falls over
    box = build_model("box")
    # The box starts flat on the plane (rotated by the slope), touching it.
    s = np.deg2rad(SLOPE_DEG)
    normal = np.array([-np.sin(s), 0.0, np.cos(s)])
    half_h = box.geom_size[0][2]
    on_slope = (normal * half_h, axis_angle_quat((0.0, 1.0, 0.0), -s), np.zeros(0))
    return [
        ("biped dropped 0.5 m, falls over", biped, 0.0, drop, tip, 500),
        ("box resting 5 s, flat", box, 0.0, box.standing_pose(0.0), np.zeros(6), 500),
        (
            "box resting 5 s, 8.6 deg slope",
            box,
            SLOPE_DEG,
            on_slope,
            np.zeros(6),
            500,
        ),
    ]


def _summary(pen, base, slope_deg):
    tangent = np.array([np.cos(np.deg2rad(slope_deg)), 0.0, np.sin(np.deg2rad(slope_deg))])
    last = slice(len(pen) - 100, None)  # the last second
    return {
        "max_penetration_mm": 1e3 * float(pen.max()),
        "resting_penetration_mm": 1e3 * float(pen[last].mean()),
        # after the first second, so that settling is not counted as creep
        "creep_mm": 1e3 * float(abs((base[-1] - base[99]) @ tangent)),
        "drift_last_s_mm": 1e3 * float(np.linalg.norm(base[-1] - base[-101])),
    }


def worker_contact(args) -> dict:
    engines = args.engines.split(",")
    if "ours" in engines:
        init_taichi(1)
    out = []
    for name, model, slope, pose, vel, n_steps in _scenes(args.friction):
        row = {"scene": name}
        if "mujoco" in engines:
            qpos = np.concatenate([pose[0], pose[1], pose[2]])
            # MuJoCo's free joint: linear velocity in world, angular in the body frame
            # (the bodies start unrotated, so the two frames agree here).
            qvel = np.concatenate([vel, np.zeros(model.n_joints)])
            pen, base = _mj_scene(model, slope, args.friction, qpos, qvel, n_steps)
            row["mujoco"] = _summary(pen, base, slope)
        if "ours" in engines:
            pen, base, err, at = _ours_scene(model, slope, args.friction, pose, vel, n_steps)
            row["ours"] = dict(_summary(pen, base, slope), errno=err, error_step=at)
            if err != 0:
                # A biped with an error code is frozen: measure again with more room
                # (the error is reported with the row).
                pen, base, err2, at2 = _ours_scene(
                    model, slope, args.friction, pose, vel, n_steps, max_contacts=256
                )
                row["ours_256_contacts"] = dict(
                    _summary(pen, base, slope), errno=err2, error_step=at2
                )
        out.append(row)
    return {"rows": out}
