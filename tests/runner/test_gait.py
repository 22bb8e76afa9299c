"""runner.measure.gait (walker / shuffler / lunger / faller) on made-up trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from physics.model import build_model
from runner.measure import gait
from runner.measure.trajectory import BipedTrajectory

SIMPLE = build_model("simple")
DT = 0.01


def _walk(n_frames=801, period=40, speed=0.35, feet="alternate"):
    """A biped whose feet land in turn every period/2 frames, moving at ``speed`` m/s."""
    names = list(SIMPLE.body_name)
    nb = len(names)
    t = np.arange(n_frames) * DT
    body_pos = np.zeros((n_frames, nb, 3))
    i_l, i_r = names.index("left_foot"), names.index("right_foot")
    body_pos[:, i_l, 1], body_pos[:, i_r, 1] = 0.1, -0.1
    phase = (np.arange(n_frames) % period) / period
    # Left foot swings in the first half of each cycle, right in the second; a swinging
    # foot moves at twice the body's speed from half a stride behind the other foot to
    # half a stride ahead (so the feet overtake each other).
    swing_l = phase < 0.4 if feet == "alternate" else phase < 0.4
    swing_r = (phase >= 0.5) & (phase < 0.9) if feet == "alternate" else phase < 0.4
    stride = 2 * speed * 0.4 * period * DT
    for i_f, swing, x0 in ((i_l, swing_l, 0.0), (i_r, swing_r, stride / 2)):
        v = np.where(swing, 2 * speed, 0.0)
        body_pos[:, i_f, 0] = x0 + np.concatenate([[0.0], np.cumsum(v[1:] * DT)])
    contact_pos = np.zeros((n_frames, 4, 3))
    count = np.zeros(n_frames, dtype=int)
    for k in range(n_frames):
        pts = [y for y, s in ((0.1, swing_l[k]), (-0.1, swing_r[k])) if not s]
        count[k] = len(pts)
        for j, y in enumerate(pts):
            contact_pos[k, j] = (0.0, y, 0.0)
    com = np.zeros((n_frames, 3))
    com[:, 0] = speed * t
    act = np.full((n_frames, SIMPLE.n_joints), 0.5)
    act[:, 0] = 0.5 + 0.4 * np.sin(2 * np.pi * np.arange(n_frames) / period)
    quat = np.zeros((n_frames, nb, 4))
    quat[..., 0] = 1
    return BipedTrajectory(
        body_pos=body_pos,
        body_quat=quat,
        com=com,
        activation=act,
        joint_q=np.zeros((n_frames, SIMPLE.n_joints)),
        contact_pos=contact_pos,
        contact_count=count,
        dt=DT,
    )


def _classify(g):
    return gait.classify(g, walker_distance=2.0, walker_steps=6, lunge_distance=0.25)


def test_alternating_steps_make_a_walker():
    g = gait.measure(_walk(), SIMPLE, dt=DT, slope_deg=0.0, in_band_whole=True)
    # 20 cycles of 40 frames: each foot lands once per cycle (the first left landing
    # follows the first swing), 2.8 m at 0.35 m/s.
    assert g["steps_left"] == 20 and g["steps_right"] == 20
    assert g["alternating"] and g["alternating_steps"] == 40
    assert g["distance_m"] == pytest.approx(2.8)
    assert g["overtakes"] >= 30
    assert g["cadence_per_min"] == pytest.approx(40 / 8.0 * 60)
    assert g["stride_m"] == pytest.approx(2 * 0.35 * 0.4 * 40 * DT)
    assert g["duty_factor"] == pytest.approx(0.6, abs=0.01)
    assert g["hip_period_steps"] == pytest.approx(40, rel=0.02)
    assert _classify(g) == "walker"


def test_hopping_on_both_feet_is_no_walker():
    g = gait.measure(_walk(feet="together"), SIMPLE, dt=DT, slope_deg=0.0, in_band_whole=True)
    assert not g["alternating"]
    assert _classify(g) == "shuffler"  # in the band the whole time, but not alternating


def test_short_or_ended_episodes():
    walk = _walk()
    slow = gait.measure(_walk(speed=0.1), SIMPLE, dt=DT, slope_deg=0.0, in_band_whole=True)
    assert _classify(slow) == "shuffler"  # 0.8 m: short of 2 m
    ended = gait.measure(walk, SIMPLE, dt=DT, slope_deg=0.0, in_band_whole=False)
    assert _classify(ended) == "lunger"
    short = _walk(n_frames=51)
    fell = gait.measure(short, SIMPLE, dt=DT, slope_deg=0.0, in_band_whole=False)
    assert fell["distance_m"] < 0.25 and _classify(fell) == "faller"


def test_counts_lists_every_class():
    assert gait.counts(["walker", "lunger", "walker"]) == {
        "walker": 2,
        "shuffler": 0,
        "lunger": 1,
        "faller": 0,
    }
