"""Batched Taichi CTRNN (float32) against the float64 reference, and its invariances."""

import numpy as np
import pytest
import taichi as ti

import ctrnn
from ctrnn import kernels

# float32 vs float64, as a fraction of the largest |value| of the compared quantity (states
# reach ~60 with weights in +-16). One step is plain rounding (eps 6e-8 on a few terms).
_TOL_F32_STEP = 1e-6
# Over 200 steps the rounding is amplified by the networks' own sensitivity (center-crossing
# and adaptive networks sit where sigma' is largest); the worst seen over 5,400 random
# six-neuron networks was 1e-4. Longer or chaotic runs diverge, so the horizon is bounded.
_TOL_F32_HORIZON = 5e-4
_HORIZON = 200

_SETTINGS = [
    pytest.param(name, noise_variance, id=f"{name}-noise{noise_variance}")
    for name in sorted(ctrnn.VARIANTS)
    for noise_variance in (0.0, 0.05)
]


def _paper_params(n_nets=64, n=6, seed=0, id_offset=0):
    """Random networks in the paper's ranges (Sect. 6): weights and biases +-16, tau [0.5, 5]."""
    rng = np.random.default_rng(seed)
    params = ctrnn.Params(
        rng.uniform(-16, 16, (n_nets, n, n)),
        rng.uniform(0.5, 5, (n_nets, n)),
        rng.uniform(-16, 16, (n_nets, n)),
        rng.normal(0, 0.5, (n_nets, n)),
        np.arange(n_nets) + id_offset,
    )
    return params, rng.uniform(-1, 1, (n_nets, n))


def _assert_close(actual, desired, tol):
    scale = max(1.0, float(np.abs(desired).max()))
    np.testing.assert_allclose(actual, desired, rtol=0, atol=tol * scale)


@pytest.mark.parametrize(("name", "noise_variance"), _SETTINGS)
def test_one_step_equals_reference(name, noise_variance):
    params, y0 = _paper_params()
    settings = ctrnn.Settings(variant=name, noise_variance=noise_variance, coef=0.1)
    got = ctrnn.simulate(params, y0, 1, settings)
    want = ctrnn.simulate_reference(params, y0, 1, settings)
    _assert_close(got.y, want.y, _TOL_F32_STEP)
    _assert_close(got.bias, want.bias, _TOL_F32_STEP)


@pytest.mark.parametrize(("name", "noise_variance"), _SETTINGS)
def test_trajectory_equals_reference_over_bounded_horizon(name, noise_variance):
    params, y0 = _paper_params()
    settings = ctrnn.Settings(variant=name, noise_variance=noise_variance, coef=0.1, noise_seed=3)
    got = ctrnn.simulate(params, y0, _HORIZON, settings)
    want = ctrnn.simulate_reference(params, y0, _HORIZON, settings)
    assert got.y.dtype == np.float32 and got.y.shape == (64, _HORIZON + 1, 6)
    _assert_close(got.y, want.y, _TOL_F32_HORIZON)
    _assert_close(got.bias, want.bias, _TOL_F32_HORIZON)
    np.testing.assert_allclose(got.output, want.output, rtol=0, atol=_TOL_F32_HORIZON)


def test_relax_rule_with_clipping_equals_reference():
    params, y0 = _paper_params()
    settings = ctrnn.Settings(
        variant="adaptive", adaptation_rule="relax", coef=0.2, bias_limit=4.0, noise_variance=0.1
    )
    got = ctrnn.simulate(params, y0, _HORIZON, settings)
    want = ctrnn.simulate_reference(params, y0, _HORIZON, settings)
    # theta(0) is the caller's (up to 16); every adapted bias after it is clipped.
    assert np.abs(got.bias[:, 1:]).max() == 4.0 and np.abs(want.bias[:, 1:]).max() == 4.0
    _assert_close(got.y, want.y, _TOL_F32_HORIZON)
    _assert_close(got.bias, want.bias, _TOL_F32_HORIZON)


def test_record_modes_and_summary():
    params, y0 = _paper_params()
    settings = ctrnn.Settings(variant="adaptive", noise_variance=0.05)
    full = ctrnn.simulate(params, y0, 120, settings)
    record = ctrnn.Record(window=30, every=4, summary_window=50)
    part = ctrnn.simulate(params, y0, 120, settings, record)
    assert list(part.times) == list(range(91, 121, 4))
    np.testing.assert_array_equal(part.y, full.y[:, part.times])
    np.testing.assert_array_equal(part.bias, full.bias[:, part.times])
    none = ctrnn.simulate(params, y0, 120, settings, ctrnn.NO_TRAJECTORY)
    assert none.y.shape == (64, 0, 6)
    np.testing.assert_array_equal(none.final_y, full.final_y)
    # In-kernel statistics vs the recorded trajectory: only the float32 sigmoid differs.
    out = full.output[:, -51:]
    summary = part.summary
    np.testing.assert_allclose(summary.abs_diff_sum, np.abs(np.diff(out, axis=1)).sum(1), atol=1e-5)
    np.testing.assert_allclose(summary.out_min, out.min(1), atol=1e-6)
    np.testing.assert_allclose(summary.out_max, out.max(1), atol=1e-6)
    want = ctrnn.simulate_reference(params, y0, 120, settings, record).summary
    np.testing.assert_allclose(summary.abs_diff_sum, want.abs_diff_sum, atol=50 * _TOL_F32_HORIZON)


def test_batch_invariance_bit_for_bit():
    params, y0 = _paper_params(n_nets=1000, id_offset=10**6)
    settings = ctrnn.Settings(variant="adaptive", noise_variance=0.1, bias_limit=16.0)
    batch = ctrnn.simulate(params, y0, 150, settings)
    for k in (0, 1, 499, 999):
        alone = ctrnn.simulate(params.select([k]), y0[[k]], 150, settings)
        np.testing.assert_array_equal(alone.y[0], batch.y[k])
        np.testing.assert_array_equal(alone.bias[0], batch.bias[k])


@pytest.mark.parametrize("simulate", [ctrnn.simulate, ctrnn.simulate_reference])
def test_added_noise_has_the_given_variance(simulate):
    # W = 0, I = 0 and tau = dt make the Euler step y <- y + 1 * (-y) = 0, so every state
    # after t = 0 is one noise draw: mean 0 and variance noise_variance, each within 5
    # standard errors (SE 1/sqrt(N) and sqrt(2/N) in units of the variance).
    n_nets, n, n_steps, variance = 500, 6, 100, 0.05
    params = ctrnn.Params(
        np.zeros((n_nets, n, n)), np.full((n_nets, n), 0.1), np.zeros((n_nets, n))
    )
    settings = ctrnn.Settings(variant="plain", noise_variance=variance, noise_seed=9)
    draws = simulate(params, np.zeros((n_nets, n)), n_steps, settings).y[:, 1:].astype(float)
    size = draws.size
    assert abs(draws.mean()) < 5.0 * np.sqrt(variance / size)
    assert abs(draws.var() / variance - 1.0) < 5.0 * np.sqrt(2.0 / size)


def test_net_id_keys_the_noise():
    params, y0 = _paper_params(n_nets=2)
    settings = ctrnn.Settings(variant="plain", noise_variance=0.1)
    swapped = ctrnn.Params(params.weight, params.tau, params.bias, params.external_input, [1, 0])
    a = ctrnn.simulate(params, y0, 20, settings)
    b = ctrnn.simulate(swapped, y0, 20, settings)
    assert not np.array_equal(a.y, b.y)


def test_continued_run_equals_one_run():
    params, y0 = _paper_params()
    settings = ctrnn.Settings(variant="adaptive", noise_variance=0.05)
    whole = ctrnn.simulate(params, y0, 80, settings, ctrnn.NO_TRAJECTORY)
    first = ctrnn.simulate(params, y0, 30, settings, ctrnn.NO_TRAJECTORY)
    params2 = ctrnn.Params(params.weight, params.tau, first.final_bias, params.external_input)
    second = ctrnn.simulate(params2, first.final_y, 50, settings, ctrnn.NO_TRAJECTORY, step0=30)
    np.testing.assert_array_equal(second.final_y, whole.final_y)
    np.testing.assert_array_equal(second.final_bias, whole.final_bias)


# A kernel of the kind runner/ will write: load a network into registers, call the CTRNN
# step each iteration (where physics would follow), write the state back.
@ti.kernel
def _kernel_episode(
    fields: ti.template(),
    n_steps: ti.i32,
    dt: ti.f32,
    coef: ti.f32,
    bias_limit: ti.f32,
    noise_std: ti.f32,
    adapt: ti.i32,
    rule: ti.i32,
    seed: ti.u32,
):
    for i_e in range(fields.n_envs):
        y, bias, weight, rate, external_input = kernels.func_load_network(fields, i_e, dt)
        settings = kernels.StepSettings(
            coef=coef, bias_limit=bias_limit, noise_std=noise_std, adapt=adapt, rule=rule,
            seed=seed,
        )  # fmt: skip
        for t in range(n_steps):
            step = ti.cast(t, ti.u32)
            y, bias = kernels.func_step(
                y, bias, weight, rate, external_input, settings, fields.net_id[i_e], step
            )
        kernels.func_store_network(fields, i_e, y, bias)


@pytest.fixture(scope="module")
def fields():
    # One container for all cases: template kernels compile once per container instance.
    return ctrnn.CTRNNFields(32, 6)


@pytest.mark.parametrize("name", sorted(ctrnn.VARIANTS))
def test_func_step_from_a_foreign_kernel(name, fields):
    params, y0 = _paper_params(n_nets=32)
    settings = ctrnn.Settings(variant=name, noise_variance=0.05, adaptation_rule="relax")
    fields.load(params, y0, settings)
    _kernel_episode(fields, 100, *settings.kernel_args())
    want = ctrnn.simulate(params, y0, 100, settings, ctrnn.NO_TRAJECTORY)
    y, bias = fields.state()
    np.testing.assert_array_equal(y, want.final_y)
    np.testing.assert_array_equal(bias, want.final_bias)
    # The container's own kernel, in two chunks, gives the same bits.
    fields.load(params, y0, settings)
    fields.advance(40, settings)
    fields.advance(60, settings, step0=40)
    np.testing.assert_array_equal(fields.state()[0], want.final_y)


@ti.kernel
def _kernel_hand_step(out: ti.types.ndarray(dtype=ti.f32, ndim=1)):
    # The 2-neuron example of test_ctrnn_reference.py, on local values only.
    weight = ti.Matrix([[1.0, -2.0], [3.0, 0.5]])
    y = ti.Vector([0.0, 1.0])
    bias = ti.Vector([0.0, -1.0])
    rate = ti.Vector([0.1, 0.05])  # dt / tau with dt = 0.1, tau = (1, 2)
    external_input = ti.Vector([0.5, 0.0])
    settings = kernels.StepSettings(
        coef=0.1, bias_limit=0.0, noise_std=0.0, adapt=1, rule=kernels.RULE_LITERAL, seed=0
    )
    y, bias = kernels.func_step(y, bias, weight, rate, external_input, settings, 0, 0)
    for i in ti.static(range(2)):
        out[i] = y[i]
        out[2 + i] = bias[i]
    cc = kernels.func_center_crossing_bias(weight)
    out[4] = cc[0]
    out[5] = cc[1]


def test_func_step_on_local_values_by_hand():
    out = np.zeros(6, np.float32)
    _kernel_hand_step(out)
    np.testing.assert_allclose(out, [0.0, 1.0375, 0.0, -1.10375, 0.5, -1.75], atol=1e-6)


def test_empty_batch():
    params = ctrnn.Params(np.zeros((0, 3, 3)), np.ones((0, 3)), np.zeros((0, 3)))
    result = ctrnn.simulate(params, np.zeros((0, 3)), 5, ctrnn.Settings(), ctrnn.Record(every=2))
    assert result.y.shape == (0, 3, 3) and result.final_y.shape == (0, 3)
