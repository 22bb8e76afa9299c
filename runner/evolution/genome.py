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

Biases per strategy (``STRATEGIES``, declared in ``runner.config.strategies``):

- ``random``: the encoded biases, fixed (a conventional CTRNN, ``ctrnn`` variant "plain");
- ``center_crossing``: Eq. 2 from the decoded weights, fixed;
- ``adaptive``: initial biases uniform in +-bias_range, adapted at run time by Eq. 4
  (``ctrnn`` variant "adaptive"). The initial biases are not genes (the paper: "not a
  Lamarckian combination"); they are a pure function of (run seed, genome bits), so an
  individual keeps its initial biases wherever and whenever it is evaluated: the elite
  copy scores the same every generation and a batch or a resume cannot change them.

``settings_for``: the ``ctrnn.Settings`` of a config's network for a strategy's variant,
which the evolution and the network studies (``runner.experiments``) both simulate with.
"""

from __future__ import annotations

import numpy as np

import ctrnn
from runner.config.strategies import (  # noqa: F401 (re-exported)
    STRATEGIES,
    Strategy,
    get_strategy,
)

_STREAM_ADAPTIVE_BIAS = 0xB1A5  # keeps the initial-bias draws apart from the GA's streams


def settings_for(cfg, variant: str, noise_variance: float = 0.0, noise_seed: int = 0):
    """``ctrnn.Settings`` of the config's network (``[ctrnn]``), for ``variant``."""
    c = cfg.ctrnn
    return ctrnn.Settings(
        dt=c.dt,
        variant=variant,
        adaptation_rule=c.adaptation,
        coef=c.coef0,
        bias_limit=c.bias_range if c.clip_bias else None,
        noise_variance=noise_variance,
        noise_seed=noise_seed,
    )


def genome_length(strategy: Strategy, n_neurons: int, sensors, morphology) -> int:
    """Genes of a genome: the strategy's, the sensors' (``[sensors]``), then the body's
    (``[morphology]``)."""
    return strategy.n_genes(n_neurons) + sensors.n_genes(n_neurons) + morphology.n_genes()


def split(strategy: Strategy, genomes: np.ndarray, n_neurons: int, n_body: int = 0):
    """(the strategy's genes, the sensor genes, the last ``n_body``: the body genes) of
    genomes [B, genome_length]."""
    genomes = np.asarray(genomes, dtype=np.float64)
    k, end = strategy.n_genes(n_neurons), genomes.shape[1] - n_body
    return genomes[:, :k], genomes[:, k:end], genomes[:, end:]


def _scale(genes: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Map genes in [-1, 1] linearly onto [lo, hi]."""
    return lo + (np.asarray(genes, dtype=np.float64) + 1.0) * (0.5 * (hi - lo))


def _unscale(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The genes that ``_scale`` maps onto ``values`` (kept in [-1, 1] against rounding)."""
    genes = (np.asarray(values, dtype=np.float64) - lo) / (0.5 * (hi - lo)) - 1.0
    return np.clip(genes, -1.0, 1.0)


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


def encode(
    strategy: Strategy,
    weight: np.ndarray,
    tau: np.ndarray,
    bias: np.ndarray,
    weight_range: float,
    bias_range: float,
    tau_range: tuple[float, float],
) -> np.ndarray:
    """The strategy's genes [strategy.n_genes(n)] of one network (weight [n, n], tau [n],
    bias [n]): ``decode``'s inverse, to rounding. The biases are genes of ``random`` only;
    the other strategies derive theirs (Eq. 2, or the run's adaptive draw)."""
    n = len(tau)
    parts = [_unscale(np.ravel(weight), -weight_range, weight_range)]
    if strategy.bias == "encoded":
        parts.append(_unscale(bias, -bias_range, bias_range))
    parts.append(_unscale(tau, tau_range[0], tau_range[1]))
    genes = np.concatenate(parts)
    assert len(genes) == strategy.n_genes(n)
    return genes
