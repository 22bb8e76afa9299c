"""Two-sided Mann-Whitney U test, for comparing strategies (Table 2) and controllers.

A thin wrapper over ``scipy.stats.mannwhitneyu`` that returns the fields the reports
write (U of x, the sample sizes, p and the method used). The method (``choose_method``):

- ``"exact"`` when there are no ties and both samples have at most 20 values: the exact
  null distribution of U (SciPy computes it), p = 2 min(P(U <= u), P(U >= u)), capped at 1;
- ``"asymptotic"`` otherwise: the normal approximation with the tie correction of the
  variance and the continuity correction (``use_continuity=True``).

SciPy's own ``method="auto"`` stops the exact distribution at 8 values, for speed on large
samples; our samples are runs (5 to 50), where the exact p costs milliseconds and is the
more accurate one in the tail (10 against 10 runs with U = 0: exact 1.1e-5, normal 1.8e-4),
so the project's Table 2 tables keep the exact p they were published with up to 20 runs.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import mannwhitneyu

# The exact distribution up to this many values in each sample (without ties).
EXACT_MAX_N = 20


def choose_method(x: np.ndarray, y: np.ndarray) -> str:
    """``"exact"`` (no ties, both samples of at most ``EXACT_MAX_N``) or ``"asymptotic"``."""
    pooled = np.concatenate([x, y])
    has_ties = len(np.unique(pooled)) < len(pooled)
    small = max(len(x), len(y)) <= EXACT_MAX_N
    return "exact" if small and not has_ties else "asymptotic"


def mann_whitney_u(x, y, method: str = "auto") -> dict:
    """Two-sided Mann-Whitney U test of samples ``x`` and ``y``.

    Args:
        method: ``"auto"`` (``choose_method``), ``"exact"`` or
            ``"asymptotic"``.

    Returns:
        {"u": U of x (pairs x_i > y_j plus half the ties), "n_x", "n_y", "p", "method"}.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if len(x) == 0 or len(y) == 0:
        raise ValueError("both samples must be non-empty")
    if method == "auto":
        method = choose_method(x, y)
    res = mannwhitneyu(x, y, alternative="two-sided", method=method)
    return {
        "u": float(res.statistic),
        "n_x": len(x),
        "n_y": len(y),
        "p": float(res.pvalue),
        "method": method,
    }
