"""GA and genomes (Sect. 6, 7.1): host-side NumPy only, no Taichi (the Mann-Whitney test:
test_stats.py)."""

import dataclasses

import numpy as np
import pytest

import ctrnn
from runner.config.loader import ConfigError
from runner.config.schema import Evolution, load_config
from runner.evolution import ga, genome

_WR, _BR, _TAU = 16.0, 16.0, (0.5, 5.0)


@pytest.mark.parametrize(
    "name, n, expected", [("random", 6, 48), ("center_crossing", 6, 42), ("adaptive", 6, 42),
                          ("random", 9, 99), ("center_crossing", 9, 90), ("adaptive", 9, 90)]
)  # fmt: skip
def test_gene_counts_match_sect6(name, n, expected):
    assert genome.get_strategy(name).n_genes(n) == expected


def test_unknown_strategy_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown strategy 'plain'; valid strategies: 'random'"):
        genome.get_strategy("plain")


def test_the_strategy_registry_is_the_one_list_of_strategies():
    """``evolution.strategies``' default and valid values are the registry's, in Table 2's
    order, and a run's seed keeps each strategy's code (the committed runs' seeds)."""
    names = ("random", "center_crossing", "adaptive")
    assert tuple(genome.STRATEGIES) == names == Evolution().strategies
    meta = {f.name: f for f in dataclasses.fields(Evolution)}["strategies"].metadata["cfg"]
    assert meta.valid_choices() == names
    assert [genome.STRATEGIES[s].seed_code for s in names] == [1, 2, 3]


def test_decode_maps_genes_linearly():
    n = 3
    spec = genome.STRATEGIES["random"]
    genes = np.zeros((2, spec.n_genes(n)))
    genes[0] = -1.0
    genes[1] = 1.0
    weight, tau, bias = genome.decode(spec, genes, n, _WR, _BR, _TAU, 0)
    np.testing.assert_array_equal(weight[0], -16.0)
    np.testing.assert_array_equal(weight[1], 16.0)
    np.testing.assert_array_equal(bias[0], -16.0)
    np.testing.assert_array_equal(tau[0], 0.5)
    np.testing.assert_array_equal(tau[1], 5.0)
    # weight[i_post, i_pre] is row-major in the genome.
    genes = np.zeros((1, spec.n_genes(n)))
    genes[0, 1] = 0.5  # row 0, column 1
    weight, _, _ = genome.decode(spec, genes, n, _WR, _BR, _TAU, 0)
    assert weight[0, 0, 1] == 8.0 and np.count_nonzero(weight) == 1


def test_center_crossing_biases_are_eq2():
    n = 6
    spec = genome.STRATEGIES["center_crossing"]
    genes = np.random.default_rng(1).uniform(-1, 1, (4, spec.n_genes(n)))
    weight, _, bias = genome.decode(spec, genes, n, _WR, _BR, _TAU, 0)
    np.testing.assert_allclose(bias, -0.5 * weight.sum(axis=2), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(bias, ctrnn.center_crossing_bias(weight))


def test_adaptive_initial_biases_depend_on_genome_and_seed_only():
    n = 6
    spec = genome.STRATEGIES["adaptive"]
    genes = np.random.default_rng(2).uniform(-1, 1, (5, spec.n_genes(n)))
    _, _, bias = genome.decode(spec, genes, n, _WR, _BR, _TAU, 11)
    _, _, alone = genome.decode(spec, genes[3:4], n, _WR, _BR, _TAU, 11)
    _, _, shuffled = genome.decode(spec, genes[::-1], n, _WR, _BR, _TAU, 11)
    _, _, other_seed = genome.decode(spec, genes, n, _WR, _BR, _TAU, 12)
    np.testing.assert_array_equal(alone[0], bias[3])
    np.testing.assert_array_equal(shuffled[::-1], bias)
    assert not np.any(other_seed == bias)
    assert np.all(np.abs(bias) <= 16.0) and bias.std() > 5.0  # uniform in +-16: sd 9.2


def _params(**kw):
    base = dict(population=20, n_genes=10, n_parents=5, elite=1, mutation="gene",
                variance=0.05, probability=0.3, bounds="reflect")  # fmt: skip
    base.update(kw)
    return ga.GAParams(**base)


def test_tell_keeps_the_elite_and_replicates_the_top_quarter():
    p = _params(probability=1.0)
    state = ga.init(p, seed=3)
    fitness = np.arange(20, dtype=float)  # individual 19 is best
    nxt = ga.tell(state, fitness, p)
    assert nxt.generation == 1
    np.testing.assert_array_equal(nxt.genomes[0], state.genomes[19])
    top = state.genomes[[19, 18, 17, 16, 15]]
    for k, child in enumerate(nxt.genomes[1:]):
        parent = top[k % 5]  # rank order, cyclic
        assert np.all(np.abs(child - parent) < 1.0)  # sigma = 0.22: a parent's neighbour
        assert not np.array_equal(child, parent)


def test_rank_breaks_ties_by_index_and_sinks_nan():
    np.testing.assert_array_equal(ga.rank(np.array([1.0, 2.0, 2.0, np.nan, 0.0])), [1, 2, 0, 4, 3])


def test_gene_mutation_probability_and_variance():
    p = _params(population=2001, n_genes=50, n_parents=1, probability=0.2, bounds="clip")
    genes = np.zeros((2000, 50))
    out = ga.mutate(genes, p, np.random.default_rng(0))
    hit = out != 0.0
    assert abs(hit.mean() - 0.2) < 0.01
    assert abs(out[hit].var() - 0.05) < 0.003


def test_vector_mutation_moves_whole_genome_by_gaussian_length():
    p = _params(mutation="vector", bounds="clip")
    genes = np.zeros((4000, 10))
    out = ga.mutate(genes, p, np.random.default_rng(0))
    assert np.all(out != 0.0)
    assert abs(np.mean(np.sum(out**2, axis=1)) - 0.05) < 0.004  # E|d|^2 = sigma^2


def test_bounds_reflect_and_clip():
    x = np.array([0.5, 1.2, -1.3, 3.5, -1.0, 1.0])
    np.testing.assert_allclose(ga.keep_in_bounds(x, "reflect"), [0.5, 0.8, -0.7, -0.5, -1, 1])
    np.testing.assert_array_equal(ga.keep_in_bounds(x, "clip"), [0.5, 1, -1, 1, -1, 1])


def test_state_roundtrip_through_npz_continues_identically(tmp_path):
    p = _params()
    state = ga.init(p, seed=5)
    f = np.random.default_rng(9).random(20)
    path = tmp_path / "ga.npz"
    np.savez(path, **state.to_arrays("r0_"))
    with np.load(path, allow_pickle=False) as data:
        restored = ga.GAState.from_arrays(data, "r0_")
    a, b = ga.tell(state, f, p), ga.tell(restored, f, p)
    np.testing.assert_array_equal(a.genomes, b.genomes)
    assert a.rng_state == b.rng_state
    assert not np.array_equal(ga.tell(a, f, p).genomes, a.genomes)


def test_n_neurons_must_follow_the_biped(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[experiment]\nkind = "table2_strategies"\n[ctrnn]\nn_neurons = 5\n')
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.messages == [
        f"{path}:4: ctrnn.n_neurons: must equal the joints of physics.biped = 'simple' "
        "(6: one neuron per joint), got 5"
    ]
