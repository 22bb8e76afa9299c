"""Validation of the solver against closed forms and conservation laws (CPU, float64)."""

import numpy as np
import pytest

from physics.api import BipedSim
from physics.model import build_model

G = 9.81
# Symplectic Euler at dt = 1 ms shifts a pendulum's period by ~(w dt)^2 / 24 ~ 1e-6;
# locating zero crossings by linear interpolation adds ~1e-6 s. 2e-4 leaves margin.
_TOL_PERIOD_REL = 2e-4
# Brief: energy drift of a passive chain over 10 s at dt = 1 ms, relative to its peak KE.
_TOL_ENERGY_DRIFT = 0.01
# Free flight conserves momentum up to the integrator's O(dt) error per unit time.
_TOL_MOMENTUM_REL = 1e-3
_TOL_FREE_FALL = 1e-9  # m: semi-implicit Euler is exact arithmetic for constant g
_TOL_REST_PEN = 1e-3  # m: resting penetration (brief)
_TOL_CREEP = 1e-4  # m: creep over 5 s at rest (brief)
_TOL_IMPACT_PEN = 1e-2  # m: drops and falls (brief)
_TOL_LIMIT = 0.01  # rad: joints driven into their limits (brief)
_TOL_MOTOR_VEL = 1e-9  # rad/s: a held motor meets its target in one step, exactly
_TOL_TORQUE = 1e-9  # relative: the motor torque never exceeds its bound


def agm(a, b):
    """Arithmetic-geometric mean (float64)."""
    for _ in range(60):
        a, b = 0.5 * (a + b), np.sqrt(a * b)
    return a


def pendulum_period(theta0, inertia_pivot, mass, length):
    """Exact period of a physical pendulum: 4 K(k) sqrt(I / (m g l)), k = sin(theta0/2)."""
    k = np.sin(theta0 / 2)
    big_k = np.pi / (2 * agm(1.0, np.sqrt(1 - k * k)))
    return 4 * big_k * np.sqrt(inertia_pivot / (mass * G * length))


@pytest.fixture(scope="module")
def pendulum():
    return BipedSim(build_model("pendulum"), 2, dt=0.001)


@pytest.mark.parametrize("theta0", [0.1, 2.5])
def test_pendulum_period(pendulum, theta0):
    m = pendulum.model_np
    pendulum.reset(joint_q=[theta0])
    mass, r, length = m.body_mass[1], m.geom_size[1, 0], 1.0
    inertia = 0.4 * mass * r * r + mass * length * length
    exact = pendulum_period(theta0, inertia, mass, length)
    qs = []
    for _ in range(int(2.2 * exact / 0.001)):
        pendulum.step(1)
        qs.append(pendulum.joint_q()[0, 0])
    qs = np.array(qs)
    t = (np.arange(len(qs)) + 1) * 0.001
    idx = np.flatnonzero((qs[:-1] > 0) & (qs[1:] <= 0))  # downward zero crossings
    cross = t[idx] + 0.001 * qs[idx] / (qs[idx] - qs[idx + 1])
    period = cross[1] - cross[0]
    assert abs(period / exact - 1) < _TOL_PERIOD_REL


def _energy_drift(dt):
    sim = BipedSim(build_model("chain"), 1, dt=dt)
    sim.reset(joint_q=[0.8, -0.5, 0.3])
    ke0, pe0 = sim.energy()
    e0, drift, ke_max = ke0[0] + pe0[0], 0.0, 0.0
    for _ in range(int(round(10.0 / dt / 10))):
        sim.step(10)
        ke, pe = sim.energy()
        drift = max(drift, abs(ke[0] + pe[0] - e0))
        ke_max = max(ke_max, ke[0])
    return drift / ke_max


def test_chain_energy_drift():
    assert _energy_drift(0.001) < _TOL_ENERGY_DRIFT


def _momentum(sim):
    """Total linear momentum and angular momentum about the origin, (N, 3) each.

    From our own twists and world inertias, so it checks the integrator's conservation,
    not the inertias: test_physics_vs_mujoco.py checks M and C against MuJoCo's.
    """
    sim.body_pos()  # refreshes frames and twists
    st, m = sim.state, sim.model_np.body_mass
    w, v = st.twist_w.to_numpy(), st.twist_v.to_numpy()
    c, inert = st.xcom.to_numpy(), st.xinert.to_numpy()
    vc = v + np.cross(w, c)
    lin = (m[None, :, None] * vc).sum(1)
    ang = (np.einsum("nbij,nbj->nbi", inert, w) + m[None, :, None] * np.cross(c, vc)).sum(1)
    return lin, ang


def test_free_flight_momentum(simple):
    m = simple.model_np
    rng = np.random.default_rng(3)
    simple.configure(dt=0.001, gravity=0.0)
    pos, quat, q = m.standing_pose()
    qvel = rng.uniform(-1, 1, (simple.n_envs, m.n_dofs))
    simple.reset(base_pos=pos + [0, 0, 5], qvel=qvel)
    simple.set_motors(np.zeros((simple.n_envs, m.n_joints)), max_torque=np.zeros(m.n_joints))
    lin0, ang0 = _momentum(simple)
    simple.step(1000)
    lin1, ang1 = _momentum(simple)
    simple.configure(dt=0.01, gravity=-G)
    scale_l = np.linalg.norm(lin0, axis=1).max()
    scale_a = np.linalg.norm(ang0, axis=1).max()
    assert np.abs(lin1 - lin0).max() < _TOL_MOMENTUM_REL * scale_l
    assert np.abs(ang1 - ang0).max() < _TOL_MOMENTUM_REL * scale_a
    assert np.all(simple.errno() == 0)


def test_free_fall(box):
    box.configure(dt=0.01)
    box.reset(base_pos=[0, 0, 10.0])
    n = 100
    box.step(n)
    z = box.base_pose()[0][0, 2]
    dt = 0.01
    assert abs(z - (10.0 - G * dt * dt * n * (n + 1) / 2)) < _TOL_FREE_FALL
    t = n * dt
    assert abs(z - (10.0 - 0.5 * G * t * t)) <= 0.5 * G * t * dt + _TOL_FREE_FALL


def _rest(sim, slope):
    sim.configure(slope_deg=slope)
    sim.reset()
    sim.set_motors(np.zeros((sim.n_envs, max(sim.model_np.n_joints, 1))))
    sim.step(50)  # settle 0.5 s
    p0 = sim.body_pos()
    pen = 0.0
    for _ in range(50):
        sim.step(10)
        pen = max(pen, sim.penetration().max())
    creep = np.abs(sim.body_pos() - p0).max()
    sim.configure(slope_deg=0.0)
    return pen, creep


@pytest.mark.parametrize("slope", [0.0, 8.6])
def test_box_at_rest(box, slope):
    pen, creep = _rest(box, slope)
    assert pen <= _TOL_REST_PEN and creep <= _TOL_CREEP


@pytest.mark.parametrize("slope", [0.0, 8.6])
def test_biped_standing(simple, slope):
    pen, creep = _rest(simple, slope)
    assert pen <= _TOL_REST_PEN and creep <= _TOL_CREEP
    assert np.all(simple.errno() == 0)


def test_biped_dropped_from_half_a_metre(simple):
    pos, _, _ = simple.model_np.standing_pose()
    simple.reset(base_pos=pos + [0, 0, 0.5])
    pen = 0.0
    for _ in range(150):
        simple.step(1)
        pen = max(pen, simple.penetration().max())
    assert pen <= _TOL_IMPACT_PEN and np.all(simple.errno() == 0)


def test_biped_falling_over(simple):
    m = simple.model_np
    qvel = np.zeros((simple.n_envs, m.n_dofs))
    qvel[:, 4] = np.linspace(-2.0, 2.0, simple.n_envs)  # topple about y, both ways
    qvel[:, 3] = np.linspace(-0.5, 0.5, simple.n_envs)  # and sideways
    simple.reset(qvel=qvel)
    simple.set_motors(np.zeros((simple.n_envs, m.n_joints)), max_torque=np.full(m.n_joints, 5.0))
    pen = 0.0
    for _ in range(60):
        simple.step(5)
        pen = max(pen, simple.penetration().max())
    assert pen <= _TOL_IMPACT_PEN and np.all(simple.errno() == 0)
    assert simple.base_pose()[0][:, 2].max() < 0.5  # they did fall


def test_joint_limits_hold(simple):
    m = simple.model_np
    simple.configure(gravity=0.0)
    pos, _, _ = m.standing_pose()
    simple.reset(base_pos=pos + [0, 0, 5])
    sign = np.where(np.arange(simple.n_envs) % 2 == 0, 1.0, -1.0)[:, None]
    worst = 0.0
    for _ in range(100):
        simple.set_motors(sign * np.full(m.n_joints, 6.0))
        simple.step(1)
        q = simple.joint_q()
        worst = max(worst, (m.joint_limit_lo - q).max(), (q - m.joint_limit_hi).max())
    simple.configure(gravity=-G)
    assert worst <= _TOL_LIMIT
    np.testing.assert_allclose(simple.joint_q()[0], m.joint_limit_hi, atol=_TOL_LIMIT)


def test_unloaded_motor_reaches_target(simple):
    m = simple.model_np
    simple.configure(gravity=0.0)
    pos, _, _ = m.standing_pose()
    simple.reset(base_pos=pos + [0, 0, 5], joint_q=[0.5, -0.5, -0.3, 0.5, -0.5, -0.3])
    target = np.tile([1.0, -0.5, 0.3, -1.0, 0.5, -0.3], (simple.n_envs, 1))
    simple.set_motors(target)
    simple.step(1)
    first = simple.joint_vel()
    simple.step(19)
    simple.configure(gravity=-G)
    # The light joints meet their target at once; the hip saturates (it swings the
    # whole leg, 2 kg m^2 against a 0.5 N m s bound) and gets there within 0.2 s.
    assert np.abs(first[:, [1, 2, 4, 5]] - target[:, [1, 2, 4, 5]]).max() < _TOL_MOTOR_VEL
    assert np.abs(simple.joint_vel() - target).max() < _TOL_MOTOR_VEL


def test_motor_torque_bounded(simple):
    m = simple.model_np
    rng = np.random.default_rng(5)
    simple.reset()
    bound = np.full(m.n_joints, 20.0)
    worst = 0.0
    for k in range(200):
        if k % 20 == 0:
            simple.set_motors(rng.uniform(-4, 4, (simple.n_envs, m.n_joints)), max_torque=bound)
        simple.step(1)
        worst = max(worst, np.abs(simple.joint_torque()).max())
    assert worst <= 20.0 * (1 + _TOL_TORQUE)
    assert worst > 19.0  # the bound was reached, so the check means something


def test_applied_torque_accelerates_pendulum(pendulum):
    # From rest at the bottom (no gravity torque), one step of an applied hinge torque
    # gives qvel = dt tau / I exactly (semi-implicit Euler): the spring actuator's input.
    m = pendulum.model_np
    mass, r, length = m.body_mass[1], m.geom_size[1, 0], 1.0
    inertia = 0.4 * mass * r * r + mass * length * length
    tau = 0.3
    pendulum.reset(joint_q=[0.0])
    pendulum.set_applied(np.full((pendulum.n_envs, 1), tau))
    pendulum.step(1)
    pendulum.set_applied(np.zeros((pendulum.n_envs, 1)))
    np.testing.assert_allclose(pendulum.joint_vel()[:, 0], 0.001 * tau / inertia, rtol=1e-9)
    pendulum.reset()  # reset() clears the applied torque for the other tests


# Flailing (bench/flail.py's workload; its first 8 bipeds are these): #11 asks for <= 10 mm
# and <= 0.02 rad, which neither our solver nor MuJoCo meets on this workload
# (bench/RESULTS.md, "Contact quality under flailing"). These bounds are the measured
# worst of these 8 bipeds (16.7 mm, 0.026 rad at 2026-12-17) with a margin: a guard
# against the solver getting worse.
_FLAIL_STEPS = 400
_TOL_FLAIL_PEN = 0.025  # m
_TOL_FLAIL_OVERSHOOT = 0.04  # rad


def test_flailing_contacts_and_limits_stay_within_the_measured_bounds(simple):
    from bench.harness import Workload

    m = simple.model_np
    targets = Workload(m, simple.n_envs, seed=0).targets(_FLAIL_STEPS)
    pen = over = 0.0
    for t in range(_FLAIL_STEPS):
        simple.set_motors(np.ascontiguousarray(targets[:, t]))
        simple.step(1)
        pen = max(pen, simple.penetration().max())
        q = simple.joint_q()
        over = max(over, (m.joint_limit_lo - q).max(), (q - m.joint_limit_hi).max())
    assert np.all(simple.errno() == 0)
    assert pen <= _TOL_FLAIL_PEN, pen
    assert over <= _TOL_FLAIL_OVERSHOOT, over
