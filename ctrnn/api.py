"""Inputs and outputs shared by the Taichi ``simulate`` and the NumPy ``simulate_reference``.

Shapes: ``n_nets`` networks of ``n_neurons`` neurons each; index order ``[i_e, ...]``.
Synapses: ``weight[i_e, i_post, i_pre]`` (the paper's w_ji is ``weight[i, j]``).
State index ``t`` counts Euler steps: ``t = 0`` is the initial state, ``t = n_steps`` the last.
"""

from dataclasses import dataclass

import numpy as np


def sigmoid(x: np.ndarray) -> np.ndarray:
    """Logistic sigma(x) = 1 / (1 + exp(-x)), float64, without overflow warnings."""
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64)))


@dataclass(frozen=True, eq=False)
class Params:
    """Per-network CTRNN parameters (the genome, decoded).

    Attributes:
        weight: [n_nets, n_neurons, n_neurons] float64, ``weight[i_e, i_post, i_pre]``,
            dimensionless (the paper's w_ji = ``weight[i, j]``, +-16 in Sect. 6).
        tau: [n_nets, n_neurons] float64, time constants tau_i, network time units
            ([0.5, 5] in Sect. 6); must be > 0.
        bias: [n_nets, n_neurons] float64, biases theta_i: fixed ("plain") or initial
            ("adaptive"); ignored by "center_crossing", which uses Eq. 2.
        external_input: [n_nets, n_neurons] float64, constant external input I_i of Eq. 1;
            zeros if not given.
        net_id: [n_nets] uint32, global network ids keying the noise hash, so network k draws
            the same noise alone or in any batch; ``arange(n_nets)`` if not given.
    """

    weight: np.ndarray
    tau: np.ndarray
    bias: np.ndarray
    external_input: np.ndarray | None = None
    net_id: np.ndarray | None = None

    def __post_init__(self):
        weight = np.asarray(self.weight, dtype=np.float64)
        if weight.ndim != 3 or weight.shape[1] != weight.shape[2]:
            raise ValueError(f"weight must be [n_nets, n, n], got shape {weight.shape}")
        n_nets, n = weight.shape[:2]
        fields = {"weight": weight}
        for name in ("tau", "bias", "external_input"):
            value = getattr(self, name)
            value = np.zeros((n_nets, n)) if value is None else value
            value = np.asarray(value, dtype=np.float64)
            if value.shape != (n_nets, n):
                raise ValueError(f"{name} must have shape {(n_nets, n)}, got {value.shape}")
            fields[name] = value
        if not np.all(fields["tau"] > 0):
            raise ValueError("tau must be > 0")
        net_id = np.arange(n_nets) if self.net_id is None else np.asarray(self.net_id)
        if net_id.shape != (n_nets,):
            raise ValueError(f"net_id must have shape {(n_nets,)}, got {net_id.shape}")
        if np.any(net_id < 0) or np.any(net_id > 0xFFFFFFFF):
            raise ValueError("net_id must lie in [0, 2**32)")
        fields["net_id"] = net_id.astype(np.uint32)
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    @property
    def n_nets(self) -> int:
        return self.weight.shape[0]

    @property
    def n_neurons(self) -> int:
        return self.weight.shape[1]

    def select(self, index) -> "Params":
        """The sub-batch ``index`` (slice, int array), keeping each network's ``net_id``."""
        index = np.atleast_1d(np.arange(self.n_nets)[index])
        return Params(
            self.weight[index],
            self.tau[index],
            self.bias[index],
            self.external_input[index],
            self.net_id[index],
        )


@dataclass(frozen=True)
class Record:
    """What ``simulate`` keeps besides the final state.

    Recorded states are ``t = start, start + every, ...`` up to ``n_steps``, with
    ``start = 0`` if ``window`` is None, else ``n_steps - window + 1`` (the last ``window``
    states, clamped at 0). ``window = 0`` records no trajectory at all.

    With ``summary_window = S``, per-neuron statistics of the output
    o = sigma(y + theta) over the trailing states ``t = n_steps - S .. n_steps`` are computed
    in-kernel: the summed |o(t) - o(t-1)| over those S differences, and min/max of o.
    This is what an oscillation census needs without storing trajectories.
    """

    every: int = 1
    window: int | None = None
    summary_window: int | None = None

    def __post_init__(self):
        if self.every < 1:
            raise ValueError(f"Record.every must be >= 1, got {self.every}")
        if self.window is not None and self.window < 0:
            raise ValueError(f"Record.window must be >= 0 or None, got {self.window}")
        if self.summary_window is not None and self.summary_window < 1:
            raise ValueError(
                f"Record.summary_window must be >= 1 or None, got {self.summary_window}"
            )

    def start(self, n_steps: int) -> int:
        """First recorded state index (``n_steps + 1`` when nothing is recorded)."""
        if self.window is None:
            return 0
        if self.window == 0:
            return n_steps + 1
        return max(0, n_steps - self.window + 1)

    def times(self, n_steps: int) -> np.ndarray:
        """[n_rec] int64 state indices that are recorded."""
        return np.arange(self.start(n_steps), n_steps + 1, self.every, dtype=np.int64)

    def summary_start(self, n_steps: int) -> int:
        """First state index of the summary window (``n_steps + 1`` when there is none)."""
        if self.summary_window is None:
            return n_steps + 1
        if self.summary_window > n_steps:
            raise ValueError(
                f"Record.summary_window ({self.summary_window}) exceeds n_steps ({n_steps})"
            )
        return n_steps - self.summary_window


FULL_TRAJECTORY = Record()
"""Keep every state t = 0 .. n_steps (the default)."""
NO_TRAJECTORY = Record(window=0)
"""Keep only the final state."""


@dataclass(frozen=True, eq=False)
class Summary:
    """Output statistics over the trailing ``window`` steps (``Record.summary_window``).

    Attributes:
        window: S, number of differences summed.
        abs_diff_sum: [n_nets, n_neurons] float64, sum over the S last steps of
            |o(t) - o(t-1)|, o = sigma(y + theta) (dimensionless; 0 at a fixed point).
        out_min: [n_nets, n_neurons] float64, min of o over the S + 1 last states.
        out_max: [n_nets, n_neurons] float64, max of o over the S + 1 last states.
    """

    window: int
    abs_diff_sum: np.ndarray
    out_min: np.ndarray
    out_max: np.ndarray


@dataclass(frozen=True, eq=False)
class Result:
    """Trajectories and final state of a batch of networks.

    Attributes:
        times: [n_rec] int64, recorded state indices t (time = t * dt).
        y: [n_nets, n_rec, n_neurons], states y_i(t) (float32 from Taichi, float64 from
            the reference).
        bias: [n_nets, n_rec, n_neurons], biases theta_i(t), same dtype.
        final_y: [n_nets, n_neurons], y(n_steps).
        final_bias: [n_nets, n_neurons], theta(n_steps).
        summary: ``Summary`` if ``Record.summary_window`` was set, else None.
    """

    times: np.ndarray
    y: np.ndarray
    bias: np.ndarray
    final_y: np.ndarray
    final_bias: np.ndarray
    summary: Summary | None = None

    @property
    def output(self) -> np.ndarray:
        """[n_nets, n_rec, n_neurons] float64, neuron outputs sigma(y + theta) in (0, 1)."""
        return sigmoid(self.y.astype(np.float64) + self.bias)


def check_state0(params: Params, y0) -> np.ndarray:
    """Validate initial states against ``params``: [n_nets, n_neurons] float64."""
    y0 = np.asarray(y0, dtype=np.float64)
    if y0.shape != (params.n_nets, params.n_neurons):
        raise ValueError(
            f"state0 must have shape {(params.n_nets, params.n_neurons)}, got {y0.shape}"
        )
    return y0
