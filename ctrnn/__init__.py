"""CTRNN central pattern generators of Santos & Campo (2012), Sect. 3-4: Eqs. 1-4 and noise.

Eq. 1 (forward Euler, step dt):
    y_i <- y_i + dt / tau_i * (-y_i + sum_j w_ji * sigma(y_j + theta_j) + I_i)
Eq. 2 (center-crossing biases):       theta_i = -sum_j w_ji / 2
Eq. 3 (adaptive biases, "literal"):   theta_i(t+1) = theta_i(t) - coef * y_i(t+1)
Eq. 4 is Eq. 3 with y(t+1) written out by the Euler step of Eq. 1 (and I = 0); the
"relax" rule theta <- theta - coef * (theta + y(t+1)) relaxes theta toward -y instead.
Fig. 2: Gaussian noise of variance ``noise_variance`` added to the node states each step.

Synapse convention (everywhere in this package and for its callers):
    ``weight[i_e, i_post, i_pre]`` is the weight of the connection from neuron ``i_pre`` to
    neuron ``i_post`` of network ``i_e``. The paper's w_ji (from j to i) is ``weight[i, j]``,
    so Eq. 1's sum is ``weight[i, :] @ sigma(y + theta)`` and Eq. 2 is
    ``theta_i = -weight[i, :].sum() / 2``. Outputs sigma(y + theta) lie in (0, 1).

Modules: ``settings`` (``Settings``, the ``VARIANTS`` registry), ``api`` (``Params``,
``Record``, ``Result``), ``reference`` (float64 NumPy), ``batched`` (``simulate``: batched
Taichi, float32), ``kernels`` (``ti.func``/``ti.kernel`` maths, incl. ``func_step`` for other
kernels), ``fields`` (``CTRNNFields`` container), ``noise`` (counter-based hash noise).
Importing this package never calls ``ti.init`` and does not import Taichi: its names load
their module on first use (``ctrnn.settings`` and ``ctrnn.reference`` are NumPy only, so
the config loader and ``cpg validate`` / ``cpg show`` stay free of Taichi).
"""

import importlib

# name -> the module that defines it, imported on first access (PEP 562).
_EXPORTS = {
    "FULL_TRAJECTORY": "ctrnn.api",
    "NO_TRAJECTORY": "ctrnn.api",
    "Params": "ctrnn.api",
    "Record": "ctrnn.api",
    "Result": "ctrnn.api",
    "Summary": "ctrnn.api",
    "sigmoid": "ctrnn.api",
    "CTRNNFields": "ctrnn.fields",
    "center_crossing_bias": "ctrnn.reference",
    "simulate_reference": "ctrnn.reference",
    "ADAPTATION_RULES": "ctrnn.settings",
    "VARIANTS": "ctrnn.settings",
    "Settings": "ctrnn.settings",
    "Variant": "ctrnn.settings",
    "get_variant": "ctrnn.settings",
    "simulate": "ctrnn.batched",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ctrnn' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # bound once: later uses skip this function
    return value
