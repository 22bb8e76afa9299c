"""Settings, the variant registry and Record bookkeeping (no Taichi needed)."""

import numpy as np
import pytest

import ctrnn
from ctrnn.settings import RULE_CODES


def test_registry_names_the_three_strategies():
    assert set(ctrnn.VARIANTS) == {"plain", "center_crossing", "adaptive"}
    assert all(ctrnn.get_variant(name).name == name for name in ctrnn.VARIANTS)


def test_unknown_variant_lists_valid_ones():
    message = (
        "unknown CTRNN variant 'adaptve'; valid variants: 'adaptive', 'center_crossing', 'plain'"
    )
    with pytest.raises(ValueError) as err:
        ctrnn.get_variant("adaptve")
    assert str(err.value) == message
    with pytest.raises(ValueError) as err:
        ctrnn.Settings(variant="adaptve")
    assert str(err.value) == message


def test_unknown_rule_lists_valid_ones():
    with pytest.raises(ValueError) as err:
        ctrnn.Settings(adaptation_rule="eq4")
    assert str(err.value) == "unknown adaptation rule 'eq4'; valid rules: 'literal', 'relax'"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, "dt must be a positive finite number, got 0.0"),
        ({"noise_variance": -1.0}, "noise_variance must be finite and >= 0, got -1.0"),
        ({"bias_limit": -2.0}, "bias_limit must be >= 0 or None, got -2.0"),
        ({"coef": float("nan")}, "coef must be finite, got nan"),
    ],
)
def test_bad_settings_raise_exact_messages(kwargs, message):
    with pytest.raises(ValueError) as err:
        ctrnn.Settings(**kwargs)
    assert str(err.value) == message


def test_defaults_and_kernel_args():
    settings = ctrnn.Settings()
    assert (settings.dt, settings.coef, settings.variant) == (0.1, 0.01, "plain")
    assert not ctrnn.Settings(bias_limit=0.0).clips and not settings.clips
    adaptive = ctrnn.Settings(
        variant="adaptive", adaptation_rule="relax", bias_limit=16, noise_seed=-1
    )
    dt, coef, limit, std, adapt, rule, seed = adaptive.kernel_args()
    assert (limit, adapt, rule, seed) == (16.0, 1, RULE_CODES["relax"], 2**32 - 1)
    assert ctrnn.Settings(noise_variance=0.05).noise_std == pytest.approx(0.05**0.5)


def test_record_times():
    assert list(ctrnn.Record().times(3)) == [0, 1, 2, 3]
    assert list(ctrnn.Record(every=2).times(5)) == [0, 2, 4]
    assert list(ctrnn.Record(window=3).times(10)) == [8, 9, 10]
    assert list(ctrnn.Record(window=4, every=2).times(10)) == [7, 9]
    assert list(ctrnn.Record(window=50).times(10)) == list(range(11))
    assert ctrnn.NO_TRAJECTORY.times(10).size == 0
    assert ctrnn.Record(summary_window=4).summary_start(10) == 6
    with pytest.raises(ValueError, match="exceeds n_steps"):
        ctrnn.Record(summary_window=11).summary_start(10)


def test_params_defaults_and_shape_errors():
    params = ctrnn.Params(np.zeros((3, 2, 2)), np.ones((3, 2)), np.zeros((3, 2)))
    assert params.net_id.dtype == np.uint32 and list(params.net_id) == [0, 1, 2]
    assert np.all(params.external_input == 0)
    assert list(params.select([2]).net_id) == [2]
    with pytest.raises(ValueError, match=r"tau must have shape \(3, 2\)"):
        ctrnn.Params(np.zeros((3, 2, 2)), np.ones((3, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="tau must be > 0"):
        ctrnn.Params(np.zeros((3, 2, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
