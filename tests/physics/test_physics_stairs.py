"""Stairs (physics.ground.Stairs): treads, risers and edges as contact surfaces.

The surfaces NumPy gives (``Stairs.surfaces``) are checked against the geometry by hand;
in the solver a box rests on a tread as on the plane (1 mm, 5 s), a box slid into a
riser stops at it, bipeds dropped across a riser while pitching forward keep a fall's
penetration bound and raise no error, and stairs whose first riser lies beyond everything
reached are the flat ground, bit for bit.
"""

import numpy as np
import pytest

from physics.ground import Ground, Stairs
from tests.physics.test_physics_ground import (
    _TOL_CREEP,
    _TOL_IMPACT_PEN,
    _TOL_REST_PEN,
    _settle,
    _trajectory,
)

# A biped tumbling off a tread lands a shank on the floor from 15 cm and more: measured
# 12 mm into the floor (a plane contact; the same on flat ground from that height).
_TOL_FALL_PEN = 2e-2  # m
STAIRS = Stairs(first=1.0, rise=0.1, run=0.4, count=3)


def test_surfaces_follow_the_geometry():
    p = np.array(
        [
            [0.5, 0.0, 0.05],  # floor, riser 0 ahead at 0.5 m
            [0.95, 0.0, 0.3],  # above step 0's edge (1.0, 0.1)
            [1.2, 0.0, 0.12],  # on tread 0 (z = 0.1), riser 1 at 1.4 m
            [1.01, 0.0, 0.05],  # sunk 1 cm behind riser 0: the riser is nearer than the tread
            [2.5, 0.0, 0.31],  # the top tread (z = 0.3): no step ahead
        ]
    )
    dist, normal, active = STAIRS.surfaces(p)
    np.testing.assert_allclose(dist[:, 0], [0.05, 0.3, 0.02, 0.05, 0.01], atol=1e-12)
    np.testing.assert_allclose(dist[:3, 1], [0.5, np.hypot(0.05, 0.2), 0.2], atol=1e-12)
    assert dist[3, 1] == pytest.approx(-0.01)  # the riser, penetrated
    np.testing.assert_allclose(normal[:, 0], [[0, 0, 1]] * 5)
    np.testing.assert_allclose(normal[1, 1], np.array([-0.05, 0.0, 0.2]) / np.hypot(0.05, 0.2))
    np.testing.assert_allclose(normal[[0, 2, 3], 1], [[-1, 0, 0]] * 3)
    assert active[:4, 1].all() and not active[4, 1]
    sep, slot = STAIRS.separation(p)
    np.testing.assert_allclose(sep, [0.05, np.hypot(0.05, 0.2), 0.02, -0.01, 0.01], atol=1e-12)
    assert list(slot) == [0, 1, 0, 1, 0]
    assert [STAIRS.height(x) for x in (0.0, 1.0, 1.5, 9.0)] == pytest.approx([0, 0.1, 0.2, 0.3])
    assert list(STAIRS.steps_under([0.0, 1.0, 1.79, 1.8, 9.0])) == [0, 1, 2, 3, 3]


def test_stairs_need_positive_dimensions():
    for bad in ((0.0, 0.1, 0.4, 3), (1.0, -0.1, 0.4, 3), (1.0, 0.1, 0.0, 3), (1.0, 0.1, 0.4, 0)):
        with pytest.raises(ValueError, match="stairs need"):
            Stairs(*bad)


def test_box_at_rest_on_a_tread(box):
    box.configure(ground=STAIRS)
    pos, quat, _ = box.model_np.standing_pose()
    pen, creep, errno = _settle(box, pos + [1.6, 0.0, STAIRS.tread_z(1)], quat)
    box.configure(slope_deg=0.0)
    assert pen <= _TOL_REST_PEN and creep <= _TOL_CREEP and errno[0] == 0


def test_box_slid_into_a_riser_stops_at_it(box):
    """A box sliding at 1 m/s along the floor into riser 0 stops against it: no more
    than the impact bound inside, and it does not climb the 10 cm riser."""
    box.configure(ground=STAIRS, friction=0.2)
    pos, quat, _ = box.model_np.standing_pose()
    half = box.model_np.geom_size[0][0]
    start = pos + [STAIRS.first - half - 0.3, 0.0, 0.0]
    qvel = np.zeros(box.model_np.n_dofs)
    qvel[0] = 1.0
    box.reset(base_pos=start, base_quat=quat, qvel=qvel)
    pen = 0.0
    for _ in range(100):
        box.step(1)
        pen = max(pen, box.penetration().max())
    x, z = box.body_pos()[0, 0, [0, 2]]
    errno = box.errno()
    box.configure(slope_deg=0.0)
    assert pen <= _TOL_IMPACT_PEN and errno[0] == 0
    assert x <= STAIRS.first - half + _TOL_IMPACT_PEN and z <= pos[2] + 1e-3


def test_bipeds_falling_onto_the_stairs_give_no_error(simple):
    """Bipeds dropped 5 cm with their joints held across riser 0 (feet on the floor,
    on the edge, on the tread) and pitched forward at 2 rad/s against it: whichever way
    each falls, the impacts keep the fall bound and no biped reports an error."""
    simple.configure(ground=STAIRS)
    pos, _, _ = simple.model_np.standing_pose()
    start = np.tile(pos + [0.0, 0.0, 0.05], (simple.n_envs, 1))
    start[:, 0] += np.linspace(STAIRS.first - 0.4, STAIRS.first + 0.1, simple.n_envs)
    start[:, 2] += np.where(start[:, 0] > STAIRS.first, STAIRS.rise, 0.0)
    qvel = np.zeros(simple.model_np.n_dofs)
    qvel[4] = 2.0  # the base's pitch rate (about +y): falling forward
    simple.reset(base_pos=start, qvel=qvel)
    simple.set_motors(np.zeros((simple.n_envs, simple.model_np.n_joints)))
    impact = 0.0
    for _ in range(300):
        simple.step(1)
        impact = max(impact, simple.penetration().max())
    errno = simple.errno()
    simple.configure(slope_deg=0.0)
    assert impact <= _TOL_FALL_PEN and np.all(errno == 0)


def test_stairs_far_ahead_are_the_flat_ground(simple):
    """Before the first riser is near, the floor is the plane z = 0 in every digit."""
    flat = _trajectory(simple, Ground.plane(0.0), steps=150)
    far = _trajectory(simple, Stairs(first=50.0, rise=0.1, run=0.4, count=3), steps=150)
    simple.configure(slope_deg=0.0)
    assert np.array_equal(flat, far)
