"""Float64 NumPy reference of the CTRNN, vectorised over networks (Santos & Campo 2012, Sect. 3-4).

The trusted twin of the Taichi kernels in ``ctrnn.kernels``: same equations, same order
within a step, same noise (``ctrnn.noise``), same ``simulate`` signature. Slow (one NumPy
pass per step), so it is for tests and small studies.

One step, state t -> t + 1 (all neurons simultaneously):

1. Eq. 1, forward Euler with the old biases:
   ``y += dt / tau * (-y + weight @ sigma(y + theta) + I)``.
2. Node noise (Fig. 2): ``y += sqrt(noise_variance) * z``, z from the hash of
   ``(seed, net_id, step0 + t, i_n)``.
3. Adaptive variant only, Eq. 3 with the new y: ``theta -= coef * y`` ("literal") or
   ``theta -= coef * (theta + y)`` ("relax"), then optional clipping to +-bias_limit.
"""

import numpy as np

from ctrnn.api import FULL_TRAJECTORY, Params, Record, Result, Summary, check_state0, sigmoid
from ctrnn.noise import node_noise
from ctrnn.settings import Settings


def center_crossing_bias(weight: np.ndarray) -> np.ndarray:
    """Eq. 2, center-crossing biases: theta_i = -sum_j w_ji / 2 = -weight[..., i, :].sum() / 2.

    Args:
        weight: [..., n_post, n_pre] synapse weights.

    Returns:
        [..., n_post] biases.
    """
    return -0.5 * np.asarray(weight, dtype=np.float64).sum(axis=-1)


def euler_step(y, bias, weight, tau, external_input, dt):
    """Eq. 1, one forward-Euler step for all neurons at once, float64.

    Args:
        y, bias, tau, external_input: [n_nets, n_neurons]; tau in network time units.
        weight: [n_nets, n_post, n_pre].
        dt: Euler step, network time units.

    Returns:
        [n_nets, n_neurons] y(t + 1) before noise.
    """
    synaptic = np.einsum("eij,ej->ei", weight, sigmoid(y + bias))
    return y + dt / tau * (-y + synaptic + external_input)


def adapt_bias(bias, y_new, settings: Settings):
    """Eq. 3 (adaptive bias; Sect. 4) from the new state, then optional clipping.

    ``"literal"``: theta(t+1) = theta(t) - coef * y(t+1);
    ``"relax"``: theta(t+1) = theta(t) - coef * (theta(t) + y(t+1)).
    """
    if settings.adaptation_rule == "literal":
        bias = bias - settings.coef * y_new
    else:
        bias = bias - settings.coef * (bias + y_new)
    if settings.clips:
        bias = np.clip(bias, -settings.bias_limit, settings.bias_limit)
    return bias


def step(y, bias, params: Params, settings: Settings, step_index: int):
    """One full step (Euler, noise, adaptation) of every network, float64.

    Args:
        y, bias: [n_nets, n_neurons] state at t.
        params: the networks; ``params.bias`` is not read here.
        settings: integration, variant, adaptation and noise settings.
        step_index: absolute Euler step index keying the noise (``step0 + t``).

    Returns:
        (y, bias) at t + 1, each [n_nets, n_neurons] float64.
    """
    y_new = euler_step(y, bias, params.weight, params.tau, params.external_input, settings.dt)
    if settings.noise_variance > 0:
        noise = node_noise(settings.seed_u32, params.net_id, step_index, params.n_neurons)
        y_new = y_new + settings.noise_std * noise
    if settings.spec.adapts:
        bias = adapt_bias(bias, y_new, settings)
    return y_new, bias


def initial_bias(params: Params, settings: Settings) -> np.ndarray:
    """theta(0), [n_nets, n_neurons] float64: Eq. 2 for "center_crossing", else ``params.bias``.

    Both implementations start from this (Taichi rounds it to float32), so theta(0) is one
    rounding apart and never depends on how a kernel was compiled.
    """
    if settings.spec.bias_from_weights:
        return center_crossing_bias(params.weight)
    return params.bias.copy()


def simulate_reference(
    params: Params,
    state0,
    n_steps: int,
    settings: Settings,
    record: Record = FULL_TRAJECTORY,
    step0: int = 0,
) -> Result:
    """Run ``n_steps`` steps of every network, float64; same contract as ``ctrnn.simulate``.

    Args:
        params: [n_nets] networks.
        state0: [n_nets, n_neurons] initial states y(0).
        n_steps: number of Euler steps.
        settings: see ``Settings``.
        record: which states to keep and which summary to compute.
        step0: absolute index of the first step, so that a continued run draws fresh noise.

    Returns:
        ``Result`` with float64 arrays.
    """
    y = check_state0(params, state0).copy()
    bias = initial_bias(params, settings)
    times = record.times(n_steps)
    sum_start = record.summary_start(n_steps)
    shape = (params.n_nets, len(times), params.n_neurons)
    rec_y, rec_bias = np.empty(shape), np.empty(shape)
    n = params.n_neurons
    abs_diff = np.zeros((params.n_nets, n))
    out_min, out_max = np.full((params.n_nets, n), np.inf), np.full((params.n_nets, n), -np.inf)
    out_prev = None
    i_rec = 0
    for t in range(n_steps + 1):
        if t > 0:
            y, bias = step(y, bias, params, settings, step0 + t - 1)
        if i_rec < len(times) and times[i_rec] == t:
            rec_y[:, i_rec], rec_bias[:, i_rec] = y, bias
            i_rec += 1
        if t >= sum_start:
            out = sigmoid(y + bias)
            if t > sum_start:
                abs_diff += np.abs(out - out_prev)
            out_min, out_max = np.minimum(out_min, out), np.maximum(out_max, out)
            out_prev = out
    summary = None
    if record.summary_window is not None:
        summary = Summary(record.summary_window, abs_diff, out_min, out_max)
    return Result(times, rec_y, rec_bias, y, bias, summary)
