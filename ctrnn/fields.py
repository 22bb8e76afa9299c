"""Taichi field container for a batch of CTRNNs, allocated once per run (Sect. 3-4, Sect. 6).

For kernels that step networks in place, e.g. the runner's episode kernel, which reads a
network into registers with ``ctrnn.kernels.func_load_network``, calls
``ctrnn.kernels.func_step`` each step and writes back with ``func_store_network``.
"""

import numpy as np
import taichi as ti

from ctrnn import kernels
from ctrnn.api import Params, check_state0
from ctrnn.reference import initial_bias
from ctrnn.settings import Settings


@ti.data_oriented
class CTRNNFields:
    """Parameters and state of ``n_envs`` CTRNNs of ``n_neurons`` neurons (struct of arrays).

    Parameters (set by ``load``, fixed during a run):

    Attributes:
        synapse_weight: [n_envs, n_neurons, n_neurons] f32, dimensionless,
            ``synapse_weight[i_e, i_post, i_pre]`` from ``i_pre`` to ``i_post`` (the paper's
            w_ji with j = pre, i = post).
        neuron_tau: [n_envs, n_neurons] f32, time constants, network time units.
        neuron_input: [n_envs, n_neurons] f32, external input I_i of Eq. 1.
        net_id: [n_envs] u32, global network id keying the noise hash.
        neuron_y: [n_envs, n_neurons] f32, state y_i (dynamic).
        neuron_bias: [n_envs, n_neurons] f32, bias theta_i (dynamic for "adaptive").
    """

    def __init__(self, n_envs: int, n_neurons: int):
        self.n_envs = n_envs
        self.n_neurons = n_neurons
        self.synapse_weight = ti.field(ti.f32, shape=(n_envs, n_neurons, n_neurons))
        self.neuron_tau = ti.field(ti.f32, shape=(n_envs, n_neurons))
        self.neuron_input = ti.field(ti.f32, shape=(n_envs, n_neurons))
        self.net_id = ti.field(ti.u32, shape=(n_envs,))
        self.neuron_y = ti.field(ti.f32, shape=(n_envs, n_neurons))
        self.neuron_bias = ti.field(ti.f32, shape=(n_envs, n_neurons))

    def load(self, params: Params, state0, settings: Settings) -> None:
        """Copy parameters and y(0) in; theta(0) per the variant (Eq. 2 in float64, rounded)."""
        if (params.n_nets, params.n_neurons) != (self.n_envs, self.n_neurons):
            raise ValueError(
                f"params are [{params.n_nets}, {params.n_neurons}], "
                f"fields are [{self.n_envs}, {self.n_neurons}]"
            )
        y0 = check_state0(params, state0)
        self.synapse_weight.from_numpy(params.weight.astype(np.float32))
        self.neuron_tau.from_numpy(params.tau.astype(np.float32))
        self.neuron_input.from_numpy(params.external_input.astype(np.float32))
        self.net_id.from_numpy(params.net_id)
        self.neuron_y.from_numpy(y0.astype(np.float32))
        self.neuron_bias.from_numpy(initial_bias(params, settings).astype(np.float32))

    def advance(self, n_steps: int, settings: Settings, step0: int = 0) -> None:
        """Run ``n_steps`` steps (absolute indices ``step0 ...``) in place."""
        kernels.kernel_advance(self, n_steps, step0, *settings.kernel_args())

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(y, bias), each [n_envs, n_neurons] float32 copies."""
        return self.neuron_y.to_numpy(), self.neuron_bias.to_numpy()
