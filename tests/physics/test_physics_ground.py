"""The piecewise-planar ground (physics.ground): flat, then the paper's slope from x0.

Contacts against it keep the bounds of the single-plane validation (resting penetration
1 mm, creep 0.1 mm in 5 s, impacts 1 cm), and on the flat part the simulation is the
single plane's, bit for bit.
"""

import numpy as np
import pytest

from physics.ground import Ground

_TOL_REST_PEN = 1e-3  # m, as tests/physics/test_physics_validation.py
_TOL_CREEP = 1e-4  # m over 5 s
_TOL_IMPACT_PEN = 1e-2  # m
X0 = 2.0
SLOPE = 8.6
TRANSITION = Ground.transition(SLOPE, X0)


def test_transition_geometry():
    s = np.deg2rad(SLOPE)
    assert TRANSITION.height(1.0) == 0.0
    assert TRANSITION.height(X0 + 1.0) == pytest.approx(np.tan(s))
    assert TRANSITION.slope_at(0.0) == 0.0 and TRANSITION.slope_at(X0 + 0.01) == SLOPE
    # a point 0.1 m above the slope, along its normal, far past the corner
    p = np.array([X0 + 3.0, 0.0, 3.0 * np.tan(s)]) + 0.1 * TRANSITION.normals()[1]
    sep, plane = TRANSITION.separation(p)
    assert sep == pytest.approx(0.1) and plane == 1
    # in the valley's corner, below both surfaces: the deeper one is the separation
    sep, plane = TRANSITION.separation(np.array([X0 + 0.01, 0.0, -0.02]))
    assert plane == 1 and sep < -0.02


def test_ground_profiles_that_are_not_unions_are_refused():
    with pytest.raises(ValueError, match="ridge"):
        Ground((8.6, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError, match="uphill"):
        Ground.transition(-5.0, 2.0)


def _trajectory(sim, ground, steps=200):
    sim.configure(ground=ground)
    sim.reset()
    m = sim.model_np
    t = np.arange(sim.n_envs)[:, None] + np.arange(m.n_joints)[None, :]
    out = []
    for k in range(steps // 10):
        sim.set_motors(3.0 * np.sin(0.3 * k + t))
        sim.step(10)
        out.append(sim.qvel().copy())
    return np.array(out)


def test_on_the_flat_part_a_transition_is_the_single_plane(simple):
    flat = _trajectory(simple, Ground.plane(0.0))
    transition = _trajectory(simple, TRANSITION)
    simple.configure(slope_deg=0.0)
    assert np.array_equal(flat, transition)


def test_a_transition_to_a_0_degree_slope_is_the_plane(simple):
    """Two coincident planes gave each contact point twice (other numbers than the plane's,
    found by the keys-act matrix): a 0 deg transition is the plane itself."""
    assert Ground.transition(0.0, 2.0) == Ground.plane(0.0)
    flat = _trajectory(simple, Ground.plane(0.0))
    assert np.array_equal(flat, _trajectory(simple, Ground.transition(0.0, 0.0)))
    simple.configure(slope_deg=0.0)


def _settle(sim, base_pos, base_quat=None):
    """(deepest penetration after a 0.5 s settle, creep over the next 5 s, errno)."""
    sim.reset(base_pos=base_pos, base_quat=base_quat)
    sim.set_motors(np.zeros((sim.n_envs, max(sim.model_np.n_joints, 1))))
    sim.step(50)
    p0 = sim.body_pos()
    pen = 0.0
    for _ in range(50):
        sim.step(10)
        pen = max(pen, sim.penetration().max())
    return pen, np.abs(sim.body_pos() - p0).max(), sim.errno()


def test_box_at_rest_on_the_slope_part(box):
    box.configure(ground=TRANSITION)
    s = np.deg2rad(SLOPE)
    pos, quat, _ = box.model_np.standing_pose(SLOPE)  # on a slope through the origin
    along = np.array([np.cos(s), 0.0, np.sin(s)])
    pen, creep, errno = _settle(box, pos + [X0, 0.0, 0.0] + 1.5 * along, quat)
    box.configure(slope_deg=0.0)
    assert pen <= _TOL_REST_PEN and creep <= _TOL_CREEP and errno[0] == 0


def test_biped_dropped_into_the_corner_rests_there(simple):
    """Feet landing across the valley (heels on the flat, toes on the slope) from 5 cm:
    with its joints held the biped stands if its heels are on the flat and topples back
    otherwise; either way the impacts, and the rest after 2.5 s, keep the bounds."""
    simple.configure(ground=TRANSITION)
    pos, _, _ = simple.model_np.standing_pose()
    x = np.linspace(X0 - 0.02, X0 + 0.02, simple.n_envs)
    start = np.tile(pos + [0.0, 0.0, 0.05], (simple.n_envs, 1))
    start[:, 0] += x
    simple.reset(base_pos=start)
    simple.set_motors(np.zeros((simple.n_envs, simple.model_np.n_joints)))
    impact = 0.0
    for _ in range(250):
        simple.step(1)
        impact = max(impact, simple.penetration().max())
    p0 = simple.body_pos()
    pen = 0.0
    for _ in range(50):
        simple.step(10)
        pen = max(pen, simple.penetration().max())
    creep = np.abs(simple.body_pos() - p0).max()
    errno = simple.errno()
    simple.configure(slope_deg=0.0)
    assert impact <= _TOL_IMPACT_PEN and pen <= _TOL_REST_PEN and np.all(errno == 0)
    assert creep <= _TOL_CREEP
