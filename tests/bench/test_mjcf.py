"""The benchmark's MJCF (bench/mjcf.py) is the same model as physics.model's.

MuJoCo is the optional ``bench`` extra: without it these tests are skipped.
"""

import numpy as np
import pytest

mujoco = pytest.importorskip(
    "mujoco", reason="mujoco is not installed (optional extra: pip install -e '.[bench]')"
)

from bench.mjcf import build_mujoco, mjcf_string, standing_qpos  # noqa: E402
from physics.model import KINDS, build_model  # noqa: E402

_TOL_TEXT = 1e-12  # floats are written with repr, so they read back exactly up to rounding


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("integrator", ["Euler", "implicitfast"])
def test_mjcf_matches_model(kind, integrator):
    model = build_model(kind)
    mj, _, kv = build_mujoco(model, integrator=integrator, slope_deg=8.6, friction=2.0)
    assert mj.nbody == model.n_bodies + 1  # + MuJoCo's world body
    assert mj.nv == model.n_dofs
    assert mj.njnt == model.n_joints + (1 if model.n_base_dofs == 6 else 0)
    assert mj.ngeom == model.n_geoms + 1  # + the ground plane
    np.testing.assert_allclose(mj.body_mass.sum(), model.total_mass, rtol=_TOL_TEXT)
    np.testing.assert_allclose(mj.body_mass[1:], model.body_mass, rtol=_TOL_TEXT)
    hinge = [mj.joint(name).id for name in model.joint_name]
    limited = mj.jnt_limited[hinge].astype(bool)
    for j, _name in enumerate(model.joint_name):
        if limited[j]:
            np.testing.assert_allclose(
                mj.jnt_range[hinge[j]],
                [model.joint_limit_lo[j], model.joint_limit_hi[j]],
                rtol=_TOL_TEXT,
            )
        else:  # only the test models' free hinges (+-1e3 rad) are written unlimited
            assert model.joint_limit_hi[j] >= 100.0
    arm = getattr(model, "joint_armature", np.zeros(model.n_joints))
    np.testing.assert_allclose(mj.dof_armature[model.n_base_dofs :], arm, rtol=_TOL_TEXT)
    motor = model.joint_max_torque > 0  # the test models' free hinges have no motor
    assert mj.nu == int(motor.sum())
    np.testing.assert_allclose(mj.actuator_forcerange[:, 1], model.joint_max_torque[motor])
    np.testing.assert_allclose(mj.actuator_forcerange[:, 0], -model.joint_max_torque[motor])
    assert np.all(kv[motor] > 0)


def test_bipeds_are_limited_everywhere():
    for kind in ("simple", "complete"):
        mj = mujoco.MjModel.from_xml_string(mjcf_string(build_model(kind)))
        assert mj.jnt_limited[1:].all()
        assert mj.nu == build_model(kind).n_joints


def test_inertia_is_explicit_not_from_geoms():
    model = build_model("simple", density=1000.0, mass_scale=5.0)
    mj, _, _ = build_mujoco(model)
    np.testing.assert_allclose(mj.body_mass.sum(), 5.0 * build_model("simple").total_mass)
    # Principal inertias of the thigh (a cylinder) match the model's tensor.
    b = mj.body("left_thigh").id
    np.testing.assert_allclose(
        np.sort(mj.body_inertia[b]), np.sort(np.linalg.eigvalsh(model.body_inertia[2])), rtol=1e-9
    )


def test_standing_pose_touches_the_tilted_ground():
    model = build_model("simple")
    mj, _, _ = build_mujoco(model, slope_deg=8.6)
    d = mujoco.MjData(mj)
    d.qpos[:] = standing_qpos(model, 8.6)
    mujoco.mj_forward(mj, d)
    assert d.ncon > 0
    dist = np.array([d.contact[i].dist for i in range(d.ncon)])
    assert np.all(np.abs(dist) < 1e-9)
