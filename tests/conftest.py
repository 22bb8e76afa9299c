"""Shared test fixtures: Taichi is initialised once per session on the CPU."""

import pytest

import tests.bodies  # noqa: F401 (registers the test-only bodies)
from tests import warm


def pytest_collection_modifyitems(items):
    """The tests that read a subprocess's output last (``tests/warm.py``)."""
    warm.reorder(items)


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu(request):
    """Initialise Taichi once for the session, as ``cpg`` does
    (``runner.taichi_env.init_taichi``: CPU, every core, the offline cache), and start the
    subprocesses the collected tests want beside it (``tests/warm.py``)."""
    from runner.taichi_env import init_taichi

    init_taichi(quiet=True)
    warm.start(request.session)
    yield
    warm.wait_all()


def _restore(sim) -> None:
    """A shared simulator back to its default settings (physics.settings) and its
    standing pose, whatever the test changed (and even when it failed)."""
    from physics import settings

    sim.configure(
        dt=0.01, slope_deg=0.0, friction=settings.FRICTION_MAX, gravity=settings.GRAVITY,
        n_iter=settings.DEFAULT_ITERATIONS, beta=settings.DEFAULT_BETA,
        slop=settings.DEFAULT_SLOP, cfm=settings.DEFAULT_CFM,
        contact_margin=settings.DEFAULT_CONTACT_MARGIN,
        speculative_contacts=settings.DEFAULT_SPECULATIVE_CONTACTS,
        speculative_limits=settings.DEFAULT_SPECULATIVE_LIMITS,
        friction_model=settings.DEFAULT_FRICTION_MODEL,
        friction_cfm=settings.DEFAULT_FRICTION_CFM,
    )  # fmt: skip
    sim.reset()


@pytest.fixture(scope="session")
def _simple_sim():
    from physics.api import BipedSim
    from physics.model import build_model

    return BipedSim(build_model("simple"), 8)


@pytest.fixture(scope="session")
def _box_sim():
    from physics.api import BipedSim
    from physics.model import build_model

    return BipedSim(build_model("box"), 1)


@pytest.fixture
def simple(_simple_sim):
    """8 simple bipeds, shared by the session (each BipedSim compiles its own step kernel,
    about 40 s), restored to the defaults after every test."""
    yield _simple_sim
    _restore(_simple_sim)


@pytest.fixture
def box(_box_sim):
    """One free box, shared by the session like ``simple``."""
    yield _box_sim
    _restore(_box_sim)
