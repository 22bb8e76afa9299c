"""The per-biped mass factor (``BipedSim.set_bodies``' mass_scale, a trial's mass jitter, issue 21)
against what it must mean: a factor on a body's mass and inertia.

- Energy: with every body of a biped at factor s, its potential energy is s times that at
  factor 1 in the same state, and its kinetic energy too, less the hinges' armature (the
  motors' rotor inertia, which is no segment's and is not scaled): KE_s = s KE_1 - (s - 1)
  sum_j a_j qdot_j^2 / 2; one body at factor s adds (s - 1) times that body's own
  potential energy, -m g . x_com, computed here from the model.
- Its neighbours: a biped's factor changes no other biped of the batch, and a heavier
  body changes the biped's own motion.
"""

from __future__ import annotations

import numpy as np

_TOL_F64 = 1e-9  # float64 rounding of the scaled sums (relative)


def _state(sim, rng):
    n = sim.n_envs
    m = sim.model_np
    base_pos, base_quat, joint_q = m.standing_pose(0.0)
    lifted = base_pos + np.array([0.0, 0.0, 1.0])  # no contact
    qvel = rng.normal(0.0, 0.5, (n, m.n_dofs))
    qvel[:] = qvel[0]
    sim.reset(base_pos=lifted, base_quat=base_quat, joint_q=joint_q, qvel=qvel)
    sim.set_motors(np.zeros((n, m.n_joints)), np.zeros((n, m.n_joints)))


def test_the_factor_scales_energy_and_leaves_the_free_motion(simple):
    sim = simple
    m = sim.model_np
    rng = np.random.default_rng(7)
    _state(sim, rng)
    scale = np.ones((sim.n_envs, m.n_bodies))
    scale[1] = 2.0
    thigh = list(m.body_name).index(next(b for b in m.body_name if "thigh" in b))
    scale[2, thigh] = 3.0
    sim.set_bodies(mass_scale=scale)
    ke, pe = sim.energy()
    rates = sim.qvel()[0, m.n_base_dofs :]
    rotor = 0.5 * (m.joint_armature * rates**2).sum()
    np.testing.assert_allclose(ke[1], 2.0 * ke[0] - rotor, rtol=_TOL_F64)
    np.testing.assert_allclose(pe[1], 2.0 * pe[0], rtol=_TOL_F64)
    xcom = sim.state.xcom.to_numpy()[2, thigh]
    own = -m.body_mass[thigh] * np.array([0.0, 0.0, -9.81]) @ xcom
    np.testing.assert_allclose(pe[2] - pe[0], 2.0 * own, rtol=1e-6)
    assert ke[2] > ke[0]  # the heavier thigh moves with the same rates
    np.testing.assert_array_equal(ke[3:], ke[0])  # the neighbours at factor 1
    sim.step(50)
    q = sim.joint_q()
    assert np.abs(q[0] - q[3]).max() == 0.0
    assert np.abs(q[2] - q[0]).max() > 1e-4  # one heavier body: another motion
