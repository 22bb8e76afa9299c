"""Seed champions (``evolution.seed_champions``, issue 21): a run's generation 0 starts from
champion files' networks (incremental evolution).

Unit checks of the encoders (each the inverse of its decoding, NumPy only) and of
``ga.init``'s seeded population; on the toy chain (``tests/runner/toy.py``: the shared
kernel), that a seeded run's first genome *is* the champion (it scores the champion's
recorded fitness) and that a bad seed is one line, exit 2, nothing written.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from runner.config.schema import load_config
from runner.config.schema_morphology import Morphology
from runner.config.schema_sensors import Sensors
from runner.evolution import champions, ga, genome
from runner.evolution.evolve import Evolution
from runner.progress import Progress
from runner.rundir import RunDir
from tests.runner.config_files import refused_run
from tests.runner.toy import evolve, toy

ROOT = Path(__file__).resolve().parents[2]
RNG = np.random.default_rng(7)


@pytest.mark.parametrize("strategy", ["random", "center_crossing", "adaptive"])
def test_encode_inverts_decode(strategy):
    spec = genome.get_strategy(strategy)
    genes = RNG.uniform(-1, 1, (1, spec.n_genes(6)))
    weight, tau, bias = genome.decode(spec, genes, 6, 16.0, 16.0, (0.5, 5.0), run_seed=3)
    back = genome.encode(spec, weight[0], tau[0], bias[0], 16.0, 16.0, (0.5, 5.0))
    np.testing.assert_allclose(back, genes[0], rtol=0, atol=1e-14)


def test_sensor_and_body_encoders_invert_their_decoders():
    sensors = Sensors(inputs=("pitch", "slope"), neurons=((0, 2), (5,)), evolve_coef_gain=True)
    genes = RNG.uniform(-1, 1, (1, sensors.n_genes(6)))
    weight, gain = sensors.decode(genes, 6)
    np.testing.assert_allclose(sensors.encode(weight[0], gain[0], 6), genes[0], atol=1e-15)
    assert not sensors.encode(None, gain[0], 6)[:-1].any()  # an open-loop seed: no weights
    body = Morphology(mode="evolved", evolve=("thigh_length", "foot_arc_deg"))
    genes = RNG.uniform(-1, 1, (1, 2))
    np.testing.assert_allclose(body.encode(body.decode(genes)[0]), genes[0], atol=1e-14)


def test_a_seeded_population_is_its_seeds_then_their_mutants():
    params = ga.GAParams(10, 4, 3, 1, "gene", 0.05, 1.0, "reflect")
    seeds = RNG.uniform(-1, 1, (2, 4))
    state = ga.init(params, 11, seeds)
    np.testing.assert_array_equal(state.genomes[:2], seeds)
    rest = state.genomes[2:]
    assert rest.shape == (8, 4) and np.all(np.abs(rest) <= 1)
    parent = seeds[np.arange(8) % 2]  # cycled through the seeds
    assert np.all(rest != parent)  # every later copy mutated (probability 1)
    assert np.all(np.abs(rest - parent) < 1.5)  # near its seed, not uniform
    again = ga.init(params, 11, seeds)
    np.testing.assert_array_equal(again.genomes, state.genomes)
    assert not np.array_equal(ga.init(params, 12, seeds).genomes[2:], rest)
    np.testing.assert_array_equal(ga.init(params, 11).genomes, ga.init(params, 11, None).genomes)


TOY = toy(5, strategies='["center_crossing", "adaptive"]', runs=1, generations=2)


@pytest.fixture(scope="module")
def champion_file(tmp_path_factory):
    """(config, Champion, file) of the toy's center-crossing champion (``cpg champion``)."""
    root = tmp_path_factory.mktemp("seeds")
    cfg, run = evolve(root, TOY)
    champ = champions.select(run, "center_crossing")
    path = root / "cc_champion.toml"
    path.write_text(champions.champion_toml(cfg, champ))
    _, champ, _ = champions.load_champion_file(path)  # as a user's file is read
    return cfg, champ, path


def test_a_seeded_run_starts_from_the_champion_itself(champion_file, tmp_path):
    """Generation 0 of both strategies' runs holds the champion's weights and time
    constants; as center-crossing (its biases Eq. 2 of those weights) it scores the
    champion's recorded fitness."""
    _, champ, path = champion_file
    text = TOY.replace("[evolution]\n", f'[evolution]\nseed_champions = ["{path}"]\n')
    (tmp_path / "seeded.toml").write_text(text)
    cfg = load_config(tmp_path / "seeded.toml")
    ev = champions.make_evaluator(cfg)
    evo = Evolution(cfg, RunDir.create(tmp_path / "run"), Progress(quiet=True), evaluator=ev)
    for r, state in zip(evo.runs, evo.states, strict=True):
        weight, tau, bias0, *_ = evo.decode(r, state.genomes)
        np.testing.assert_allclose(weight[0], champ.weight, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tau[0], champ.tau, rtol=0, atol=1e-12)
        assert not np.allclose(weight[1], champ.weight)  # the others are mutants
        if r.strategy == "center_crossing":
            again = dataclasses.replace(champ, weight=weight[0], tau=tau[0], bias0=bias0[0])
            fitness, _ = champions.evaluate(cfg, again, ev)
            assert fitness == pytest.approx(champ.fitness, rel=1e-9)
    evo.run()  # and it evolves from there
    assert evo.generation == cfg.evolution.generations


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        ("experiments/champions/none.toml", "seed_champions[0]: no such file"),
        ("experiments/walker_quick.toml", "champion: missing (not a champion file)"),
        ("experiments/champions/fig8_complete_walker.toml", "must fit ctrnn.n_neurons = 6"),
    ],
)
def test_a_bad_seed_is_one_line_exit_2_and_nothing_written(tmp_path, seed, message):
    errors = refused_run(tmp_path / "run", [f'evolution.seed_champions=["{seed}"]'])
    assert len(errors) == 1 and message in errors[0], errors


def test_a_seed_outside_the_runs_gene_range_is_refused(tmp_path):
    cfg_text = (ROOT / "experiments/walker_quick.toml").read_text()
    seed = "experiments/champions/fig6_flat_walker.toml"
    (tmp_path / "x.toml").write_text(
        cfg_text.replace("weight_range = 16.0", "weight_range = 8.0").replace(
            "[evolution]\n", f'[evolution]\nseed_champions = ["{seed}"]\n'
        )
    )
    with pytest.raises(Exception, match=r"champion.weight: .* is outside ctrnn.weight_range"):
        load_config(tmp_path / "x.toml")


def test_a_record_replays_without_its_seeds(champion_file, tmp_path):
    """A champion file (a resolved config) whose seeds have moved still loads: the seeds
    are checked in experiment files only."""
    _, champ, path = champion_file
    text = path.read_text().replace("seed_champions = []", 'seed_champions = ["moved.toml"]')
    assert 'seed_champions = ["moved.toml"]' in text
    (tmp_path / "record.toml").write_text(text)
    cfg, again, _ = champions.load_champion_file(tmp_path / "record.toml")
    assert cfg.evolution.seed_champions == ("moved.toml",)
    np.testing.assert_array_equal(again.weight, champ.weight)
