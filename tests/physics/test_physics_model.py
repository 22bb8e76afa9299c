"""Table 1 models as NumPy arrays: counts, masses, joint order, standing pose."""

import numpy as np
import pytest

from physics.contacts import contact_candidates
from physics.model import KINDS, build_model

_TOL_GEOM = 1e-12  # m: exact arithmetic on the model's own numbers

SIMPLE_JOINTS = ("left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle")


def test_counts_and_joint_order():
    simple, complete = build_model("simple"), build_model("complete")
    assert (simple.n_bodies, simple.n_joints, simple.n_dofs) == (7, 6, 12)
    assert (complete.n_bodies, complete.n_joints, complete.n_dofs) == (10, 9, 15)
    assert simple.joint_name == SIMPLE_JOINTS
    assert complete.joint_name == SIMPLE_JOINTS + ("left_shoulder", "right_shoulder", "neck")
    for m in (simple, complete):
        assert m.body_parent[0] == -1
        assert np.all(m.body_parent[1:] < np.arange(1, m.n_bodies))
        assert np.all(m.joint_body == np.arange(1, m.n_bodies))


def test_masses_follow_volume_and_scale():
    m = build_model("simple")
    leg = np.pi * 0.05**2 * 0.5 * 1000.0
    assert m.body_mass[1] == pytest.approx(leg, rel=1e-12)
    assert m.body_mass[3] == pytest.approx(6 * 0.005 * 0.1 * 0.01 * 1000.0, rel=1e-12)
    assert m.body_mass[1] / m.body_mass[3] > 130.0  # the thigh/foot ratio of the brief
    m2 = build_model("simple", mass_scale=2.0)
    np.testing.assert_allclose(m2.body_mass, 2 * m.body_mass, rtol=1e-14)
    np.testing.assert_allclose(m2.body_inertia, 2 * m.body_inertia, rtol=1e-14)
    for b in range(m.n_bodies):
        assert np.all(np.linalg.eigvalsh(m.body_inertia[b]) > 0)


def test_leg_geometry_moves_masses_anchors_and_the_stance():
    """The morphology keys (issue 25): each segment's mass follows its own cylinder, the
    joint anchors its lengths, and the standing pose still touches the plane."""
    m = build_model("simple", thigh_length=0.4, shank_length=0.6, leg_radius=0.04,
                    leg_spacing=0.3)  # fmt: skip
    names = list(m.body_name)
    thigh, shank = names.index("left_thigh"), names.index("left_shank")
    foot = names.index("left_foot")
    assert m.body_mass[thigh] == pytest.approx(np.pi * 0.04**2 * 0.4 * 1000.0, rel=1e-12)
    assert m.body_mass[shank] == pytest.approx(np.pi * 0.04**2 * 0.6 * 1000.0, rel=1e-12)
    np.testing.assert_allclose(m.body_pos[shank], [0.0, 0.0, -0.4], atol=_TOL_GEOM)
    np.testing.assert_allclose(m.body_pos[foot], [0.0, 0.0, -0.6], atol=_TOL_GEOM)
    np.testing.assert_allclose(abs(m.body_pos[thigh][1]), 0.15, atol=_TOL_GEOM)
    hip = np.pi * 0.05**2 * 0.3 * 1000.0  # the hip cylinder spans the leg spacing
    assert m.body_mass[0] == pytest.approx(hip, rel=1e-12)
    pos, quat, q = m.standing_pose(0.0)
    body_pos, body_rot = m.body_world_poses(pos, quat, q)
    cb, cp, cr = contact_candidates(m)
    world = body_pos[cb] + np.einsum("kij,kj->ki", body_rot[cb], cp)
    assert (world[:, 2] - cr).min() == pytest.approx(0.0, abs=_TOL_GEOM)
    assert pos[2] == pytest.approx(build_model("simple").standing_pose(0.0)[0][2], abs=0.01)


def test_limits_of_table_1():
    m = build_model("complete")
    lo = dict(zip(m.joint_name, m.joint_limit_lo, strict=True))
    hi = dict(zip(m.joint_name, m.joint_limit_hi, strict=True))
    assert (lo["left_hip"], hi["left_hip"]) == pytest.approx((-np.pi / 6, 0.75 * np.pi))
    assert (lo["right_knee"], hi["right_knee"]) == pytest.approx((-0.75 * np.pi, 0.0))
    assert (lo["left_ankle"], hi["left_ankle"]) == pytest.approx((-0.25 * np.pi, 0.0))
    assert (lo["left_shoulder"], hi["left_shoulder"]) == pytest.approx((-np.pi / 6, 0.75 * np.pi))


@pytest.mark.parametrize("slope", [0.0, 8.6])
@pytest.mark.parametrize("kind", ["simple", "complete", "box"])
def test_standing_pose_touches_the_plane(kind, slope):
    m = build_model(kind)
    pos, quat, q = m.standing_pose(slope)
    s = np.deg2rad(slope)
    normal = np.array([-np.sin(s), 0.0, np.cos(s)])
    body_pos, body_rot = m.body_world_poses(pos, quat, q)
    cb, cp, cr = contact_candidates(m)
    world = body_pos[cb] + np.einsum("kij,kj->ki", body_rot[cb], cp)
    dist = world @ normal - cr
    assert dist.min() == pytest.approx(0.0, abs=_TOL_GEOM)
    assert np.all(q >= m.joint_limit_lo - _TOL_GEOM) and np.all(q <= m.joint_limit_hi + _TOL_GEOM)


def test_hull_filter_keeps_the_sole_support():
    m = build_model("simple")
    cb, cp, _ = contact_candidates(m)
    foot = cp[cb == 3]
    assert len(foot) < 48  # inner corners of the arch are dropped
    assert foot[:, 2].min() == pytest.approx(-0.0121, abs=1e-4)  # heel and toe edges kept


def test_unknown_kind_lists_valid_ones():
    with pytest.raises(ValueError, match="valid: " + ", ".join(KINDS)):
        build_model("biped")
