"""Determinism: batch and thread-count invariance, bounded random driving, and the
fusion pattern (a larger kernel calling the per-biped step)."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import taichi as ti

from physics.api import BipedSim
from physics.model import build_model
from physics.solver import func_step

_N_BATCH = 32  # bipeds of the shared sim (one compile for the module); slow run: 10,000
_STEPS_8S = 800  # 8 s at dt = 0.01


def _targets(seed, n, n_joints, n_steps, every=20):
    rng = np.random.default_rng(seed)
    return rng.uniform(-3.0, 3.0, (n_steps // every, n, n_joints))


def _drive(sim, targets, every=20):
    for chunk in targets:
        sim.set_motors(chunk)
        sim.step(every)
    return np.concatenate([sim.base_pose()[0], sim.base_pose()[1], sim.joint_q(), sim.qvel()], 1)


@pytest.fixture(scope="module")
def simple_batch():
    return BipedSim(build_model("simple"), _N_BATCH)


def test_batch_invariance(simple_batch):
    m = simple_batch.model_np
    tg = _targets(1, _N_BATCH, m.n_joints, 200)
    simple_batch.reset()
    many = _drive(simple_batch, tg)
    # Same biped moved to another slot of the batch, other slots given other inputs.
    tg2 = _targets(2, _N_BATCH, m.n_joints, 200)
    tg2[:, 5] = tg[:, 2]
    simple_batch.reset()
    moved = _drive(simple_batch, tg2)
    assert np.array_equal(many[2], moved[5])
    alone = BipedSim(m, 1)
    single = _drive(alone, tg[:, 2:3])
    assert np.array_equal(many[2], single[0])


def test_reset_takes_a_pose_per_biped(simple_batch):
    n, nj = _N_BATCH, simple_batch.model_np.n_joints
    poses = np.linspace(-0.3, 0.0, n * nj).reshape(n, nj)
    simple_batch.reset(joint_q=poses)
    assert np.array_equal(simple_batch.joint_q(), poses)
    simple_batch.reset(joint_q=poses[1])  # one pose for all
    assert np.array_equal(simple_batch.joint_q(), np.broadcast_to(poses[1], (n, nj)))
    simple_batch.reset()


_THREAD_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np, taichi as ti
    ti.init(arch=ti.cpu, cpu_max_num_threads=int(sys.argv[1]), offline_cache=True,
            log_level=ti.ERROR)
    from physics.api import BipedSim
    from physics.model import build_model
    m = build_model("simple")
    sim = BipedSim(m, 16)
    rng = np.random.default_rng(7)
    for _ in range(10):
        sim.set_motors(rng.uniform(-3, 3, (16, m.n_joints)))
        sim.step(20)
    out = np.concatenate([sim.base_pose()[0], sim.joint_q(), sim.qvel()], 1)
    print(json.dumps(out.view(np.uint64).tolist()))
    """
)


def test_thread_count_invariance():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    outs = []
    for threads in (1, 2):
        res = subprocess.run(
            [sys.executable, "-c", _THREAD_SCRIPT, str(threads)],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        outs.append(json.loads(res.stdout.strip().splitlines()[-1]))
    assert outs[0] == outs[1]


def test_random_driving_no_errors(simple_batch):
    m = simple_batch.model_np
    simple_batch.reset()
    _drive(simple_batch, _targets(3, _N_BATCH, m.n_joints, _STEPS_8S))
    assert np.all(simple_batch.errno() == 0)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["simple", "complete"])
def test_random_driving_10000(kind):
    m = build_model(kind)
    sim = BipedSim(m, 10_000)
    _drive(sim, _targets(4, 10_000, m.n_joints, _STEPS_8S))
    assert np.all(sim.errno() == 0)


@ti.kernel
def kernel_episode(
    model: ti.template(), state: ti.template(), params: ti.template(), targets: ti.types.ndarray()
):
    """What runner/ does: per biped, a controller writes motor targets, then the step.

    targets: (n_steps, n_envs, n_joints) rad/s (a stand-in for the CTRNN's outputs).
    """
    for i_e in range(state.n_envs):
        for t in range(targets.shape[0]):
            for i_j in range(model.n_joints):
                state.joint_target_vel[i_e, i_j] = targets[t, i_e, i_j]
            func_step(model, state, params, i_e)


def test_fused_episode_kernel_matches_host_loop(simple_batch):
    m = simple_batch.model_np
    i_e, i_j = np.meshgrid(np.arange(_N_BATCH), np.arange(m.n_joints), indexing="ij")
    targets = np.stack([2.0 * np.sin(0.3 * t + 1.1 * i_j + 0.7 * i_e) for t in range(100)])
    simple_batch.reset()
    kernel_episode(simple_batch.model, simple_batch.state, simple_batch.params, targets)
    fused = np.concatenate(
        [simple_batch.base_pose()[0], simple_batch.joint_q(), simple_batch.qvel()], 1
    )
    simple_batch.reset()
    for t in range(100):
        simple_batch.set_motors(targets[t])
        simple_batch.step(1)
    host = np.concatenate(
        [simple_batch.base_pose()[0], simple_batch.joint_q(), simple_batch.qvel()], 1
    )
    assert np.array_equal(fused, host)
    assert np.all(simple_batch.errno() == 0)
