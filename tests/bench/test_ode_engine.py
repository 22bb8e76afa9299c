"""bench/ode_engine.py: ODE 0.16 through ctypes builds physics.model's body and reproduces
the ODE fixtures (bench/fixtures) step by step.

ODE's shared library is optional (Debian: libode-dev or libode8; .ci/run installs it
where it can): without it these tests are skipped.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bench import ode_engine

try:
    ode_engine.ode_library()
except RuntimeError as e:  # pragma: no cover - depends on the machine
    pytest.skip(str(e), allow_module_level=True)

from bench.engines import read_ode  # noqa: E402
from bench.ode_engine import OdeBiped, ode_run  # noqa: E402
from physics.model import build_model  # noqa: E402

FIXTURES = Path(__file__).resolve().parents[2] / "bench" / "fixtures"
G, DT = 9.81, 0.01


def _fixture_model():
    # the fixtures' body: the simple biped with a 60 cm sole (0.1 m segments), no armature
    return build_model("simple", foot_segment_length=0.1, joint_armature=0.0)


def test_free_fall_is_semi_implicit_euler():
    """A box above the ground falls as v += g dt, x += v dt: z_n = z_0 - g dt^2 n (n+1) / 2."""
    model = build_model("box")
    base_pos, base_quat, q = model.standing_pose()
    sim = OdeBiped(model, pose=(base_pos + [0.0, 0.0, 1.0], base_quat, q))
    z0 = sim.com()[2]
    for _ in range(20):
        got = sim.step([])
        assert len(got["body"]) == 0
    n = 20
    np.testing.assert_allclose(sim.com()[2], z0 - G * DT**2 * n * (n + 1) / 2, rtol=0, atol=1e-12)
    sim.close()


def test_pose_and_angles_are_the_model_s():
    """Bodies at the model's forward kinematics, hinge angles reading the pose's q."""
    model = _fixture_model()
    rng = np.random.default_rng(0)
    q = rng.uniform(model.joint_limit_lo, model.joint_limit_hi)
    base_pos, base_quat = np.array([0.1, 0.0, 1.2]), np.array([0.98, 0.0, 0.2, 0.0])
    base_quat /= np.linalg.norm(base_quat)
    sim = OdeBiped(model, pose=(base_pos, base_quat, q))
    np.testing.assert_allclose(sim.angles(), q, atol=1e-9)
    pos, rot = model.body_world_poses(base_pos, base_quat, q)
    com = np.array([pos[b] + rot[b] @ model.body_com[b] for b in range(model.n_bodies)])
    np.testing.assert_allclose(sim.body_com(), com, atol=1e-12)
    assert sim.hinge_separation() < 1e-12
    sim.close()


@pytest.mark.parametrize(
    "fixture, mapping, steps",
    [("ode-robust-walker", "servo", 180), ("ode-walker", "velocity", 300)],
)
def test_reproduces_the_fixture(fixture, mapping, steps):
    """Driven by the CSV's outputs, our ODE build follows ODE's printed trajectory (5
    decimals, its outputs too, so the input is off by up to 5e-6) step by step: joint angles
    and COM within 1e-4 for 180 and 300 steps (the rounding grows to that there)."""
    model = _fixture_model()
    ode = read_ode(FIXTURES / fixture, model)
    tr = ode_run(model, ode.o[:steps], mapping=mapping)
    assert tr.n_band == steps
    np.testing.assert_allclose(tr.q[1 : steps + 1], ode.q[1 : steps + 1], rtol=0, atol=1e-4)
    np.testing.assert_allclose(tr.com[1 : steps + 1, [0, 2]], ode.com[1 : steps + 1][:, [0, 2]],
                               rtol=0, atol=1e-4)  # fmt: skip
    assert (tr.contacts[1 : steps + 1] == ode.contacts[1 : steps + 1]).mean() > 0.95


@pytest.mark.parametrize(
    "change",
    [dict(friction_cfm=1e-10), dict(quickstep=20)],
    ids=["rigid friction rows", "20 PGS sweeps"],
)
def test_what_the_robust_walker_needs_in_ode(change):
    """The findings of bench/ode_factors.py, on the noise-free episode: the fixture walks
    8 s in ODE as set up, and falls within 3 s when its friction rows are made rigid or
    its exact LCP is replaced by 20 sweeps of quickstep (our solver's PGS count)."""
    model = _fixture_model()
    ode = read_ode(FIXTURES / "ode-robust-walker", model)
    assert ode_run(model, ode.o).n_band == len(ode.o)
    changed = ode_run(model, ode.o, engine=change)
    assert changed.ended == "low" and changed.n_band < 300


@pytest.mark.parametrize("cfm", [1e-4, 1e-3])
def test_friction_slip_creeps_as_our_friction_cfm(cfm):
    """ODE's force-dependent slip on the friction rows (OdeBiped(friction_cfm=...)): the
    1 kg box on a 30 deg slope under infinite friction creeps downhill at cfm m g sin(30
    deg) / 4, the rate our physics.friction_cfm gives it
    (tests/physics/test_physics_contact_readings.py)."""
    model = build_model("box", joint_armature=0.0)
    s = np.deg2rad(30.0)
    pose = (0.05 * np.array([-np.sin(s), 0.0, np.cos(s)]),  # resting flat on the slope
            np.array([np.cos(-s / 2), 0.0, np.sin(-s / 2), 0.0]), np.zeros(0))  # fmt: skip
    sim = OdeBiped(model, slope_deg=30.0, friction_cfm=cfm, pose=pose)
    down = np.array([-np.cos(s), 0.0, -np.sin(s)])
    for _ in range(100):  # ODE's contacts settle by their ERP
        sim.step([])
    v = sim.body_state()["vel"][0] @ down
    expect = cfm * model.body_mass[0] * G * np.sin(s) / 4
    np.testing.assert_allclose(v, expect, rtol=0.05)
    sim.close()


def test_missing_library_is_one_clear_error(monkeypatch):
    ode_engine.ode_library.cache_clear()
    monkeypatch.setattr(ode_engine.ctypes.util, "find_library", lambda name: None)
    monkeypatch.setattr(ode_engine, "_FALLBACK", "libode-not-there.so")
    try:
        with pytest.raises(RuntimeError, match="apt-get install libode-dev"):
            ode_engine.ode_library()
    finally:
        ode_engine.ode_library.cache_clear()


def test_model_without_armature_only():
    """ODE has no armature: the engine refuses a model that has one rather than drop it."""
    model = build_model("simple", joint_armature=0.01)
    with pytest.raises(ValueError, match="armature"):
        OdeBiped(model)
    OdeBiped(replace(model, joint_armature=np.zeros(model.n_joints))).close()
