"""The Mann-Whitney U test (``runner.measure.stats``) against references that do not use it:
U by counting pairs, exact p by enumerating every split, the tie-corrected normal
approximation by hand, and SciPy's p for the method chosen."""

import itertools
import math

import numpy as np
import pytest
from scipy import stats as sp_stats

from runner.measure import stats


def _pair_count_u(x, y) -> float:
    """U of x: pairs with x_i > y_j, plus half the ties."""
    xa, ya = np.asarray(x, float)[:, None], np.asarray(y, float)[None, :]
    return float((xa > ya).sum() + 0.5 * (xa == ya).sum())


def _enumerated_p(x, y) -> float:
    """Two-sided exact p by enumerating every split of the pooled sample."""
    pooled = np.concatenate([x, y])
    u_obs = _pair_count_u(x, y)
    us = []
    for idx in itertools.combinations(range(len(pooled)), len(x)):
        mask = np.zeros(len(pooled), bool)
        mask[list(idx)] = True
        us.append(_pair_count_u(pooled[mask], pooled[~mask]))
    us = np.array(us)
    return min(1.0, 2 * min((us <= u_obs).mean(), (us >= u_obs).mean()))


def _scipy_p(x, y, method="auto") -> float:
    return float(sp_stats.mannwhitneyu(x, y, alternative="two-sided", method=method).pvalue)


def test_exact_matches_enumeration_and_scipy():
    rng = np.random.default_rng(4)
    for _ in range(3):
        x, y = rng.normal(0, 1, 5), rng.normal(0.8, 1, 6)
        res = stats.mann_whitney_u(x, y)
        assert (res["method"], res["n_x"], res["n_y"]) == ("exact", 5, 6)
        assert res["u"] == _pair_count_u(x, y)
        assert math.isclose(res["p"], _enumerated_p(x, y), rel_tol=1e-12)
        assert res["p"] == _scipy_p(x, y)
    assert stats.mann_whitney_u([1, 2, 3], [4, 5, 6])["p"] == pytest.approx(0.1)


def test_ties_use_the_tie_corrected_normal_approximation():
    x = [1.0, 2.0, 2.0, 3.0, 4.0, 4.0, 4.0] * 4
    y = [2.0, 3.0, 3.0, 5.0, 6.0, 6.0, 7.0] * 4
    res, other = stats.mann_whitney_u(x, y), stats.mann_whitney_u(y, x)
    assert res["method"] == other["method"] == "asymptotic"
    assert res["u"] == _pair_count_u(x, y) == 192.0 and res["u"] + other["u"] == 28 * 28
    # z = (|U - n_x n_y / 2| - 1/2) / sigma, sigma^2 = n_x n_y / 12 (n + 1 - sum(t^3 - t) /
    # (n (n - 1))) with tie groups t = 4, 12, 12, 12, 4, 8, 4 (hand-computed: 60.0024).
    hand = math.erfc((392 - 192 - 0.5) / 60.0024 / math.sqrt(2))
    assert res["p"] == pytest.approx(hand, rel=1e-5) and other["p"] == pytest.approx(hand, rel=1e-5)
    assert res["p"] == _scipy_p(x, y)
    # Ties in a small sample: still the normal approximation (the exact one assumes none).
    small = stats.mann_whitney_u([1.0, 2.0, 2.0], [2.0, 3.0, 4.0])
    assert small["method"] == "asymptotic" and small["p"] == _scipy_p(
        [1.0, 2.0, 2.0], [2.0, 3.0, 4.0]
    )
    assert stats.mann_whitney_u([1.0, 1.0], [1.0, 1.0])["p"] == 1.0


@pytest.mark.parametrize(
    "n_x, n_y, method", [(8, 20, "exact"), (20, 8, "exact"), (10, 10, "exact"),
                         (20, 20, "exact"), (21, 5, "asymptotic"), (30, 30, "asymptotic")]
)  # fmt: skip
def test_exact_up_to_20_per_sample(n_x, n_y, method):
    rng = np.random.default_rng(n_x * 100 + n_y)
    x, y = rng.normal(0, 1, n_x), rng.normal(1, 1, n_y)
    res = stats.mann_whitney_u(x, y)
    assert res["method"] == method and res["p"] == _scipy_p(x, y, method)


def test_ten_against_ten_keeps_the_published_exact_p():
    """docs/walkers/table2_walkable_r10.md: U = 0 of 10 against 10 runs, p = 1.08e-05 (the
    exact distribution; SciPy's auto method would give the normal approximation's 1.8e-4)."""
    res = stats.mann_whitney_u(np.arange(10.0), np.arange(10.0) + 100)
    assert res["method"] == "exact" and res["u"] == 0.0
    assert f"{res['p']:.3g}" == "1.08e-05"
    assert 2 / math.comb(20, 10) == pytest.approx(res["p"], rel=1e-12)
