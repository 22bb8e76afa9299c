"""Two-sided Mann-Whitney U test in NumPy (no SciPy), for comparing strategies (Table 2).

U of sample x is the number of pairs (x_i, y_j) with x_i > y_j plus half the ties,
computed from mid-ranks of the pooled sample: U_x = R_x - n_x (n_x + 1) / 2.

- ``method="exact"`` (used automatically when there are no ties and n_x, n_y <= 20): the
  null distribution of U by the Mann-Whitney recursion on counts, p = 2 min(P(U <= u),
  P(U >= u)), capped at 1.
- ``method="normal"``: z = (|U - n_x n_y / 2| - 1/2) / sigma with the tie-corrected
  sigma^2 = n_x n_y / 12 ((n + 1) - sum(t^3 - t) / (n (n - 1))), p = erfc(|z| / sqrt 2).
"""

from __future__ import annotations

import math

import numpy as np

EXACT_MAX_N = 20


def midranks(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mid-ranks 1..n of ``values``, sizes of the tie groups)."""
    values = np.asarray(values, dtype=np.float64)
    order = np.argsort(values, kind="stable")
    sorted_v = values[order]
    ranks = np.empty(len(values))
    _, start, counts = np.unique(sorted_v, return_index=True, return_counts=True)
    for s, c in zip(start, counts, strict=True):
        ranks[order[s : s + c]] = s + (c + 1) / 2.0
    return ranks, counts


def _exact_cdf(n_x: int, n_y: int) -> np.ndarray:
    """P(U <= u) for u = 0 .. n_x n_y under the null (no ties)."""
    # counts[m][k] = number of arrangements of m x's and k y's; built over m + k items.
    # freq(n_x, n_y, u) = freq(n_x - 1, n_y, u - n_y) + freq(n_x, n_y - 1, u).
    table = {}

    def freq(a: int, b: int) -> np.ndarray:
        if (a, b) in table:
            return table[(a, b)]
        if a == 0 or b == 0:
            out = np.zeros(a * b + 1)
            out[0] = 1.0
        else:
            out = np.zeros(a * b + 1)
            f1 = freq(a - 1, b)
            out[b : b + len(f1)] += f1
            f2 = freq(a, b - 1)
            out[: len(f2)] += f2
        table[(a, b)] = out
        return out

    f = freq(n_x, n_y)
    return np.cumsum(f) / f.sum()


def mann_whitney_u(x, y, method: str = "auto") -> dict:
    """Two-sided Mann-Whitney U test of samples ``x`` and ``y``.

    Returns:
        {"u": U of x, "n_x", "n_y", "z" (normal method, else None), "p", "method"}.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    n_x, n_y = len(x), len(y)
    if n_x == 0 or n_y == 0:
        raise ValueError("both samples must be non-empty")
    ranks, ties = midranks(np.concatenate([x, y]))
    u = float(ranks[:n_x].sum() - n_x * (n_x + 1) / 2.0)
    has_ties = bool((ties > 1).any())
    if method == "auto":
        small = n_x <= EXACT_MAX_N and n_y <= EXACT_MAX_N
        method = "exact" if small and not has_ties else "normal"
    if method == "exact":
        if has_ties:
            raise ValueError("the exact method needs samples without ties")
        cdf = _exact_cdf(n_x, n_y)
        k = int(round(u))
        lower = cdf[k]
        upper = 1.0 - (cdf[k - 1] if k > 0 else 0.0)
        p = min(1.0, 2.0 * min(lower, upper))
        return {"u": u, "n_x": n_x, "n_y": n_y, "z": None, "p": p, "method": "exact"}
    n = n_x + n_y
    tie_term = float((ties**3 - ties).sum()) / (n * (n - 1)) if n > 1 else 0.0
    var = n_x * n_y / 12.0 * ((n + 1) - tie_term)
    if var <= 0:  # every value equal: no evidence either way
        return {"u": u, "n_x": n_x, "n_y": n_y, "z": 0.0, "p": 1.0, "method": "normal"}
    diff = abs(u - n_x * n_y / 2.0)
    z = max(diff - 0.5, 0.0) / math.sqrt(var)
    p = min(1.0, math.erfc(z / math.sqrt(2.0)))
    z = math.copysign(z, u - n_x * n_y / 2.0)
    return {"u": u, "n_x": n_x, "n_y": n_y, "z": z, "p": p, "method": "normal"}
