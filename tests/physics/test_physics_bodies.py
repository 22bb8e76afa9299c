"""Per-biped bodies (issue 25, co-evolution of the body): each biped of a batch may have
its own morphology of the model's structure (``BipedSim.set_bodies``; the kernels read
the body fields of ``StateFields``, the model's after every reset).

- A biped given another body moves bit for bit as a batch built for that body alone (the
  shared-model path, here ``ModelFields.assign`` on the same compiled kernel), and its
  neighbours as before: one compiled kernel serves every morphology of a batch.
- A model of another structure is refused.
"""

from __future__ import annotations

import numpy as np
import pytest

from physics.model import build_model

OTHER = dict(foot_segment_length=0.1, foot_arc_deg=8.0, leg_spacing=0.3)  # a 60 cm sole


def _walk(sim, steps: int = 120) -> np.ndarray:
    """Joint angles and base pose after ``steps`` steps under a fixed rhythm of targets."""
    n, nj = sim.n_envs, sim.model_np.n_joints
    phase = np.arange(n)[:, None] * 0.0 + np.arange(nj)[None, :]
    for k in range(steps // 10):
        sim.set_motors(3.0 * np.sin(0.3 * k + phase))
        sim.step(10)
    pos, quat = sim.base_pose()
    return np.concatenate([sim.joint_q(), pos, quat], axis=1)


def test_a_biped_with_its_own_body_moves_as_a_batch_of_that_body(simple):
    sim = simple
    base, other = sim.model_np, build_model("simple", **OTHER)
    p_other, q_other, j_other = other.standing_pose()
    n = sim.n_envs
    models = [base] * n
    models[3] = other
    pose = [np.tile(a, (n, 1)) for a in base.standing_pose()]
    for a, b in zip(pose, (p_other, q_other, j_other), strict=True):
        a[3] = b
    sim.reset(*pose)
    sim.set_bodies(models)
    mixed = _walk(sim)
    try:
        sim.model.assign(other)  # the shared-model path: every biped the other body
        sim.reset(p_other, q_other, j_other)
        alone = _walk(sim)
    finally:
        sim.model.assign(base)
    sim.reset()
    plain = _walk(sim)
    np.testing.assert_array_equal(mixed[3], alone[0])
    np.testing.assert_array_equal(np.delete(mixed, 3, axis=0), np.delete(plain, 3, axis=0))
    assert np.abs(mixed[3] - plain[3]).max() > 1e-3  # another body, another motion
    com = sim.com()
    assert com.shape == (n, 3)


def test_a_body_of_another_structure_is_refused(simple):
    other = build_model("complete")  # another tree
    with pytest.raises(ValueError, match="another structure"):
        simple.set_bodies([other] * simple.n_envs)
    with pytest.raises(ValueError, match="one model and one scale row per biped"):
        simple.set_bodies([simple.model_np])
