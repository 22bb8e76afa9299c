"""cpg replay: a saved champion re-simulated by the evaluation kernel.

The toy evolution is ``tests/runner/test_evolution.py``'s (the test-only "chain"
body, 0.3 s episodes, the same capacity), so the compiled episode kernel comes
from the offline cache. Checked: the replayed fitness equals the one recorded
during the evolution bit for bit; the frames are the evaluated motion (the
centre of mass moves by the episode's distance); changed parameters are
reported as such; selection errors name what is saved.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from runner import cli, saved
from runner.config.loader import ConfigError
from runner.config.schema import dump_config, load_config
from runner.evolution import champions, frames
from runner.evolution.episode import END_TIME
from runner.measure import trajectory
from runner.rundir import RunDir
from runner.see import replay
from tests.runner.saved_runs import evolution_run
from tests.runner.toy import evolve, toy

ROOT = Path(__file__).resolve().parents[2]
# tests.runner.toy: the same compiled episode kernel as the other runner tests.
TOY = toy(11, strategies='["center_crossing", "adaptive"]', generations=3)


@pytest.fixture(scope="module")
def evolved(tmp_path_factory):
    """A finished toy evolution, evaluated by the evaluator the replays use (one
    compilation for the module)."""
    return evolve(tmp_path_factory.mktemp("evolved"), TOY)[1]


def test_every_champion_replays_to_its_recorded_fitness_bit_for_bit(evolved):
    cfg = champions.run_config(evolved)
    evaluator = champions.make_evaluator(cfg)
    champs = saved.champions(evolved)
    assert sorted(champs) == [
        "adaptive_000",
        "adaptive_001",
        "center_crossing_000",
        "center_crossing_001",
    ]
    for key in champs:
        strategy, _, run = key.rpartition("_")
        champ = champions.select(evolved, strategy, int(run))
        fitness, _ = champions.evaluate(cfg, champ, evaluator)
        assert fitness == champ.fitness, key  # exact: the same kernel on the same inputs


def test_replay_records_the_evaluated_motion(evolved):
    info = replay.replay(evolved, "adaptive", rank=0)
    assert info["bit_identical"] and not info["changed"]
    rrd, npz = evolved / "replays" / "adaptive_000.rrd", evolved / "replays" / "adaptive_000.npz"
    best = champions.select(evolved, "adaptive", rank=0)
    if best.replicate != 0:
        rrd = evolved / "replays" / f"{best.key}.rrd"
        npz = rrd.with_suffix(".npz")
    assert rrd.is_file() and npz.is_file()
    model, traj, meta = trajectory.load(npz)
    assert meta["fitness_replayed"] == best.fitness
    assert traj.n_steps == info["steps"] + 1  # frame 0 is the initial pose
    cfg = champions.run_config(evolved)
    _, result = champions.evaluate(cfg, best)
    # The fitness is the forward displacement of the centre of mass at the last
    # pose inside the height band: the frames must show exactly that motion.
    last = traj.n_steps - 1 if int(result["ended"][0]) == END_TIME else traj.n_steps - 2
    moved = traj.com[last, 0] - traj.com[0, 0]  # flat ground: forward is +x
    assert moved == pytest.approx(float(result["distance"][0]), abs=1e-9)
    assert np.all(traj.activation > 0) and np.all(traj.activation < 1)


def test_cli_replay_with_a_shorter_episode(evolved, capsys):
    code = cli.main(["replay", str(evolved), "--strategy", "center_crossing", "--run", "1",
                     "--seconds", "0.1"])  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("center_crossing_001: fitness ")
    assert "bit-identical" not in out[0]  # the episode changed: no claim of identity
    assert out[1].startswith("gait: ")
    assert out[2] == str(evolved / "replays" / "center_crossing_001-0.1s.rrd")
    assert out[3] == str(evolved / "replays" / "center_crossing_001-0.1s.gait.json")
    _, traj, meta = trajectory.load(evolved / "replays" / "center_crossing_001-0.1s.npz")
    assert meta["changed"] and meta["episode_s"] == 0.1 and traj.n_steps <= 11
    # cpg view DIR opens the run's recording and every saved replay.
    from runner.see.commands import recordings_of

    opened = recordings_of(evolved)
    assert opened[0] == evolved / "recording.rrd"
    assert evolved / "replays" / "center_crossing_001-0.1s.rrd" in opened


# ---------------------------------------------------------------------------
# Selection and configuration (no simulation).


def _with_params(rd: RunDir) -> RunDir:
    arrays = saved.npz(rd.path / "champions.npz")
    for key in list(arrays):
        if key.endswith("_final_genome"):
            stem = key[: -len("_genome")]
            arrays[f"{stem}_weight"] = np.zeros((1, 2, 2))
            arrays[f"{stem}_tau"] = np.ones((1, 2))
            arrays[f"{stem}_bias0"] = np.zeros((1, 2))
    rd.write_npz("champions.npz", **arrays)
    return rd


def test_select_by_run_rank_and_best(tmp_path):
    rd = _with_params(evolution_run(tmp_path / "e", n_runs=3, n_gen=4, replay=False))
    assert champions.select(rd.path).key == "adaptive_002"  # the best of all
    assert champions.select(rd.path, "random", run=1).key == "random_001"
    ranked = [champions.select(rd.path, "center_crossing", rank=r).replicate for r in range(3)]
    assert ranked == [2, 1, 0]
    with pytest.raises(champions.ChampionError, match="saved: adaptive, center_crossing, random"):
        champions.select(rd.path, "plain")
    with pytest.raises(
        champions.ChampionError, match="no run 7 of strategy 'random'; saved runs: 0, 1, 2"
    ):
        champions.select(rd.path, "random", run=7)
    with pytest.raises(champions.ChampionError, match="--rank 3: strategy 'random' has 3 runs"):
        champions.select(rd.path, "random", rank=3)


def test_replay_config_overrides_are_checked(tmp_path):
    (tmp_path / "toy.toml").write_text(TOY)
    evolved = RunDir.create(tmp_path / "run")
    evolved.write_text("config.toml", dump_config(load_config(tmp_path / "toy.toml")))
    evolved = evolved.path
    cfg = champions.run_config(evolved, replay.replay_overrides(5, 8.6, 0.2))
    assert (cfg.physics.mass_scale, cfg.physics.slope_deg, cfg.fitness.episode) == (5, 8.6, 0.2)
    with pytest.raises(ConfigError) as e:
        champions.run_config(evolved, ["physics.slope_deg=60"])
    assert "physics.slope_deg" in e.value.messages[0]
    with pytest.raises(saved.MissingData):
        champions.run_config(tmp_path / "nowhere")


def test_champion_file_replays_anywhere(evolved, tmp_path, capsys):
    """cpg champion DIR -o FILE.toml, then cpg replay FILE.toml --out DIR: the same
    fitness bit for bit, and DIR/gait.json with the gait numbers."""
    import json

    path = tmp_path / "champ.toml"
    assert cli.main(["champion", str(evolved), "--strategy", "adaptive", "-o", str(path)]) == 0
    assert cli.main(["champion", str(evolved), "-o", str(path)]) == 2  # no clobbering
    cfg, champ, gait = champions.load_champion_file(path)
    best = champions.select(evolved, "adaptive")
    np.testing.assert_array_equal(champ.weight, best.weight.reshape(champ.weight.shape))
    assert champ.fitness == best.fitness and gait["gait_class"] in (
        "walker", "shuffler", "lunger", "faller",
    )  # fmt: skip
    capsys.readouterr()
    out = tmp_path / "replayed"
    assert cli.main(["replay", str(path), "--out", str(out)]) == 0
    assert "bit-identical: True" in capsys.readouterr().out
    data = json.loads((out / "gait.json").read_text())
    for key in ("duration_s", "distance_m", "steps_left", "steps_right", "alternating",
                "gait_class"):  # fmt: skip
        assert key in data
    assert data["gait_class"] == gait["gait_class"]
    assert (out / f"{champ.key}.rrd").is_file()


def test_champion_file_errors_name_the_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(TOY)
    assert cli.main(["replay", str(bad)]) == 2
    assert capsys.readouterr().err.strip() == f"{bad}: champion: missing (not a champion file)"


def test_replay_and_champion_take_set_as_run_does(evolved, tmp_path, capsys):
    """cpg replay FILE|DIR --set KEY=VALUE replays under the changed config (the file name
    says what changed); a bad value and a malformed --set are both reported, exit 2."""
    path = tmp_path / "champ.toml"
    assert (
        cli.main(["champion", str(evolved), "--set", "physics.slope_deg=2", "-o", str(path)]) == 0
    )
    cfg, _, _ = champions.load_champion_file(path)
    assert cfg.physics.slope_deg == 2.0
    capsys.readouterr()
    out = tmp_path / "r"
    assert cli.main(["replay", str(path), "--set", "physics.slope_deg=4", "--seconds", "0.1",
                     "--out", str(out)]) == 0  # fmt: skip
    printed = capsys.readouterr().out.splitlines()
    assert "bit-identical" not in printed[0]
    _, _, meta = trajectory.load(out / f"{cfg_key(path)}-0.1s-slope4.npz")
    assert meta["slope_deg"] == 4.0 and meta["episode_s"] == 0.1
    assert meta["overrides"] == ["fitness.episode=0.1", "physics.slope_deg=4"]
    assert (
        cli.main(["replay", str(evolved), "--set", "physics.slope_deg=4", "--seconds", "0.1"]) == 0
    )
    assert (evolved / "replays" / f"{champions.select(evolved).key}-0.1s-slope4.rrd").is_file()
    capsys.readouterr()
    assert cli.main(["replay", str(path), "--set", "physics.slope_deg=60", "--set", "oops"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["--set: physics.slope_deg: must be < 45, got 60",
                   "--set: 'oops': expected key.path=value"]  # fmt: skip


def cfg_key(path) -> str:
    return champions.load_champion_file(path)[1].key


def test_a_champion_scored_over_trials_is_not_claimed_bit_identical(tmp_path, capsys):
    """A champion evolved with fitness.trials > 1 recorded the trials' aggregate, which no
    single replay reproduces: cpg replay says what was recorded instead of 'bit-identical:
    False' (which read as a broken replay)."""
    walker = ROOT / "experiments" / "champions" / "fig6_flat_walker.toml"
    cfg, _, _ = champions.load_champion_file(walker)
    assert cfg.fitness.trials > 1
    assert cli.main(["replay", str(walker), "--out", str(tmp_path)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "bit-identical" not in first
    assert first.endswith(
        f"recorded (the {cfg.fitness.aggregate} of {cfg.fitness.trials} perturbed trials; "
        "this replay is the unperturbed episode); 801 frames"
    ), first


def test_unused_contact_rows_are_nan_whatever_ran_before(evolved):
    """A frame's contact rows past its count are NaN, not what an earlier episode left in
    the evaluator's fields: the same champion replayed after another gives the same bytes."""
    cfg = champions.run_config(evolved)
    evaluator = champions.make_evaluator(cfg)
    a, b = (champions.select(evolved, s) for s in ("adaptive", "center_crossing"))
    first = frames.frames(cfg, a, evaluator)
    frames.frames(cfg, b, evaluator)
    again = frames.frames(cfg, a, evaluator)
    unused = np.arange(first.contact_pos.shape[1])[None, :] >= first.contact_count[:, None]
    assert np.isnan(first.contact_pos[unused]).all()
    assert first.contact_pos.tobytes() == again.contact_pos.tobytes()
