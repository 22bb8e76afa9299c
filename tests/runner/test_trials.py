"""Evaluation under perturbation (issue 21): the draws, their keys, the trials in the GA.

Unit checks of ``runner.evolution.trials`` (NumPy only) and, on the toy chain's evaluator
(``tests/runner/toy.py``: one compiled kernel), the properties the issue asks for: every
genome of a generation gets the same draws (common random numbers), each generation new
ones, a genome's trials do not depend on their batch, the default (one trial, nothing
perturbed) is the deterministic episode bit for bit, and a resumed run is the same run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from physics.model import build_model
from runner.config.schema import Fitness, load_config
from runner.evolution import champions, trials
from runner.evolution.evolve import Evolution
from runner.progress import Progress
from runner.rundir import RunDir
from tests.runner.config_files import refused_run
from tests.runner.toy import toy

ROOT = Path(__file__).resolve().parents[2]
BODY = """
[perturbation]
joint_angle_std = 0.05
joint_rate_std = 0.2
push_impulse = 5.0
push_window = [1.0, 2.0]
motor_jitter = 0.1
mass_jitter = 0.1
"""


def _cfg(tmp_path, text: str, name: str = "t.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_config(path)


def _walker_quick(tmp_path, extra: str = ""):
    text = (ROOT / "experiments/walker_quick.toml").read_text()
    return _cfg(tmp_path, text + extra)


def _with(cfg, **tables):
    return dataclasses.replace(
        cfg, **{t: dataclasses.replace(getattr(cfg, t), **v) for t, v in tables.items()}
    )


# ---------------------------------------------------------------------------
# The draws (NumPy only).


def test_training_draws_are_keyed_by_run_generation_and_trial(tmp_path):
    cfg = _with(_walker_quick(tmp_path, BODY), fitness={"trials": 3})
    model = build_model("simple", foot_segment_length=cfg.physics.foot_segment_length)
    a = trials.training(cfg, model, 11, 5)
    again = trials.training(cfg, model, 11, 5)
    assert len(a) == 3 and len(set(a.net_id)) == 3  # three trials, three noise keys
    for f in dataclasses.fields(trials.Draws):
        np.testing.assert_array_equal(getattr(a, f.name), getattr(again, f.name))
    other_generation = trials.training(cfg, model, 11, 6)
    other_run = trials.training(cfg, model, 12, 5)
    held_out = trials.heldout(cfg, model, 11, 3)
    for b in (other_generation, other_run, held_out):
        assert not set(b.net_id) & set(a.net_id)
        assert not np.array_equal(b.joint_q, a.joint_q)


def test_a_draw_respects_limits_ground_push_and_jitter_bounds(tmp_path):
    cfg = _walker_quick(tmp_path, BODY.replace("joint_angle_std = 0.05", "joint_angle_std = 0.5"))
    model = build_model("simple", foot_segment_length=cfg.physics.foot_segment_length)
    d = trials.heldout(cfg, model, 3, 64)
    assert np.all(d.joint_q >= model.joint_limit_lo) and np.all(d.joint_q <= model.joint_limit_hi)
    for k in range(4):  # lifted until its lowest point touches the plane
        pos, q = d.base_pos[k], d.joint_q[k]
        again = model.standing_pose(0.0, q - model.standing_pose(0.0)[2])
        np.testing.assert_allclose(again[0], pos, atol=1e-12)
    mass = (model.body_mass[None] * d.mass_scale).sum(1)
    np.testing.assert_allclose(np.linalg.norm(d.push_dv, axis=1) * mass, 5.0, rtol=1e-12)
    assert np.all(d.push_dv[:, 2] == 0)  # horizontal
    assert np.all((d.push_step >= 100) & (d.push_step <= 200))  # 1-2 s of 0.01 s steps
    for scale in (d.mass_scale, d.motor_scale):
        assert np.all((scale >= 0.5) & (scale <= 1.5)) and scale.std() > 0.05
    assert np.all(d.qvel[:, :6] == 0) and d.qvel[:, 6:].std() > 0.1


def test_nothing_perturbed_is_the_standing_pose_at_rest(tmp_path):
    cfg = _walker_quick(tmp_path)
    model = build_model("simple", foot_segment_length=cfg.physics.foot_segment_length)
    d = trials.training(cfg, model, 1, 0)
    rest = trials.unperturbed(model, 0.0, d.net_id)
    for f in dataclasses.fields(trials.Draws):
        np.testing.assert_array_equal(getattr(d, f.name), getattr(rest, f.name), err_msg=f.name)


def test_aggregates():
    scores = np.array([[1.0, 2.0, 3.0, 10.0], [0.0, 0.0, 5.0, 5.0]])
    f = lambda **k: dataclasses.replace(Fitness(), **k)  # noqa: E731
    np.testing.assert_array_equal(trials.aggregate(scores, f(aggregate="mean")), [4.0, 2.5])
    np.testing.assert_array_equal(trials.aggregate(scores, f(aggregate="min")), [1.0, 0.0])
    q = trials.aggregate(scores, f(aggregate="quantile", quantile=0.5))
    np.testing.assert_array_equal(q, [2.5, 2.5])


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        ("fitness.trials=0", "fitness.trials: must be >= 1, got 0"),
        ("fitness.quantile=1.5", "fitness.quantile: must be <= 1, got 1.5"),
        ("perturbation.joint_angle_std=-0.1", "perturbation.joint_angle_std: must be >= 0"),
        ("perturbation.mass_jitter=0.9", "perturbation.mass_jitter: must be <= 0.5, got 0.9"),
        (
            "perturbation.push_impulse=5",
            "perturbation.push_window: must end within fitness.episode = 2 s for the push",
        ),
        ("robustness.robust_walkers=20", "robustness.robust_walkers: must be at most trials"),
        ("fitness.noise_generations=[0,5,3]", "fitness.noise_generations: must be increasing"),
        ("fitness.noise_generations=[0,5]", "fitness.noise_generations: needs noise_variances"),
        (
            "fitness.noise_variances=[0.1]",
            "fitness.noise_variances: needs one variance per generation of noise_generations "
            "(0), got 1",
        ),
    ],
)
def test_bad_values_are_one_line_exit_2_and_nothing_written(tmp_path, sets, message):
    errors = refused_run(tmp_path / "run", ["fitness.episode=2", sets])
    assert len(errors) == 1 and message in errors[0], errors


def test_the_noise_curriculum_ramps_between_its_knots():
    f = dataclasses.replace(Fitness(), noise_generations=(10, 30), noise_variances=(0.0, 1e-4))
    got = [f.noise_at(g, 0.5) for g in (0, 10, 20, 30, 100)]
    np.testing.assert_allclose(got, [0.0, 0.0, 5e-5, 1e-4, 1e-4], rtol=1e-12, atol=0)
    assert Fitness().noise_at(7, 0.5) == 0.5  # no curriculum: ctrnn.noise_variance


# ---------------------------------------------------------------------------
# The trials in the evaluator and the GA (the toy chain).

TOY = toy(5, strategies='["adaptive"]', runs=2, generations=3)


@pytest.fixture(scope="module")
def toy_ev(tmp_path_factory):
    cfg = _cfg(tmp_path_factory.mktemp("trials"), TOY)
    return cfg, champions.make_evaluator(cfg)


def _noisy(cfg, k: int = 3):
    return _with(
        cfg,
        fitness={"trials": k},
        ctrnn={"noise_variance": 0.05},
        perturbation={"joint_angle_std": 0.05, "motor_jitter": 0.1, "mass_jitter": 0.1},
    )


def _evolution(cfg, ev, path) -> Evolution:
    ev.configure(cfg)
    return Evolution(cfg, RunDir.create(path), Progress(quiet=True), evaluator=ev)


def test_every_genome_of_a_generation_gets_the_same_draws(toy_ev, tmp_path):
    """A population of copies of one genome scores one fitness under the trials' noise
    (common random numbers); the next generation's draws give the copies another one."""
    cfg, ev = toy_ev
    cfg = _noisy(cfg)
    evo = _evolution(cfg, ev, tmp_path / "run")
    evo.step()  # generation 0: its best genome is each run's copied genome
    best = [c[0].copy() for c in evo.champions]
    stats = []
    for _ in range(2):
        for state, genes in zip(evo.states, best, strict=True):
            state.genomes[:] = genes
        evo.step()
        stats.append(evo.history[:, evo.generation - 1, 1:3])  # mean and sd of the fitness
    for mean_sd in stats:
        assert np.all(mean_sd[:, 1] == 0)  # every copy scored the same
        assert np.all(mean_sd[:, 0] > 0)
    assert np.all(stats[0][:, 0] != stats[1][:, 0])  # fresh draws, another fitness
    ev.configure(toy_ev[0])


def test_trials_are_batch_invariant_and_perturb(toy_ev):
    cfg, ev = toy_ev
    noisy = _noisy(cfg, 4)
    ev.configure(noisy)
    n = ev.n_neurons
    rng = np.random.default_rng(3)
    w = rng.uniform(-8, 8, (1, n, n))
    tau, b, adapt = np.ones((1, n)), rng.uniform(-4, 4, (1, n)), np.ones(1, np.int32)
    draws = trials.training(noisy, ev.model, 9, 0)
    rep = lambda a: np.repeat(a, 4, axis=0)  # noqa: E731
    together = ev.evaluate(rep(w), rep(tau), rep(b), rep(adapt), draws=draws)
    alone = [ev.evaluate(w, tau, b, adapt, draws=draws.rows([t])) for t in range(4)]
    for t in range(4):
        assert together["distance"][t] == alone[t]["distance"][0]
        assert together["steps"][t] == alone[t]["steps"][0]
    assert np.unique(together["distance"]).size == 4  # each trial is another episode
    ev.configure(cfg)
    plain = ev.evaluate(w, tau, b, adapt)
    quiet = ev.evaluate(w, tau, b, adapt, draws=trials.training(cfg, ev.model, 9, 0))
    assert plain["distance"][0] == quiet["distance"][0]  # nothing perturbed: the same episode


def test_resume_with_trials_is_bit_identical(toy_ev, tmp_path):
    cfg, ev = toy_ev
    cfg = _with(_noisy(cfg), fitness={"trials": 3, "aggregate": "quantile", "quantile": 0.3})
    whole = _evolution(cfg, ev, tmp_path / "whole")
    whole.run()
    part = _evolution(cfg, ev, tmp_path / "part")
    part.step()
    part.save()
    resumed = Evolution(cfg, RunDir(tmp_path / "part"), Progress(quiet=True), evaluator=ev)
    resumed.run()
    a, b = whole.checkpoint_arrays(), resumed.checkpoint_arrays()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    episodes = whole.history[:, :, 5:8].sum(axis=2)  # ended_time + low + high
    assert np.all(episodes == cfg.evolution.population * 3)  # every trial counted
    ev.configure(toy_ev[0])


def test_a_validated_champion_is_the_best_generation_champion_on_fresh_draws(toy_ev, tmp_path):
    from runner import saved

    cfg, ev = toy_ev
    cfg = _with(_noisy(cfg), robustness={"champion": "validated", "validation_trials": 5})
    evo = _evolution(cfg, ev, tmp_path / "run")
    evo.run()
    champs = saved.champions(tmp_path / "run")
    for i, r in enumerate(evo.runs):
        c = champs[f"adaptive_{r.replicate:03d}"]
        score = c["final_validation"]
        assert score.shape == (cfg.evolution.generations,) and not np.isnan(score).any()
        g = int(c["final_generation"])
        assert g == int(np.argmax(score))
        np.testing.assert_array_equal(c["final_genome"][0], evo.champions[i][g])
        np.testing.assert_array_equal(score, evo.validate(r, evo.champions[i]))  # determinism
        champ = champions.select(tmp_path / "run", "adaptive", r.replicate)
        assert champ.fitness == evo.history[i, g, 0]  # the recorded fitness of that champion
    ev.configure(toy_ev[0])


def test_a_runs_trials_do_not_depend_on_the_other_runs(toy_ev, tmp_path):
    """The property a Dask task (one GA run) relies on: a run's draws are its own."""
    from runner.evolution.evolve import expand_runs

    cfg, ev = toy_ev
    cfg = _noisy(cfg)
    both = _evolution(cfg, ev, tmp_path / "both")
    both.run()
    second = expand_runs(cfg)[1]
    alone = Evolution(cfg, RunDir.create(tmp_path / "alone"), Progress(quiet=True),
                      evaluator=ev, runs=[second])  # fmt: skip
    alone.run()
    np.testing.assert_array_equal(alone.history[0], both.history[1])
    np.testing.assert_array_equal(alone.states[0].genomes, both.states[1].genomes)
    ev.configure(toy_ev[0])


def test_a_noise_curriculum_starts_as_the_deterministic_evaluation(toy_ev, tmp_path):
    """Under a curriculum from variance 0, the generations before the noise are the
    paper's deterministic evaluation bit for bit (each genome's identical trials run once,
    every trial counted); the noisy generations score otherwise, and the episodes after
    evolution (replays) keep ``ctrnn.noise_variance``."""
    cfg, ev = toy_ev
    schedule = {"noise_generations": (1, 2), "noise_variances": (0.0, 0.05)}
    plain = _evolution(cfg, ev, tmp_path / "plain")
    plain.run()
    ramp_cfg = _with(cfg, fitness={"trials": 3, "aggregate": "min", **schedule})
    ramp = _evolution(ramp_cfg, ev, tmp_path / "ramp")
    ramp.run()
    np.testing.assert_array_equal(ramp.history[:, :2, :3], plain.history[:, :2, :3])
    assert np.all(ramp.history[:, :2, 5:8].sum(axis=2) == cfg.evolution.population * 3)
    assert np.all(ramp.history[:, 2, 0] != plain.history[:, 2, 0])  # generation 2: noisy
    assert float(ev.settings.value("noise_std")) == 0.0  # the config's noise again
    ev.configure(cfg)
