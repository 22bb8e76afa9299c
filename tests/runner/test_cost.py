"""runner.config.cost: a run's biped-steps and memory estimated before it starts; a run that
cannot fit is refused (exit 2, nothing written), naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from runner import cli
from runner.config import cost
from runner.config.schema import load_config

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


def test_cpg_run_refuses_absurd_runs_before_writing_anything(tmp_path, capsys):
    out = tmp_path / "never"
    argv = ["run", str(QUICK), "--out", str(out), "--set"]
    assert cli.main([*argv, "evolution.population=100000000"]) == 2
    err = capsys.readouterr().err
    assert f"{QUICK}: evolution.population: the run needs about" in err
    assert cli.main([*argv, "fitness.episode=1e9"]) == 2
    assert "--set: fitness.episode: 1e+11 physics steps" in capsys.readouterr().err
    assert not out.exists()
