"""Determinism: batch and thread-count invariance, bounded random driving, and the
fusion pattern (a larger kernel calling the per-biped step)."""

import json
import textwrap

import numpy as np
import pytest
import taichi as ti

from physics.api import BipedSim
from physics.kinematics import func_forward_kinematics
from physics.model import build_model
from physics.solver import func_step_from_kinematics
from tests import warm

_N_BATCH = 8  # bipeds of the session's shared sim (tests/conftest.py); slow run: 10,000
_STEPS_8S = 800  # 8 s at dt = 0.01


def _targets(seed, n, n_joints, n_steps, every=20):
    rng = np.random.default_rng(seed)
    return rng.uniform(-3.0, 3.0, (n_steps // every, n, n_joints))


def _drive(sim, targets, every=20):
    for chunk in targets:
        sim.set_motors(chunk)
        sim.step(every)
    return np.concatenate([sim.base_pose()[0], sim.base_pose()[1], sim.joint_q(), sim.qvel()], 1)


@pytest.fixture
def simple_batch(simple):
    """The session's shared simple-biped sim (each BipedSim compiles its own kernels)."""
    assert simple.n_envs == _N_BATCH
    return simple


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
    # The same biped alone, in a BipedSim of one (its own kernels: a subprocess, tests/warm.py).
    alone = np.array(json.loads(warm.output("physics-alone").splitlines()[-1]), np.uint64)
    assert np.array_equal(many[2].view(np.uint64), alone)


_ALONE_SCRIPT = textwrap.dedent(
    """
    import json
    from runner.taichi_env import init_taichi
    init_taichi(quiet=True)
    from physics.api import BipedSim
    from physics.model import build_model
    from tests.physics.test_physics_batch import _N_BATCH, _drive, _targets
    m = build_model("simple")
    tg = _targets(1, _N_BATCH, m.n_joints, 200)
    print(json.dumps(_drive(BipedSim(m, 1), tg[:, 2:3])[0].view("u8").tolist()))
    """
)
warm.job(
    "physics-alone", warm.python(_ALONE_SCRIPT),
    warm.node(__file__, "test_batch_invariance"),
)  # fmt: skip


def test_reset_takes_a_pose_per_biped(simple_batch):
    n, nj = _N_BATCH, simple_batch.model_np.n_joints
    poses = np.linspace(-0.3, 0.0, n * nj).reshape(n, nj)
    simple_batch.reset(joint_q=poses)
    assert np.array_equal(simple_batch.joint_q(), poses)
    simple_batch.reset(joint_q=poses[1])  # one pose for all
    assert np.array_equal(simple_batch.joint_q(), np.broadcast_to(poses[1], (n, nj)))
    simple_batch.reset()


def _thread_run(sim) -> list:
    """The state bits of ``sim``'s bipeds after 200 steps of random targets (seed 7)."""
    m, n = sim.model_np, sim.n_envs
    rng = np.random.default_rng(7)
    sim.reset()
    for _ in range(10):
        sim.set_motors(rng.uniform(-3, 3, (n, m.n_joints)))
        sim.step(20)
    return np.concatenate([sim.base_pose()[0], sim.joint_q(), sim.qvel()], 1).view("u8").tolist()


# The session's runs at another thread count: its own BipedSim of _N_BATCH bipeds, which
# also runs the fused kernel against the host loop (one compile of the step for both).
_OTHER_THREADS_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from runner.taichi_env import init_taichi
    init_taichi(int(sys.argv[1]), quiet=True)
    from physics.api import BipedSim
    from physics.model import build_model
    from tests.physics.test_physics_batch import _N_BATCH, _fused_and_host, _thread_run
    sim = BipedSim(build_model("simple"), _N_BATCH)
    bits = _thread_run(sim)
    fused, host, errno = _fused_and_host(sim)
    equal = bool(np.array_equal(fused, host))
    print(json.dumps({"bits": bits, "fused": {"equal": equal, "errors": int((errno != 0).sum())}}))
    """
)
warm.job(
    "physics-other-threads", warm.python(_OTHER_THREADS_SCRIPT, str(warm.OTHER_THREADS)),
    warm.node(__file__, "test_thread_count_invariance"),
    warm.node(__file__, "test_fused_episode_kernel_matches_host_loop"),
)  # fmt: skip


def _other_threads() -> dict:
    return json.loads(warm.output("physics-other-threads").splitlines()[-1])


def test_thread_count_invariance(simple_batch):
    """The session's thread count (every core) against a subprocess at another."""
    assert _thread_run(simple_batch) == _other_threads()["bits"]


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
    """What runner/ does: per biped, a controller writes motor targets, then the step,
    then the body frames for its COM check, which the next step takes as they are
    (``func_step_from_kinematics``: a refactoring that keeps the arithmetic, so the bits
    of ``func_step``, which computes them itself, as ``BipedSim.step`` does).

    targets: (n_steps, n_envs, n_joints) rad/s (a stand-in for the CTRNN's outputs).
    """
    for i_e in range(state.n_envs):
        func_forward_kinematics(model, state, i_e)
        for t in range(targets.shape[0]):
            for i_j in range(model.n_joints):
                state.joint_target_vel[i_e, i_j] = targets[t, i_e, i_j]
            func_step_from_kinematics(model, state, params, i_e)
            func_forward_kinematics(model, state, i_e)


def _fused_and_host(sim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(state after 100 steps by ``kernel_episode``, the same by BipedSim.step from the
    host, errno) of ``sim``'s bipeds under one set of sinusoidal targets."""
    m, n = sim.model_np, sim.n_envs
    i_e, i_j = np.meshgrid(np.arange(n), np.arange(m.n_joints), indexing="ij")
    targets = np.stack([2.0 * np.sin(0.3 * t + 1.1 * i_j + 0.7 * i_e) for t in range(100)])
    sim.reset()
    kernel_episode(sim.model, sim.state, sim.params, targets)
    fused = np.concatenate([sim.base_pose()[0], sim.joint_q(), sim.qvel()], 1)
    sim.reset()
    for t in range(100):
        sim.set_motors(targets[t])
        sim.step(1)
    host = np.concatenate([sim.base_pose()[0], sim.joint_q(), sim.qvel()], 1)
    return fused, host, sim.errno()


def test_fused_episode_kernel_matches_host_loop():
    """In the subprocess at another thread count (tests/warm.py)."""
    assert _other_threads()["fused"] == {"equal": True, "errors": 0}
