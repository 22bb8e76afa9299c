"""Batched Taichi CTRNN simulation, float32 (Santos & Campo 2012, Eqs. 1-4, Sect. 3-4).

Host wrapper of ``ctrnn.kernels.kernel_simulate``: one launch for the whole batch, one
thread per network. Same contract as ``ctrnn.reference.simulate_reference`` (float64).
"""

import numpy as np

from ctrnn import kernels
from ctrnn.api import FULL_TRAJECTORY, Params, Record, Result, Summary, check_state0
from ctrnn.reference import initial_bias
from ctrnn.settings import Settings

_I32_MAX = 2**31 - 1


def _f32(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


def simulate(
    params: Params,
    state0,
    n_steps: int,
    settings: Settings,
    record: Record = FULL_TRAJECTORY,
    step0: int = 0,
) -> Result:
    """Run ``n_steps`` Euler steps of every network in one Taichi launch (float32).

    Args:
        params: [n_nets] networks (``Params``).
        state0: [n_nets, n_neurons] initial states y(0).
        n_steps: number of steps; the trajectory has states t = 0 .. n_steps.
        settings: dt, variant, adaptation rule, coef, bias_limit, noise (``Settings``).
        record: recorded states and in-kernel summary (``Record``).
        step0: absolute index of the first step (keys the noise; continue a run with
            ``step0 + n_steps``).

    Returns:
        ``Result``: float32 ``y``/``bias``/``final_*``, float64 ``summary``.
    """
    y0 = check_state0(params, state0)
    if n_steps < 0 or step0 < 0 or step0 + n_steps > _I32_MAX:
        raise ValueError("need 0 <= n_steps, 0 <= step0 and step0 + n_steps < 2**31")
    n_nets, n = params.n_nets, params.n_neurons
    times = record.times(n_steps)
    sum_start = record.summary_start(n_steps)
    n_rec = len(times)
    if n_nets == 0:  # Taichi ndarrays cannot be empty: answer without a launch
        empty = np.zeros((0, n_rec, n), np.float32)
        final = np.zeros((0, n), np.float32)
        summary = None
        if record.summary_window:
            summary = Summary(record.summary_window, *(np.zeros((0, n)) for _ in range(3)))
        return Result(times, empty, empty.copy(), final, final.copy(), summary)
    # Taichi ndarrays cannot be empty: unused outputs get a [1, ...] placeholder.
    rec_shape = (n_nets, n_rec, n) if n_rec else (1, 1, n)
    rec_y, rec_bias = np.zeros(rec_shape, np.float32), np.zeros(rec_shape, np.float32)
    final_y, final_bias = np.zeros((n_nets, n), np.float32), np.zeros((n_nets, n), np.float32)
    sum_shape = (n_nets, n) if record.summary_window else (1, n)
    abs_diff, out_min, out_max = (np.zeros(sum_shape) for _ in range(3))
    dt, coef, bias_limit, noise_std, adapt, rule, seed = settings.kernel_args()
    kernels.kernel_simulate(
        _f32(params.weight),
        _f32(params.tau),
        _f32(initial_bias(params, settings)),
        _f32(params.external_input),
        np.ascontiguousarray(params.net_id, dtype=np.uint32),
        _f32(y0),
        rec_y,
        rec_bias,
        final_y,
        final_bias,
        abs_diff,
        out_min,
        out_max,
        n_steps,
        step0,
        int(times[0]) if n_rec else n_steps + 1,
        record.every,
        n_rec,
        sum_start,
        dt,
        coef,
        bias_limit,
        noise_std,
        seed,
        adapt,
        rule,
        n,
    )
    if not n_rec:
        rec_y, rec_bias = (np.zeros((n_nets, 0, n), np.float32) for _ in range(2))
    summary = None
    if record.summary_window:
        summary = Summary(record.summary_window, abs_diff, out_min, out_max)
    return Result(times, rec_y, rec_bias, final_y, final_bias, summary)
