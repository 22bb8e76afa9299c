"""Two-sided Mann-Whitney U test, for comparing strategies (Table 2) and controllers.

A thin wrapper over ``scipy.stats.mannwhitneyu`` that returns the fields the reports
write (U of x, the sample sizes, p and the method used). The method follows SciPy's
documented ``method="auto"`` rule, stated here so that the report can name it:

- ``"exact"`` when there are no ties and either sample has at most 8 values: the exact
  null distribution of U, p = 2 min(P(U <= u), P(U >= u)), capped at 1;
- ``"asymptotic"`` otherwise: the normal approximation with the tie correction of the
  variance and the continuity correction (``use_continuity=True``).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import mannwhitneyu

# SciPy's "auto" takes the exact distribution up to this size of the smaller sample.
EXACT_MAX_N = 8


def choose_method(x: np.ndarray, y: np.ndarray) -> str:
    """SciPy's ``method="auto"`` rule: ``"exact"`` or ``"asymptotic"``."""
    pooled = np.concatenate([x, y])
    has_ties = len(np.unique(pooled)) < len(pooled)
    small = min(len(x), len(y)) <= EXACT_MAX_N
    return "exact" if small and not has_ties else "asymptotic"


def mann_whitney_u(x, y, method: str = "auto") -> dict:
    """Two-sided Mann-Whitney U test of samples ``x`` and ``y``.

    Args:
        method: ``"auto"`` (SciPy's rule, ``choose_method``), ``"exact"`` or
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
