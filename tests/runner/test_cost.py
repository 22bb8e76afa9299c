"""runner.evolution.cost: a run's biped-steps and memory estimated before it starts; a run that
cannot fit is refused (exit 2, nothing written), naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from runner import cli
from runner.config.schema import load_config
from runner.evolution import cost

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "experiments" / "walker_quick.toml"


def test_the_estimate_counts_every_biped_step_and_scales_with_the_population():
    cfg = load_config(QUICK)
    c = cost.estimate(cfg)
    evo = cfg.evolution
    trials = cfg.fitness.trials  # the robust profile's 16 episodes per genome
    assert trials == 16
    assert c.biped_steps == evo.runs * evo.population * evo.generations * 800 * trials
    big = cost.estimate(load_config(QUICK, ["evolution.population=1000"]))
    assert big.memory["evolution.population"] == pytest.approx(
        10 * c.memory["evolution.population"]
    )
    assert "biped-steps" in c.line() and "GiB" in c.line()
    assert cost.estimate(load_config(ROOT / "experiments" / "fig1_initial_conditions.toml")) is None


def test_a_run_that_cannot_fit_names_the_key_that_drives_it():
    c = cost.estimate(load_config(QUICK))
    assert cost.check("f.toml", c, ram=64 * 2**30) == []
    (line,) = cost.check("f.toml", c, ram=c.memory_bytes)
    assert line.startswith("f.toml: evolution.batch_bipeds: the run needs about")


def test_the_evaluator_memory_is_its_whole_capacity_however_small_the_run():
    """The evaluator allocates ``evolution.batch_bipeds`` bipeds whatever the population,
    so a typo there is caught even in a run of 10 genomes."""
    small = ["evolution.runs=1", "evolution.population=10"]
    c = cost.estimate(load_config(QUICK, [*small, "evolution.batch_bipeds=1000000000"]))
    per_biped = cost._per_biped(load_config(QUICK))
    assert c.memory["evolution.batch_bipeds"] == pytest.approx(1e9 * per_biped)
    (line,) = cost.check("f.toml", c, ram=64 * 2**30)
    assert line.startswith("f.toml: evolution.batch_bipeds: the run needs about")


@pytest.mark.parametrize("name", ["walker_quick", "fig8_complete"])
def test_a_bipeds_bytes_are_those_of_the_evaluators_fields(name):
    """``cost._per_biped`` reads the containers' declared fields: it equals what a real
    evaluator allocates per biped (its state, network and episode containers)."""
    import taichi as ti

    from runner.evolution.evaluator import Evaluator

    cfg = load_config(ROOT / "experiments" / f"{name}.toml")
    evaluator = Evaluator(cfg, 2)
    fields = [
        f
        for container in (evaluator.state, evaluator.net, evaluator.episode)
        for f in vars(container).values()
        if isinstance(f, ti.Field)
    ]
    total = sum(f.to_numpy().nbytes for f in fields)  # float64 and 32-bit ints as allocated
    assert cost._per_biped(cfg) == total / 2


def test_cpg_run_refuses_absurd_runs_before_writing_anything(tmp_path, capsys):
    out = tmp_path / "never"
    argv = ["run", str(QUICK), "--out", str(out), "--set"]
    assert cli.main([*argv, "evolution.population=100000000"]) == 2
    err = capsys.readouterr().err
    assert f"{QUICK}: evolution.population: the run needs about" in err
    assert cli.main([*argv, "fitness.episode=1e9"]) == 2
    assert "--set: fitness.episode: 1e+11 physics steps" in capsys.readouterr().err
    assert cli.main([*argv, "evolution.batch_bipeds=1000000000"]) == 2
    assert f"{QUICK}: evolution.batch_bipeds: the run needs about" in capsys.readouterr().err
    assert not out.exists()
