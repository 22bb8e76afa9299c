"""The genetic algorithm of Sect. 6, ask -> evaluate -> tell with explicit state (evosax style).

Per generation (Santos & Campo 2012, Sect. 6, after Mathayomchan & Beer 2002):

- rank by fitness (descending; ties by index, so the order is deterministic);
- the best ``elite`` individuals are copied unchanged (elitism);
- the best ``n_parents`` (25%) are replicated, in rank order and cyclically, to fill the
  remaining slots, and every replica is mutated; no crossover;
- mutation ``"gene"``: each gene, with probability ``mutation_probability``, gets a
  Gaussian displacement of variance ``mutation_variance`` (the paper's sigma^2 = 0.05;
  the probability is not given); ``"vector"``: the whole genome moves by a vector of
  uniformly random direction and N(0, sigma^2) length (Mathayomchan & Beer 2002);
- genes are kept in [-1, 1] by ``"reflect"`` (x -> 2 - x above 1, -2 - x below -1) or
  ``"clip"``.

``GAState`` is everything the algorithm carries between generations: the population
to evaluate, its generation number and the RNG state (PCG64). A checkpoint is this state
written down (``to_arrays`` / ``from_arrays``), so a resumed run is the same run. Every
draw has a fixed size per generation, so the RNG stream never depends on fitness values.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

STREAM_GA = 0x6A  # keeps a run's GA stream apart from other draws keyed by its seed


@dataclass(frozen=True)
class GAParams:
    """The GA's settings (``[evolution]``): see the module docstring."""

    population: int
    n_genes: int
    n_parents: int
    elite: int
    mutation: str  # "gene" | "vector"
    variance: float
    probability: float
    bounds: str  # "clip" | "reflect"

    @classmethod
    def from_config(cls, evo, n_genes: int) -> GAParams:
        return cls(
            evo.population,
            n_genes,
            evo.n_parents,
            evo.elite,
            evo.mutation,
            evo.mutation_variance,
            evo.mutation_probability,
            evo.bounds,
        )


@dataclass(frozen=True, eq=False)
class GAState:
    """Explicit GA state.

    Attributes:
        genomes: [population, n_genes] float64 in [-1, 1], the generation to evaluate.
        generation: index of that generation (0 = the initial random population).
        rng_state: ``numpy.random.PCG64`` state dict, after drawing ``genomes``.
    """

    genomes: np.ndarray
    generation: int
    rng_state: dict

    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Plain arrays for an ``.npz`` checkpoint (no pickles)."""
        return {
            f"{prefix}genomes": self.genomes,
            f"{prefix}generation": np.array(self.generation, dtype=np.int64),
            f"{prefix}rng_state": np.array(json.dumps(self.rng_state)),
        }

    @classmethod
    def from_arrays(cls, arrays, prefix: str = "") -> GAState:
        return cls(
            np.array(arrays[f"{prefix}genomes"], dtype=np.float64),
            int(arrays[f"{prefix}generation"]),
            json.loads(str(arrays[f"{prefix}rng_state"])),
        )


def _generator(rng_state: dict) -> np.random.Generator:
    bit_gen = np.random.PCG64()
    bit_gen.state = rng_state
    return np.random.Generator(bit_gen)


def init(params: GAParams, seed: int, seeds: np.ndarray | None = None) -> GAState:
    """Generation 0: genes uniform in [-1, 1] from the run's own generator; with ``seeds``
    [k, n_genes] (incremental evolution), the population cycles through them instead, the
    first k as they are and every later copy mutated (``mutate``). The uniform draw is
    made either way, so a seeded run's GA stream continues as an unseeded one's would."""
    gen = np.random.default_rng([STREAM_GA, int(seed)])
    genomes = gen.uniform(-1.0, 1.0, (params.population, params.n_genes))
    if seeds is not None and len(seeds):
        seeds = np.asarray(seeds, dtype=np.float64).reshape(-1, params.n_genes)
        k = len(seeds)
        copies = seeds[np.arange(params.population - k) % k]
        genomes = np.concatenate([seeds, mutate(copies, params, gen)])[: params.population]
    return GAState(genomes, 0, gen.bit_generator.state)


def ask(state: GAState) -> np.ndarray:
    """The genomes to evaluate, [population, n_genes] (a copy)."""
    return state.genomes.copy()


def rank(fitness: np.ndarray) -> np.ndarray:
    """Indices from best to worst: descending fitness, ties by ascending index."""
    fitness = np.nan_to_num(np.asarray(fitness, dtype=np.float64), nan=-np.inf)
    return np.lexsort((np.arange(len(fitness)), -fitness))


def keep_in_bounds(genes: np.ndarray, mode: str) -> np.ndarray:
    """Genes folded ("reflect") or clipped ("clip") into [-1, 1]."""
    if mode == "clip":
        return np.clip(genes, -1.0, 1.0)
    # Reflection at +-1 is a triangle wave of period 4: exact for any overshoot.
    folded = np.mod(genes + 1.0, 4.0)
    return np.clip(np.where(folded > 2.0, 4.0 - folded, folded) - 1.0, -1.0, 1.0)


def mutate(genes: np.ndarray, params: GAParams, gen: np.random.Generator) -> np.ndarray:
    """Mutated copies of ``genes`` [k, n_genes]; draws a fixed amount from ``gen``."""
    k, n = genes.shape
    sigma = np.sqrt(params.variance)
    if params.mutation == "gene":
        hit = gen.random((k, n)) < params.probability
        step = gen.normal(0.0, sigma, (k, n))
        out = genes + np.where(hit, step, 0.0)
    else:
        direction = gen.normal(0.0, 1.0, (k, n))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        length = gen.normal(0.0, sigma, (k, 1))
        out = genes + length * direction
    return keep_in_bounds(out, params.bounds)


def tell(state: GAState, fitness: np.ndarray, params: GAParams) -> GAState:
    """The next generation from the evaluated one (selection, elitism, mutation)."""
    fitness = np.asarray(fitness, dtype=np.float64)
    if fitness.shape != (params.population,):
        raise ValueError(f"fitness must have shape ({params.population},), got {fitness.shape}")
    order = rank(fitness)
    elite = state.genomes[order[: params.elite]]
    parents = state.genomes[order[: params.n_parents]]
    n_children = params.population - params.elite
    replicas = parents[np.arange(n_children) % params.n_parents]
    gen = _generator(state.rng_state)
    children = mutate(replicas, params, gen)
    genomes = np.concatenate([elite, children])
    return GAState(genomes, state.generation + 1, gen.bit_generator.state)
