"""The joint-space dynamics against MuJoCo: mass matrix M(q) and bias forces C(q, qvel).

An independent check of physics/dynamics.py. The free-flight momentum test
(test_physics_validation.py) reads momentum from our own twists and world inertias, so a
mass matrix or bias force that is wrong yet consistent with them passes it. Here, for both
bipeds at random states (joint angles within their limits, joint rates, base pose and
twist), our M and C (``BipedSim.dynamics``) must equal MuJoCo's ``mj_fullM`` and
``qfrc_bias`` for the MJCF of bench/mjcf.py, which copies the model's tree, explicit
inertials, hinge axes and armature. MuJoCo computes them its own way (CRB and RNE about
the tree's centre of mass, from its own kinematics), so only the model description is
shared.

Velocity coordinates. Ours (physics/kinematics.py): v = [v_base (world), w_base (world),
qdot]; MuJoCo's free joint: u = [v_base (world), w_base (base frame), qdot], v_base the
velocity of the base frame's origin in both. So v = J u with J = diag(I_3, R, I_n), R the
base's rotation (world from base). The power Q . v is the same in both, so a generalized
force maps as Q_mj = J^T Q; with v_dot = J u_dot + J_dot u the equation M v_dot + C = Q gives

    M_mj = J^T M J,    C_mj = J^T (C + M J_dot u),

and J_dot u = (0, R [w_b]x w_b, 0) = 0 (w_b x w_b = 0), so C_mj = J^T C. Hinge DoFs are
matched by joint name (MuJoCo's ``jnt_dofadr``), not by position.

Armature: both sides add the model's ``joint_armature`` to the hinges' diagonal (our
func_mass_matrix; MuJoCo's ``dof_armature``, written by bench/mjcf.py), the base none on
either side; the test asserts MuJoCo's armature equals the model's, so the diagonals agree
by construction and the comparison is about the rigid bodies.

MuJoCo is the optional ``bench`` extra (CI installs it); without it these tests are skipped.
"""

import numpy as np
import pytest

mujoco = pytest.importorskip(
    "mujoco", reason="mujoco is not installed (optional extra: pip install -e '.[bench]')"
)

from bench.mjcf import mjcf_string  # noqa: E402
from physics.api import GRAVITY, BipedSim  # noqa: E402
from physics.model import build_model, quat_to_mat  # noqa: E402

N_STATES = 16
BIPEDS = ("simple", "complete")
# Our solver works in float64 (physics/kinematics.py: F = ti.f64), as MuJoCo does; the two
# differ only in the order of operations (ours sums inertias about the world origin, a few
# metres away; MuJoCo about the tree's centre of mass). Measured: 1.7e-13 (M) and 5e-15 (C)
# at these states. 1e-9 leaves margin for other CPUs and compilers and is still far below
# the smallest change a 1% change of one body makes, 2.5e-6 (a foot's inertia, beside the
# ankle's armature; test_a_one_percent_change_of_any_body_is_detected).
_TOL_M_REL = 1e-9  # of sqrt(M_ii M_jj), the natural scale of entry (i, j) of an SPD matrix
_TOL_C_REL = 1e-9  # of max |C_mj| over the state's DoFs
_PERTURB = 0.01  # the relative change of one body's mass or inertia that must be caught


def _random_states(model, rng):
    """base_pos (N, 3) m, base_quat (N, 4), joint_q (N, n_joints) rad, qvel (N, n_dofs)."""
    n = N_STATES
    pos = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(0.2, 2.0, n)])
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    q = rng.uniform(model.joint_limit_lo, model.joint_limit_hi, (n, model.n_joints))
    qvel = np.column_stack(
        [
            rng.uniform(-2, 2, (n, 3)),  # m/s, base origin
            rng.uniform(-3, 3, (n, 3)),  # rad/s, base (world)
            rng.uniform(-4, 4, (n, model.n_joints)),  # rad/s, hinges
        ]
    )
    return pos, quat, q, qvel


def _velocity_map(quat, n_joints):
    """J (6 + n_joints, 6 + n_joints) with v_ours = J u_mujoco (module docstring)."""
    jac = np.eye(6 + n_joints)
    jac[3:6, 3:6] = quat_to_mat(quat)
    return jac


def _dof_index(model, mj):
    """MuJoCo's DoF of each of ours: the free joint's 6, then each hinge by name."""
    hinge = [int(mj.jnt_dofadr[mj.joint(name).id]) for name in model.joint_name]
    return np.array(list(range(6)) + hinge)


def _hinge_qpos_index(model, mj):
    """MuJoCo's qpos address of each of our hinges, by name."""
    return np.array([int(mj.jnt_qposadr[mj.joint(name).id]) for name in model.joint_name])


def _mujoco_dynamics(model, mj, states):
    """(M (N, nd, nd), C (N, nd)) from MuJoCo, in our DoF order and MuJoCo's coordinates."""
    data = mujoco.MjData(mj)
    idx, qpos_idx = _dof_index(model, mj), _hinge_qpos_index(model, mj)
    full = np.zeros((mj.nv, mj.nv))
    out_m, out_c = [], []
    for pos, quat, q, qvel in zip(*states, strict=True):
        data.qpos[:7] = np.concatenate([pos, quat])  # the free joint comes first
        data.qpos[qpos_idx] = q
        u = qvel.copy()
        u[3:6] = quat_to_mat(quat).T @ qvel[3:6]  # world -> base frame
        data.qvel[idx] = u
        mujoco.mj_forward(mj, data)
        mujoco.mj_fullM(mj, data, full)
        out_m.append(full[np.ix_(idx, idx)].copy())
        out_c.append(data.qfrc_bias[idx].copy())
    return np.array(out_m), np.array(out_c)


def _ours_in_mujoco_coordinates(sim, states):
    """Our (M, C) at ``states``, mapped to MuJoCo's velocity coordinates."""
    sim.reset(*states)
    mass, bias = sim.dynamics()
    nj = sim.model_np.n_joints
    jacs = np.array([_velocity_map(quat, nj) for quat in states[1]])
    mass_mj = np.einsum("nki,nkl,nlj->nij", jacs, mass, jacs)
    bias_mj = np.einsum("nki,nk->ni", jacs, bias)
    return mass_mj, bias_mj


def _mass_error(mass, ref):
    """Largest |M - M_ref|_ij / sqrt(M_ref_ii M_ref_jj) over the states."""
    diag = np.sqrt(np.einsum("nii->ni", ref))
    return (np.abs(mass - ref) / (diag[:, :, None] * diag[:, None, :])).max()


def _bias_error(bias, ref):
    """Largest |C - C_ref|_i / max_i |C_ref_i| over the states."""
    return (np.abs(bias - ref).max(1) / np.abs(ref).max(1)).max()


@pytest.fixture(scope="module", params=BIPEDS)
def biped(request):
    """(model, our sim of N_STATES copies, its MJCF compiled by MuJoCo, random states)."""
    model = build_model(request.param)
    sim = BipedSim(model, N_STATES)
    mj = mujoco.MjModel.from_xml_string(mjcf_string(model))
    assert np.all(model.joint_armature > 0)
    np.testing.assert_array_equal(mj.dof_armature[_dof_index(model, mj)[6:]], model.joint_armature)
    np.testing.assert_array_equal(mj.dof_armature[:6], 0.0)
    assert mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and mj.jnt_qposadr[0] == 0
    states = _random_states(model, np.random.default_rng(24))
    return model, sim, mj, states


@pytest.mark.parametrize("gravity", [GRAVITY, 0.0])
def test_mass_matrix_and_bias_forces_match_mujoco(biped, gravity):
    # gravity 0 leaves the velocity-product terms alone, so they cannot hide behind gravity.
    model, sim, mj, states = biped
    sim.configure(gravity=gravity)
    mj.opt.gravity[:] = (0.0, 0.0, gravity)
    mass, bias = _ours_in_mujoco_coordinates(sim, states)
    ref_mass, ref_bias = _mujoco_dynamics(model, mj, states)
    err_mass, err_bias = _mass_error(mass, ref_mass), _bias_error(bias, ref_bias)
    assert err_mass < _TOL_M_REL, err_mass
    assert err_bias < _TOL_C_REL, err_bias


@pytest.mark.parametrize("quantity", ["mass", "inertia"])
def test_a_one_percent_change_of_any_body_is_detected(biped, quantity):
    # The comparison above can fail: a 1% change of one body's mass or rotational inertia
    # in MuJoCo's model, for any body, puts M or C outside the tolerances.
    model, sim, mj, states = biped
    sim.configure(gravity=GRAVITY)
    mj.opt.gravity[:] = (0.0, 0.0, GRAVITY)
    mass, bias = _ours_in_mujoco_coordinates(sim, states)
    field = mj.body_mass if quantity == "mass" else mj.body_inertia
    for name in model.body_name:
        i_b = mj.body(name).id
        saved = field[i_b].copy()
        field[i_b] = saved * (1 + _PERTURB)
        ref_mass, ref_bias = _mujoco_dynamics(model, mj, states)
        field[i_b] = saved
        caught = (
            _mass_error(mass, ref_mass) > _TOL_M_REL or _bias_error(bias, ref_bias) > _TOL_C_REL
        )
        assert caught, (name, quantity)
