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
``Record``, ``Result``), ``reference`` (float64 NumPy), ``simulate`` (batched Taichi,
float32), ``kernels`` (``ti.func``/``ti.kernel`` maths, incl. ``func_step`` for other
kernels), ``fields`` (``CTRNNFields`` container), ``noise`` (counter-based hash noise).
Importing this package never calls ``ti.init``.
"""

from ctrnn.api import FULL_TRAJECTORY, NO_TRAJECTORY, Params, Record, Result, Summary, sigmoid
from ctrnn.fields import CTRNNFields
from ctrnn.reference import center_crossing_bias, simulate_reference
from ctrnn.settings import ADAPTATION_RULES, VARIANTS, Settings, Variant, get_variant
from ctrnn.simulate import simulate

__all__ = [
    "ADAPTATION_RULES",
    "CTRNNFields",
    "FULL_TRAJECTORY",
    "NO_TRAJECTORY",
    "Params",
    "Record",
    "Result",
    "Settings",
    "Summary",
    "VARIANTS",
    "Variant",
    "center_crossing_bias",
    "get_variant",
    "sigmoid",
    "simulate",
    "simulate_reference",
]
