"""Trajectory analysis for the CTRNN studies (Figs. 1 and 2, the census).

Everything here reads recorded neuron outputs ``[..., n_steps, n_neurons]``
(the sigmoid outputs, in (0, 1)) after the transient; nothing re-simulates.

- ``classify``: fixed point vs oscillation, by the peak-to-peak range of the
  outputs over the window (``FIXED_POINT_RANGE``).
- ``attractor_signature`` / ``count_attractors``: distinct attractors, compared
  by phase-independent invariants (per-neuron min and max over the window), so
  that two starts that land on the same limit cycle at different phases count
  once. (A mean would depend on the phase unless the window spans a whole
  number of periods.)
- ``dominant_period``: the period of one output, from the spectral peak of the
  window (Hann window, parabolic interpolation between bins), with the share
  of the signal's power near that peak as a measure of how periodic it is.
"""

from __future__ import annotations

import numpy as np

# An output that moves less than this over the whole window is at rest. The
# outputs live in (0, 1); float32 rounding of a settled trajectory is ~1e-7.
FIXED_POINT_RANGE = 1e-3
# Two attractors are the same when their invariants (min/max per neuron)
# differ by less than this (outputs in (0, 1)). Window-edge effects on a limit
# cycle's observed min/max stay below it when the window spans several cycles.
ATTRACTOR_TOL = 2e-2


def output_range(outputs: np.ndarray) -> np.ndarray:
    """Peak-to-peak range over time of each neuron. ``[..., T, N] -> [..., N]``."""
    return outputs.max(axis=-2) - outputs.min(axis=-2)


def classify(outputs: np.ndarray, tol: float = FIXED_POINT_RANGE) -> np.ndarray:
    """True where the trajectory oscillates (a limit cycle, or anything not at
    rest); False at a fixed point. ``[..., T, N] -> [...]`` bool."""
    return output_range(outputs).max(axis=-1) > tol


def attractor_signature(outputs: np.ndarray) -> np.ndarray:
    """Phase-independent invariants of each trajectory's attractor:
    per-neuron (min, max) over the window. ``[..., T, N] -> [..., 2N]``."""
    return np.concatenate([outputs.min(axis=-2), outputs.max(axis=-2)], axis=-1)


def count_attractors(outputs: np.ndarray, tol: float = ATTRACTOR_TOL) -> tuple[int, np.ndarray]:
    """Group trajectories ``[n, T, N]`` by attractor.

    Returns the number of distinct attractors and, per trajectory, the index
    of its attractor (in order of first appearance). Greedy leader clustering
    on the signatures with the max-norm: deterministic and order-stable.
    """
    sig = attractor_signature(outputs)
    leaders: list[np.ndarray] = []
    labels = np.empty(len(sig), dtype=np.int64)
    for i, s in enumerate(sig):
        for k, lead in enumerate(leaders):
            if np.max(np.abs(s - lead)) < tol:
                labels[i] = k
                break
        else:
            labels[i] = len(leaders)
            leaders.append(s)
    return len(leaders), labels


def dominant_period(signal: np.ndarray, dt: float) -> tuple[float, float]:
    """Period (in the units of ``dt``) of the strongest oscillation of a 1-D
    signal, and the fraction of its (mean-removed) power within two bins of
    that peak. A constant signal gives ``(nan, 0.0)``."""
    x = np.asarray(signal, dtype=np.float64)
    x = x - x.mean()
    if np.ptp(x) < FIXED_POINT_RANGE:
        return float("nan"), 0.0
    w = np.hanning(len(x))
    power = np.abs(np.fft.rfft(x * w)) ** 2
    power[0] = 0.0
    k = int(np.argmax(power))
    if 0 < k < len(power) - 1:
        a, b, c = np.log(power[k - 1 : k + 2] + 1e-300)
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    else:
        shift = 0.0
    freq = (k + shift) / (len(x) * dt)
    share = power[max(k - 2, 0) : k + 3].sum() / power.sum()
    return (1.0 / freq if freq > 0 else float("nan")), float(share)


def amplitude(signal: np.ndarray) -> float:
    """Peak-to-peak amplitude of a 1-D signal."""
    return float(np.ptp(np.asarray(signal)))


# ---------------------------------------------------------------------------
# Gait rhythm of evolved controllers (Figs. 6-9; Santos & Campo 2012, Sect. 7.1-7.2).
# Signals are sampled once per network iteration (one network step per physics step),
# so with ``dt = 1`` periods are in iterations (the paper's "76 time iterations").

# Below this share of its power near the spectral peak a signal has no clear rhythm.
RHYTHM_SHARE = 0.2


def joint_spectrum_period(signals: np.ndarray, dt: float = 1.0) -> tuple[float, float]:
    """Dominant period of several signals together ``[T, k]``: the peak of the sum of
    their power spectra (each mean-removed, Hann window; parabolic interpolation), and
    the share of the summed power within two bins of it. Left and right nodes of a gait
    share the period and differ in phase, so their spectra add without cancelling.
    All-constant signals give ``(nan, 0.0)``."""
    x = np.asarray(signals, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    x = x - x.mean(axis=0)
    moving = np.ptp(x, axis=0) >= FIXED_POINT_RANGE
    if len(x) < 4 or not moving.any():
        return float("nan"), 0.0
    w = np.hanning(len(x))[:, None]
    power = (np.abs(np.fft.rfft(x[:, moving] * w, axis=0)) ** 2).sum(axis=1)
    power[0] = 0.0
    k = int(np.argmax(power))
    shift = 0.0
    if 0 < k < len(power) - 1:
        a, b, c = np.log(power[k - 1 : k + 2] + 1e-300)
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    freq = (k + shift) / (len(x) * dt)
    share = power[max(k - 2, 0) : k + 3].sum() / power.sum()
    return (1.0 / freq if freq > 0 else float("nan")), float(share)


def cycle_period(signal: np.ndarray, dt: float = 1.0, hysteresis: float = 0.25) -> float:
    """Median time between successive upward crossings of a signal's mid-level
    (cycle detection), with a hysteresis of ``hysteresis`` times its peak-to-peak
    range so that jitter near the level is not counted. NaN with fewer than two
    complete cycles."""
    x = np.asarray(signal, dtype=np.float64)
    if len(x) < 3 or np.ptp(x) < FIXED_POINT_RANGE:
        return float("nan")
    mid, band = 0.5 * (x.max() + x.min()), hysteresis * np.ptp(x) / 2
    ups, armed = [], False
    for t, v in enumerate(x):
        if v < mid - band:
            armed = True
        elif v > mid + band and armed:
            ups.append(t)
            armed = False
    if len(ups) < 3:
        return float("nan")
    return float(np.median(np.diff(ups)) * dt)


def rhythm(outputs: np.ndarray, nodes: list[int], dt: float = 1.0) -> dict:
    """The rhythm of a group of nodes ``outputs[:, nodes]`` ``[T, N]``: the spectral
    period of the group (``joint_spectrum_period``), its frequency, the share of power
    at the peak, and the cycle-detection period of the group's most active node (a
    cross-check). ``rhythmic`` when the share reaches ``RHYTHM_SHARE``."""
    sig = np.asarray(outputs, dtype=np.float64)[:, nodes]
    period, share = joint_spectrum_period(sig, dt)
    busiest = int(np.argmax(np.ptp(sig, axis=0))) if sig.shape[1] else 0
    cycle = cycle_period(sig[:, busiest], dt) if sig.shape[1] else float("nan")
    return {
        "period": float(period),
        "frequency": float(1.0 / period) if np.isfinite(period) else float("nan"),
        "share": share,
        "cycle_period": cycle,
        "rhythmic": bool(share >= RHYTHM_SHARE and np.isfinite(period)),
    }
