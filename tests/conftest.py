"""Shared test fixtures: Taichi is initialised once per session on the CPU."""

import pytest

import tests.bodies  # noqa: F401 (registers the test-only bodies)
from tests import warm


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu(request):
    """Initialise Taichi once for the session, as ``cpg`` does
    (``runner.taichi_env.init_taichi``: CPU, every core, the offline cache). When tests
    that use the shared episode kernels were collected, subprocesses compile them
    meanwhile (``tests/warm.py``; the runner tests then start Taichi again to load them)."""
    from runner.taichi_env import init_taichi

    init_taichi(quiet=True)
    if any(warm.uses_shared_kernels(item.nodeid) for item in request.session.items):
        warm.start()
    yield
    warm.wait()


_SIMS: dict[tuple[str, int], object] = {}


def _shared_sim(kind: str, n_envs: int):
    """One simulator per body for the session, or per Taichi start (``tests/warm.py``
    starts Taichi again before the runner tests)."""
    from physics.api import BipedSim
    from physics.model import build_model

    key = (kind, warm.generation())
    if key not in _SIMS:
        _SIMS[key] = BipedSim(build_model(kind), n_envs)
    return _SIMS[key]


def _restore(sim) -> None:
    """A shared simulator back to its defaults (dt, flat plane, friction, gravity, sweeps)
    and its standing pose, whatever the test changed (and even when it failed)."""
    from physics import api

    sim.configure(
        dt=0.01, slope_deg=0.0, friction=api.FRICTION_MAX, gravity=api.GRAVITY,
        n_iter=api.DEFAULT_ITERATIONS,
    )  # fmt: skip
    sim.reset()


@pytest.fixture
def simple():
    """8 simple bipeds, shared by the session (each BipedSim compiles its own step kernel,
    about 40 s), restored to the defaults after every test."""
    sim = _shared_sim("simple", 8)
    yield sim
    _restore(sim)


@pytest.fixture
def box():
    """One free box, shared by the session like ``simple``."""
    sim = _shared_sim("box", 1)
    yield sim
    _restore(sim)
