"""The float64 NumPy reference against hand-worked steps and the printed equations."""

import numpy as np
import pytest

import ctrnn
from ctrnn import noise, reference

_TOL_F64 = 1e-12  # float64 rounding of a handful of operations

# A 2-neuron network worked by hand below; weight[i_post, i_pre], i.e. w_ji = weight[i, j].
_W = np.array([[[1.0, -2.0], [3.0, 0.5]]])
_TAU = np.array([[1.0, 2.0]])
_BIAS = np.array([[0.0, -1.0]])
_INPUT = np.array([[0.5, 0.0]])
_Y0 = np.array([[0.0, 1.0]])


def _hand_params(bias=_BIAS):
    return ctrnn.Params(_W, _TAU, bias, _INPUT)


def _one_step(settings, bias=_BIAS):
    result = ctrnn.simulate_reference(_hand_params(bias), _Y0, 1, settings)
    return result.final_y[0], result.final_bias[0]


# y + theta = (0, 0), so sigma = (0.5, 0.5) and the synaptic sums are
#   neuron 0: 1 * 0.5 - 2 * 0.5 = -0.5,   neuron 1: 3 * 0.5 + 0.5 * 0.5 = 1.75
# (the transposed convention would give 2.0 and -0.75). Euler with dt = 0.1:
#   y0 <- 0 + 0.1 / 1 * (-0 - 0.5 + 0.5)   = 0
#   y1 <- 1 + 0.1 / 2 * (-1 + 1.75 + 0)    = 1.0375
_Y1_HAND = np.array([0.0, 1.0375])


def test_plain_step_by_hand():
    y, bias = _one_step(ctrnn.Settings(variant="plain"))
    np.testing.assert_allclose(y, _Y1_HAND, rtol=0, atol=_TOL_F64)
    np.testing.assert_array_equal(bias, _BIAS[0])


def test_literal_adaptation_by_hand():
    # Eq. 3: theta <- theta - coef * y(t+1) = (0 - 0.1 * 0, -1 - 0.1 * 1.0375)
    y, bias = _one_step(ctrnn.Settings(variant="adaptive", coef=0.1))
    np.testing.assert_allclose(y, _Y1_HAND, rtol=0, atol=_TOL_F64)
    np.testing.assert_allclose(bias, [0.0, -1.10375], rtol=0, atol=_TOL_F64)


def test_relax_adaptation_by_hand():
    # theta <- theta - coef * (theta + y(t+1)) = (0, -1 - 0.1 * (-1 + 1.0375))
    settings = ctrnn.Settings(variant="adaptive", adaptation_rule="relax", coef=0.1)
    y, bias = _one_step(settings)
    np.testing.assert_allclose(y, _Y1_HAND, rtol=0, atol=_TOL_F64)
    np.testing.assert_allclose(bias, [0.0, -1.00375], rtol=0, atol=_TOL_F64)


def test_bias_clipping_by_hand():
    clipped = ctrnn.Settings(variant="adaptive", coef=0.1, bias_limit=1.05)
    _, bias = _one_step(clipped)
    np.testing.assert_allclose(bias, [0.0, -1.05], rtol=0, atol=_TOL_F64)
    for no_clip in (None, 0.0):
        _, bias = _one_step(ctrnn.Settings(variant="adaptive", coef=0.1, bias_limit=no_clip))
        np.testing.assert_allclose(bias, [0.0, -1.10375], rtol=0, atol=_TOL_F64)


def test_clipping_only_touches_adaptive_biases():
    # Fixed biases are the caller's (or Eq. 2's): bias_limit does not apply to them.
    big = np.array([[20.0, -30.0]])
    _, bias = _one_step(ctrnn.Settings(variant="plain", bias_limit=1.0), bias=big)
    np.testing.assert_array_equal(bias, big[0])


def test_center_crossing_on_known_matrix():
    # Eq. 2: theta_i = -sum_j w_ji / 2 over the row of weight[i, :].
    weight = np.array([[1.0, 2.0, 3.0], [-4.0, 0.0, 1.0], [16.0, 16.0, -16.0]])
    np.testing.assert_allclose(ctrnn.center_crossing_bias(weight), [-3.0, 1.5, -8.0])
    # The paper's example (Sect. 4): six incoming weights of 1 give theta = -3.
    assert ctrnn.center_crossing_bias(np.ones((6, 6)))[0] == -3.0


def test_center_crossing_variant_ignores_given_biases():
    y, bias = _one_step(ctrnn.Settings(variant="center_crossing"), bias=np.array([[9.0, 9.0]]))
    np.testing.assert_allclose(bias, [0.5, -1.75], rtol=0, atol=_TOL_F64)
    # Same as "plain" started from the Eq. 2 biases.
    y_plain, _ = _one_step(ctrnn.Settings(variant="plain"), bias=np.array([[0.5, -1.75]]))
    np.testing.assert_array_equal(y, y_plain)


def _random_params(rng, n_nets=20, n=5, with_input=False):
    external_input = rng.normal(size=(n_nets, n)) if with_input else None
    return ctrnn.Params(
        rng.uniform(-16, 16, (n_nets, n, n)),
        rng.uniform(0.5, 5, (n_nets, n)),
        rng.uniform(-16, 16, (n_nets, n)),
        external_input,
    )


def test_literal_rule_is_eq4_expanded():
    # Eq. 4: theta(t+1) = theta(t) - coef * [dt / tau * (-y + sum_j w_ji sigma(y_j + theta_j))
    # + y], i.e. Eq. 3 with y(t+1) written out by the Euler step (I = 0, no noise).
    rng = np.random.default_rng(4)
    params = _random_params(rng)
    settings = ctrnn.Settings(variant="adaptive", coef=0.05)
    result = ctrnn.simulate_reference(params, rng.uniform(-2, 2, (20, 5)), 30, settings)
    for t in range(30):
        y, theta = result.y[:, t], result.bias[:, t]
        synaptic = np.einsum("eij,ej->ei", params.weight, ctrnn.sigmoid(y + theta))
        eq4 = theta - settings.coef * (settings.dt / params.tau * (-y + synaptic) + y)
        np.testing.assert_allclose(result.bias[:, t + 1], eq4, rtol=1e-12, atol=1e-12)


def test_noise_is_added_before_adaptation():
    # The adapted bias sees the noisy y(t+1): theta(1) = theta(0) - coef * (y_euler + std * z).
    settings = ctrnn.Settings(variant="adaptive", coef=0.1, noise_variance=0.04, noise_seed=7)
    y, bias = _one_step(settings)
    z = noise.node_noise(7, np.array([0], np.uint32), 0, 2)[0]
    np.testing.assert_allclose(y, _Y1_HAND + 0.2 * z, rtol=0, atol=_TOL_F64)
    np.testing.assert_allclose(bias, _BIAS[0] - 0.1 * y, rtol=0, atol=_TOL_F64)


def test_summary_matches_full_trajectory():
    rng = np.random.default_rng(5)
    params = _random_params(rng, with_input=True)
    y0 = rng.uniform(-1, 1, (20, 5))
    settings = ctrnn.Settings(variant="adaptive", noise_variance=0.05)
    full = ctrnn.simulate_reference(params, y0, 60, settings)
    record = ctrnn.Record(window=10, every=3, summary_window=25)
    part = ctrnn.simulate_reference(params, y0, 60, settings, record)
    np.testing.assert_array_equal(part.y, full.y[:, part.times])
    out = full.output[:, -26:]
    np.testing.assert_allclose(part.summary.abs_diff_sum, np.abs(np.diff(out, axis=1)).sum(1))
    np.testing.assert_array_equal(part.summary.out_min, out.min(1))
    np.testing.assert_array_equal(part.summary.out_max, out.max(1))


def test_continued_run_equals_one_run():
    # Continue with the final biases as the new initial ones and step0 = steps done.
    rng = np.random.default_rng(6)
    params = _random_params(rng)
    y0 = rng.uniform(-1, 1, (20, 5))
    settings = ctrnn.Settings(variant="adaptive", noise_variance=0.1)
    whole = ctrnn.simulate_reference(params, y0, 40, settings)
    first = ctrnn.simulate_reference(params, y0, 25, settings)
    params2 = ctrnn.Params(params.weight, params.tau, first.final_bias)
    second = ctrnn.simulate_reference(params2, first.final_y, 15, settings, step0=25)
    np.testing.assert_array_equal(second.final_y, whole.final_y)
    np.testing.assert_array_equal(second.final_bias, whole.final_bias)


@pytest.mark.parametrize("name", sorted(ctrnn.VARIANTS))
def test_every_variant_takes_the_same_settings(name):
    settings = ctrnn.Settings(
        variant=name, adaptation_rule="relax", coef=0.02, bias_limit=16, noise_variance=0.01
    )
    rng = np.random.default_rng(7)
    result = ctrnn.simulate_reference(_random_params(rng), rng.normal(size=(20, 5)), 5, settings)
    assert result.y.shape == (20, 6, 5) and np.all(np.isfinite(result.y))
    assert np.all(np.isfinite(reference.initial_bias(_random_params(rng), settings)))
