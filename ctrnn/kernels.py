"""Taichi maths of the CTRNN: Eq. 1 (Euler), Eq. 2, Eqs. 3/4 and node noise (Santos & Campo 2012).

Maths only: module-level ``func_<verb>`` / ``kernel_<verb>``, reading and writing only their
arguments; no fields are allocated here and ``ti.init`` is never called. float32 throughout,
except the summary accumulators (float64). One thread owns one network for the whole run,
so no atomics and no dependence on the thread count.

The step, for a later kernel (e.g. runner's episode: ctrnn step -> joint commands ->
physics step) to call on register values::

    settings = StepSettings(coef=coef, bias_limit=bias_limit, noise_std=noise_std,
                            adapt=adapt, rule=rule, seed=seed)
    y, bias = func_step(y, bias, weight, rate, external_input, settings, net_id, step)

    y, bias, rate, external_input : ti.Vector(n) float32 (rate_i = dt / tau_i)
    weight                        : ti.Matrix(n, n) float32, weight[i_post, i_pre]
    settings                      : ``StepSettings``, the settings of ``ctrnn.Settings``
                                    that act within a step (``Settings.kernel_args``):
      coef, bias_limit, noise_std : float32 (bias_limit <= 0: no clipping)
      adapt, rule                 : int32 (adapt != 0: adaptive variant;
                                    rule RULE_LITERAL or RULE_RELAX)
      seed                        : uint32, the noise key's seed
    net_id, step                  : uint32, the rest of the noise key (step = absolute
                                    Euler step index)
    returns                       : (y(t+1), bias(t+1)), ti.Vector(n) float32 each

A caller whose coef changes during an episode (a schedule) sets ``settings.coef`` between steps.

Order within one step (the same in ``ctrnn.reference``): Euler update of all y with the old
biases (Eq. 1), then node noise on y (Fig. 2), then bias adaptation from the new y (Eq. 3;
Eq. 4 is Eq. 3 with y(t+1) written out by the Euler step), then optional clipping.

``func_load_network(fields, i_e, dt)`` and ``func_store_network(fields, i_e, y, bias)``
move one network between a ``ctrnn.fields.CTRNNFields`` container and registers.
"""

import taichi as ti

from ctrnn.noise import GOLDEN
from ctrnn.settings import RULE_LITERAL, RULE_RELAX  # noqa: F401 (documented kernel codes)

_GOLDEN = GOLDEN  # the same constant as the NumPy twin
_U24 = 2.0**-24

StepSettings = ti.types.struct(
    coef=ti.f32, bias_limit=ti.f32, noise_std=ti.f32, adapt=ti.i32, rule=ti.i32, seed=ti.u32
)
"""The settings one CTRNN step reads (see the module docstring), as one struct value."""


@ti.func
def func_mix32(h):
    """murmur3 fmix32 on a ti.u32 (twin of ``ctrnn.noise.mix32``)."""
    h ^= h >> ti.u32(16)
    h *= ti.u32(0x85EBCA6B)
    h ^= h >> ti.u32(13)
    h *= ti.u32(0xC2B2AE35)
    h ^= h >> ti.u32(16)
    return h


@ti.func
def func_hash_fold(h, key):
    """Fold one key into a running hash: mix32((h ^ key) + GOLDEN), uint32."""
    return func_mix32((ti.cast(h, ti.u32) ^ ti.cast(key, ti.u32)) + ti.u32(_GOLDEN))


@ti.func
def func_hash_u32(seed, net_id, step, index):
    """uint32 hash of (seed, net_id, step, index) (twin of ``ctrnn.noise.hash_u32``)."""
    return func_hash_fold(func_noise_key(seed, net_id, step), index)


@ti.func
def func_noise_key(seed, net_id, step):
    """The hash of (seed, net_id, step), shared by all neurons of one network and step.

    The keys are folded in order, so a step computes this prefix once and folds in only the
    per-neuron index (2 mixes per draw instead of 4); same bits as ``func_hash_u32``.
    """
    return func_hash_fold(func_hash_fold(seed, net_id), step)


@ti.func
def func_standard_normal_keyed(key, i_n):
    """float32 standard normal of neuron ``i_n`` given ``key = func_noise_key(...)``.

    Twin of ``ctrnn.noise.standard_normal``: the uniforms are bit-identical (a 2**-24 grid is
    exact in float32); log, sqrt and cos are float32.
    """
    index = ti.cast(i_n, ti.u32) * ti.u32(2)
    h1 = func_hash_fold(key, index)
    h2 = func_hash_fold(key, index + ti.u32(1))
    u1 = 1.0 - ti.cast(h1 >> ti.u32(8), ti.f32) * _U24
    u2 = ti.cast(h2 >> ti.u32(8), ti.f32) * _U24
    return ti.sqrt(-2.0 * ti.log(u1)) * ti.cos(2.0 * ti.math.pi * u2)


@ti.func
def func_standard_normal(seed, net_id, step, i_n):
    """float32 standard normal of key (seed, net_id, step, i_n), Box-Muller."""
    return func_standard_normal_keyed(func_noise_key(seed, net_id, step), i_n)


@ti.func
def func_sigmoid(x):
    """Logistic 1 / (1 + exp(-x)) (scalar or vector); exp overflow gives exactly 0."""
    return 1.0 / (1.0 + ti.exp(-x))


@ti.func
def func_center_crossing_bias(weight):
    """Eq. 2: theta_i = -sum_j w_ji / 2 = -sum over i_pre of weight[i, i_pre] / 2.

    Args:
        weight: ti.Matrix(n, n) float32, ``weight[i_post, i_pre]``.

    Returns:
        ti.Vector(n) float32.
    """
    bias = ti.Vector.zero(ti.f32, weight.n)
    for i_post in ti.static(range(weight.n)):
        total = 0.0
        for i_pre in ti.static(range(weight.m)):
            total += weight[i_post, i_pre]
        bias[i_post] = -0.5 * total
    return bias


@ti.func
def func_step(y, bias, weight, rate, external_input, settings, net_id, step):
    """One CTRNN step of one network on register values; see the module docstring.

    Eq. 1 (Euler, old biases) -> noise on y (Fig. 2) -> Eq. 3 (adaptive only) -> clipping.
    """
    synaptic = weight @ func_sigmoid(y + bias)
    y_new = y + rate * (-y + synaptic + external_input)
    if settings.noise_std > 0.0:
        key = func_noise_key(settings.seed, net_id, step)
        for i_n in ti.static(range(y.n)):
            y_new[i_n] += settings.noise_std * func_standard_normal_keyed(key, i_n)
    bias_new = bias
    if settings.adapt != 0:
        if settings.rule == RULE_LITERAL:
            bias_new = bias - settings.coef * y_new
        else:
            bias_new = bias - settings.coef * (bias + y_new)
        if settings.bias_limit > 0.0:
            bias_new = ti.math.clamp(bias_new, -settings.bias_limit, settings.bias_limit)
    return y_new, bias_new


@ti.func
def func_load_network(fields: ti.template(), i_e, dt):
    """Registers of network ``i_e`` of a ``CTRNNFields``: (y, bias, weight, rate, input).

    ``rate = dt / tau`` (float32); shapes as in ``func_step``.
    """
    n = ti.static(fields.n_neurons)
    y = ti.Vector.zero(ti.f32, n)
    bias = ti.Vector.zero(ti.f32, n)
    rate = ti.Vector.zero(ti.f32, n)
    external_input = ti.Vector.zero(ti.f32, n)
    weight = ti.Matrix.zero(ti.f32, n, n)
    for i_post in ti.static(range(n)):
        y[i_post] = fields.neuron_y[i_e, i_post]
        bias[i_post] = fields.neuron_bias[i_e, i_post]
        rate[i_post] = dt / fields.neuron_tau[i_e, i_post]
        external_input[i_post] = fields.neuron_input[i_e, i_post]
        for i_pre in ti.static(range(n)):
            weight[i_post, i_pre] = fields.synapse_weight[i_e, i_post, i_pre]
    return y, bias, weight, rate, external_input


@ti.func
def func_store_network(fields: ti.template(), i_e, y, bias):
    """Write network ``i_e``'s state (y, bias) back into a ``CTRNNFields``."""
    for i_n in ti.static(range(fields.n_neurons)):
        fields.neuron_y[i_e, i_n] = y[i_n]
        fields.neuron_bias[i_e, i_n] = bias[i_n]


@ti.kernel
def kernel_advance(
    fields: ti.template(),
    n_steps: ti.i32,
    step0: ti.i32,
    dt: ti.f32,
    coef: ti.f32,
    bias_limit: ti.f32,
    noise_std: ti.f32,
    adapt: ti.i32,
    rule: ti.i32,
    seed: ti.u32,
):
    """Advance every network of a ``CTRNNFields`` by ``n_steps`` in place (steps step0...)."""
    for i_e in range(fields.n_envs):
        y, bias, weight, rate, external_input = func_load_network(fields, i_e, dt)
        net_id = fields.net_id[i_e]
        settings = StepSettings(
            coef=coef, bias_limit=bias_limit, noise_std=noise_std, adapt=adapt, rule=rule,
            seed=seed,
        )  # fmt: skip
        for t in range(n_steps):
            step = ti.cast(step0 + t, ti.u32)
            y, bias = func_step(y, bias, weight, rate, external_input, settings, net_id, step)
        func_store_network(fields, i_e, y, bias)


_F32_2 = ti.types.ndarray(dtype=ti.f32, ndim=2)
_F32_3 = ti.types.ndarray(dtype=ti.f32, ndim=3)
_F64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)


@ti.kernel
def kernel_simulate(
    weight: _F32_3,
    tau: _F32_2,
    bias0: _F32_2,
    external_input: _F32_2,
    net_id: ti.types.ndarray(dtype=ti.u32, ndim=1),
    y0: _F32_2,
    rec_y: _F32_3,
    rec_bias: _F32_3,
    final_y: _F32_2,
    final_bias: _F32_2,
    sum_abs_diff: _F64_2,
    sum_min: _F64_2,
    sum_max: _F64_2,
    n_steps: ti.i32,
    step0: ti.i32,
    rec_start: ti.i32,
    rec_every: ti.i32,
    rec_count: ti.i32,
    sum_start: ti.i32,
    dt: ti.f32,
    coef: ti.f32,
    bias_limit: ti.f32,
    noise_std: ti.f32,
    seed: ti.u32,
    adapt: ti.i32,
    rule: ti.i32,
    n_neurons: ti.template(),
):
    """Simulate a batch of networks (ndarrays, [i_e, ...]); host wrapper ``ctrnn.simulate``.

    States ``t = rec_start + k * rec_every`` (k < rec_count) go to ``rec_*[i_e, k]``; from
    ``t = sum_start`` on, the output summary is accumulated in float64 (``Record``).
    """
    n = ti.static(n_neurons)
    for i_e in range(weight.shape[0]):
        y = ti.Vector.zero(ti.f32, n)
        bias = ti.Vector.zero(ti.f32, n)
        rate = ti.Vector.zero(ti.f32, n)
        inp = ti.Vector.zero(ti.f32, n)
        weight_e = ti.Matrix.zero(ti.f32, n, n)
        for i_post in ti.static(range(n)):
            y[i_post] = y0[i_e, i_post]
            bias[i_post] = bias0[i_e, i_post]
            rate[i_post] = dt / tau[i_e, i_post]
            inp[i_post] = external_input[i_e, i_post]
            for i_pre in ti.static(range(n)):
                weight_e[i_post, i_pre] = weight[i_e, i_post, i_pre]
        ident = net_id[i_e]
        settings = StepSettings(
            coef=coef, bias_limit=bias_limit, noise_std=noise_std, adapt=adapt, rule=rule,
            seed=seed,
        )  # fmt: skip
        acc = ti.Vector.zero(ti.f64, n)
        lo = ti.Vector.zero(ti.f64, n) + 2.0  # outputs lie in (0, 1)
        hi = ti.Vector.zero(ti.f64, n) - 1.0
        prev = ti.Vector.zero(ti.f64, n)
        for t in range(n_steps + 1):
            if t > 0:
                step = ti.cast(step0 + t - 1, ti.u32)
                y, bias = func_step(y, bias, weight_e, rate, inp, settings, ident, step)
            if t >= rec_start and (t - rec_start) % rec_every == 0:
                i_rec = (t - rec_start) // rec_every
                if i_rec < rec_count:
                    for i_n in ti.static(range(n)):
                        rec_y[i_e, i_rec, i_n] = y[i_n]
                        rec_bias[i_e, i_rec, i_n] = bias[i_n]
            if t >= sum_start:
                out = ti.cast(func_sigmoid(y + bias), ti.f64)
                if t > sum_start:
                    acc += ti.abs(out - prev)
                lo = ti.min(lo, out)
                hi = ti.max(hi, out)
                prev = out
        for i_n in ti.static(range(n)):
            final_y[i_e, i_n] = y[i_n]
            final_bias[i_e, i_n] = bias[i_n]
        if sum_start <= n_steps:
            for i_n in ti.static(range(n)):
                sum_abs_diff[i_e, i_n] = acc[i_n]
                sum_min[i_e, i_n] = lo[i_n]
                sum_max[i_e, i_n] = hi[i_n]


@ti.kernel
def kernel_standard_normal(
    seed: ti.u32,
    net_id: ti.types.ndarray(dtype=ti.u32, ndim=1),
    step0: ti.i32,
    out: _F32_3,
):
    """Fill ``out[i_e, s, i_n]`` with the node noise draw of step ``step0 + s`` (for tests)."""
    for i_e, s, i_n in ti.ndrange(out.shape[0], out.shape[1], out.shape[2]):
        out[i_e, s, i_n] = func_standard_normal(seed, net_id[i_e], ti.cast(step0 + s, ti.u32), i_n)
