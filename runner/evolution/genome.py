"""Genomes of the three strategies and their decoding into CTRNN parameters (Sect. 6, 7.1).

A genome is a float64 vector of genes in [-1, 1], mapped linearly (Sect. 6):
weights and biases to +-16 (``ctrnn.weight_range`` / ``bias_range``), time constants
to [0.5, 5] (``ctrnn.tau_range``). Gene layout, for n neurons:

- genes[0 : n*n]: ``weight[i_post, i_pre]`` row-major (the paper's w_ji = weight[i, j]);
- ``random`` only, genes[n*n : n*n + n]: the biases theta_i;
- last n genes: the time constants tau_i.

So ``random`` has n^2 + 2n genes (48 for the simple biped, 99 for the complete one);
``center_crossing`` and ``adaptive`` n^2 + n (42 / 90). With ``[sensors]``
(``runner.config.schema_sensors``) the sensor genes follow: one weight per wired (sensor,
neuron), then an evolved coef gain; the strategy's genes and their decoding are unchanged
(``genome_length``, ``split``).

Biases per strategy (``STRATEGIES``):

- ``random``: the encoded biases, fixed (a conventional CTRNN, ``ctrnn`` variant "plain");
- ``center_crossing``: Eq. 2 from the decoded weights, fixed;
- ``adaptive``: initial biases uniform in +-bias_range, adapted at run time by Eq. 4
  (``ctrnn`` variant "adaptive"). The initial biases are not genes (the paper: "not a
  Lamarckian combination"); they are a pure function of (run seed, genome bits), so an
  individual keeps its initial biases wherever and whenever it is evaluated: the elite
  copy scores the same every generation and a batch or a resume cannot change them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import ctrnn


@dataclass(frozen=True)
class Strategy:
    """One genome strategy of Table 2: everything that differs between strategies is
    here (``bias``: how a genome's biases are made, ``adapts``: whether they adapt at
    run time, Eq. 4), so no caller compares strategy names."""

    name: str
    ctrnn_variant: str  # "plain" | "center_crossing" | "adaptive" (ctrnn.VARIANTS)
    description: str
    bias: str  # "encoded" (genes) | "center_crossing" (Eq. 2) | "random_initial" (see decode)

    @property
    def adapts(self) -> bool:
        """Whether the network's biases adapt during an episode (Eq. 4)."""
        return self.ctrnn_variant == "adaptive"

    def n_genes(self, n_neurons: int) -> int:
        """Genome length: n^2 weights, n biases (random only), n time constants."""
        return n_neurons * n_neurons + (n_neurons if self.bias == "encoded" else 0) + n_neurons


STRATEGIES: dict[str, Strategy] = {
    "random": Strategy("random", "plain", "weights, biases, time constants encoded", "encoded"),
    "center_crossing": Strategy(
        "center_crossing",
        "center_crossing",
        "weights, time constants; biases Eq. 2",
        "center_crossing",
    ),
    "adaptive": Strategy(
        "adaptive",
        "adaptive",
        "weights, time constants; random biases adapted (Eq. 4)",
        "random_initial",
    ),
}

_STREAM_ADAPTIVE_BIAS = 0xB1A5  # keeps the initial-bias draws apart from the GA's streams


def get_strategy(name: str) -> Strategy:
    """The strategy called ``name``; an unknown name raises ``ValueError`` listing the valid."""
    try:
        return STRATEGIES[name]
    except KeyError:
        valid = ", ".join(repr(k) for k in STRATEGIES)
        raise ValueError(f"unknown strategy {name!r}; valid strategies: {valid}") from None


def genome_length(strategy: Strategy, n_neurons: int, sensors) -> int:
    """Genes of a genome: the strategy's, then the sensors' (``[sensors]``)."""
    return strategy.n_genes(n_neurons) + sensors.n_genes(n_neurons)


def split(strategy: Strategy, genomes: np.ndarray, n_neurons: int):
    """(the strategy's genes, the sensor genes) of genomes [B, genome_length]."""
    genomes = np.asarray(genomes, dtype=np.float64)
    k = strategy.n_genes(n_neurons)
    return genomes[:, :k], genomes[:, k:]


def _scale(genes: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Map genes in [-1, 1] linearly onto [lo, hi]."""
    return lo + (np.asarray(genes, dtype=np.float64) + 1.0) * (0.5 * (hi - lo))


def adaptive_initial_bias(
    genomes: np.ndarray, run_seed: int, n_neurons: int, bias_range: float
) -> np.ndarray:
    """Initial biases of adaptive individuals, uniform in +-bias_range.

    Args:
        genomes: [n_ind, n_genes] float64.
        run_seed: the run's seed (int >= 0).
        n_neurons: n.
        bias_range: 16 in the paper.

    Returns:
        [n_ind, n] float64; row k depends only on (run_seed, genomes[k]'s bits).
    """
    genomes = np.ascontiguousarray(genomes, dtype=np.float64)
    out = np.empty((len(genomes), n_neurons))
    for k, genome in enumerate(genomes):
        words = genome.view(np.uint32).tolist()
        gen = np.random.default_rng([_STREAM_ADAPTIVE_BIAS, int(run_seed), *words])
        out[k] = gen.uniform(-bias_range, bias_range, n_neurons)
    return out


def decode(
    strategy: Strategy,
    genomes: np.ndarray,
    n_neurons: int,
    weight_range: float,
    bias_range: float,
    tau_range: tuple[float, float],
    run_seed: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decode genomes into (weight, tau, bias0), float64.

    Args:
        genomes: [n_ind, strategy.n_genes(n)] in [-1, 1].

    Returns:
        weight [n_ind, n, n] (``weight[i_e, i_post, i_pre]``, +-weight_range), tau
        [n_ind, n] (tau_range, network time units) and bias0 [n_ind, n]: the fixed biases
        (random: encoded; center_crossing: Eq. 2) or the adaptive starting biases.
    """
    genomes = np.asarray(genomes, dtype=np.float64)
    n = n_neurons
    n_ind, n_genes = genomes.shape
    if n_genes != strategy.n_genes(n):
        raise ValueError(
            f"{strategy.name} genomes for {n} neurons need {strategy.n_genes(n)} genes, "
            f"got {n_genes}"
        )
    weight = _scale(genomes[:, : n * n], -weight_range, weight_range).reshape(n_ind, n, n)
    tau = _scale(genomes[:, -n:], tau_range[0], tau_range[1])
    if strategy.bias == "encoded":
        bias = _scale(genomes[:, n * n : n * n + n], -bias_range, bias_range)
    elif strategy.bias == "center_crossing":
        bias = ctrnn.center_crossing_bias(weight)
    else:
        bias = adaptive_initial_bias(genomes, run_seed, n, bias_range)
    return weight, tau, bias
