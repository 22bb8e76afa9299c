"""Trajectory analysis: fixed points, attractor counting, periods."""

import numpy as np

from runner.measure import analysis

DT = 0.1


def _sine(period, n=2000, phase=0.0, amp=0.3, mean=0.5):
    t = np.arange(n) * DT
    return mean + amp * np.sin(2 * np.pi * t / period + phase)


def test_classify_fixed_point_vs_cycle():
    rest = np.full((500, 3), 0.25)
    rest[:, 1] += 1e-5 * np.sin(np.arange(500))  # below FIXED_POINT_RANGE
    cycle = np.stack([_sine(7.0, 500), np.full(500, 0.9), _sine(7.0, 500, 1.0)], axis=-1)
    assert analysis.classify(np.stack([rest, cycle])).tolist() == [False, True]


def test_same_cycle_at_other_phase_is_one_attractor():
    a = np.stack([_sine(5.0), _sine(5.0, phase=1.0)], axis=-1)
    b = np.stack([_sine(5.0, phase=2.0), _sine(5.0, phase=3.0)], axis=-1)
    fixed = np.full_like(a, 0.1)
    other_fixed = np.full_like(a, 0.8)
    n, labels = analysis.count_attractors(np.stack([a, fixed, b, other_fixed, fixed]))
    assert n == 3
    assert labels.tolist() == [0, 1, 0, 2, 1]


def test_dominant_period_recovers_sine_period():
    for period in (3.3, 12.5, 40.0):
        p, share = analysis.dominant_period(_sine(period, n=4000), DT)
        assert abs(p - period) / period < 0.01, (period, p)
        assert share > 0.9


def test_dominant_period_of_constant_is_nan():
    p, share = analysis.dominant_period(np.full(100, 0.3), DT)
    assert np.isnan(p) and share == 0.0
