"""coef as a schedule over episode time, and the modulation study (beyond the paper).

Checked: bad schedules are refused with the file and key; the kernel's coef at each
step is the host rule's; a schedule acts through Eq. 4 only (a center-crossing
champion's episode is bit-identical under any coef, an adaptive one's is identical up
to the change and differs after it); the adaptive network under a step schedule
follows the float64 NumPy reference of Eq. 1-4 with coef switched at that step; the
settle and window measures on constructed step trains; the study runs end to end on
the toy body and writes its tables, figures and recordings.

The toy is ``tests/runner/test_evolution.py``'s (chain body, capacity 48): the same
compiled episode kernel.
"""

import dataclasses
import json

import numpy as np
import pytest
import taichi as ti

from ctrnn import reference
from ctrnn.api import Params, sigmoid
from ctrnn.settings import Settings
from runner import cli
from runner.config.loader import ConfigError
from runner.config.schema import dump_config, load_config
from runner.config.schema_modulation import MAX_KNOTS, CoefSchedule, constant
from runner.evolution import frames
from runner.evolution.champions import champion_toml, make_evaluator, select
from runner.evolution.episode import EpisodeSettings, func_coef_at
from runner.experiments import modulation
from tests.runner.toy import evolve, toy

TOY = toy(5, strategies='["center_crossing", "adaptive"]', runs=1, generations=2)


@pytest.fixture(scope="module")
def champions(tmp_path_factory):
    """{strategy: (config, Champion)} of a finished toy evolution, and the champion
    files written for them."""
    root = tmp_path_factory.mktemp("mod")
    cfg, run = evolve(root, TOY)
    out, files = {}, {}
    for strategy in cfg.evolution.strategies:
        champ = select(run, strategy)
        out[strategy] = (cfg, champ)
        path = root / f"{champ.strategy}.toml"
        path.write_text(champion_toml(cfg, champ))
        files[champ.strategy] = path
    return out, files


def _with_coef(cfg, coef, episode=None):
    fitness = cfg.fitness if episode is None else dataclasses.replace(cfg.fitness, episode=episode)
    return dataclasses.replace(
        cfg, ctrnn=dataclasses.replace(cfg.ctrnn, coef=coef), fitness=fitness
    )


def _frames(cfg, champ):
    evaluator = make_evaluator(cfg)
    return frames.frames(cfg, champ, evaluator)


# -- config --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "value, message",
    [
        (
            "{times = [0, 4], values = [0.3]}",
            "ctrnn.coef.values: needs one value per time (2), got 1",
        ),
        ("{times = [4, 0], values = [0.3, 0.1]}", "ctrnn.coef.times: must be increasing"),
        ("{times = [0, 4], values = [0.3, -1]}", "ctrnn.coef.values[1]: must be >= 0, got -1"),
        ("{times = [], values = []}", "ctrnn.coef.times: must not be empty"),
        ("{times = [0], values = [0.3], interpolation = 'cubic'}", "unknown interpolation 'cubic'"),
        ("{times = [0], value = [0.3]}", "ctrnn.coef.value: unknown key (did you mean 'values'?)"),
    ],
)
def test_bad_schedules_name_the_file_and_key(tmp_path, value, message):
    path = tmp_path / "bad.toml"
    path.write_text(TOY.replace('adaptation = "relax"', f'adaptation = "relax"\ncoef = {value}'))
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert f"{path}:" in str(e.value) and message in str(e.value)


def test_schedules_load_dump_and_are_refused_where_nothing_runs_an_episode(tmp_path):
    path = tmp_path / "ok.toml"
    text = 'adaptation = "relax"\ncoef = {times = [0, 0.1], values = [0.01, 0.5]}'
    path.write_text(TOY.replace('adaptation = "relax"', text))
    cfg = load_config(path)
    assert cfg.ctrnn.coef == CoefSchedule((0.0, 0.1), (0.01, 0.5), "step")
    assert cfg.ctrnn.coef0 == 0.01
    (tmp_path / "again.toml").write_text(dump_config(cfg))
    assert load_config(tmp_path / "again.toml") == cfg
    with pytest.raises(ConfigError, match="ctrnn.coef: a schedule acts in episodes only"):
        load_config(path, ["experiment.kind=fig2_noise"])
    with pytest.raises(ConfigError, match="needs one speed per knot of ctrnn.coef \\(2\\), got 1"):
        load_config(path, ["fitness.kind=speed_tracking", "fitness.target_speed=[1.0]"])
    with pytest.raises(ConfigError, match="target_speed: acts only with fitness.kind"):
        load_config(path, ["fitness.target_speed=[1.0, 2.0]"])


def test_schedule_at_and_label():
    ramp = CoefSchedule((1.0, 2.0, 4.0), (0.1, 0.3, 0.2), "linear")
    assert [ramp.at(t) for t in (0.0, 1.0, 1.5, 2.0, 3.0, 9.0)] == pytest.approx(
        [0.1, 0.1, 0.2, 0.3, 0.25, 0.2]
    )
    step = dataclasses.replace(ramp, interpolation="step")
    assert [step.at(t) for t in (0.0, 1.5, 2.0, 3.9, 4.0)] == [0.1, 0.1, 0.3, 0.3, 0.2]
    assert ramp.label() == "0.1 ~> 0.3 at 2 s ~> 0.2 at 4 s"
    assert constant(0.3).label() == "0.3"


# -- kernel --------------------------------------------------------------------------


@ti.kernel
def _coef_curve(settings: ti.template(), out: ti.template(), segment: ti.template()):
    for t in range(out.shape[0]):
        c, k = func_coef_at(settings, ti.cast(t, ti.f32))
        out[t] = c
        segment[t] = k


@pytest.mark.parametrize("interpolation", ["step", "linear"])
def test_kernel_coef_is_the_host_rule(interpolation):
    schedule = CoefSchedule((5.0, 20.0, 30.0, 61.0), (0.01, 0.3, 0.05, 0.2), interpolation)
    settings = EpisodeSettings(coef=(schedule.times, schedule.values, interpolation == "linear"))
    out, segment = ti.field(ti.f32, 80), ti.field(ti.i32, 80)
    _coef_curve(settings, out, segment)
    expect = [schedule.at(float(t)) for t in range(80)]
    np.testing.assert_allclose(out.to_numpy(), expect, rtol=1e-6, atol=1e-8)
    knots = np.array([0, 20, 30, 61])
    expect_seg = [int((t >= knots[1:]).sum()) for t in range(80)]
    np.testing.assert_array_equal(segment.to_numpy(), expect_seg)
    with pytest.raises(ValueError, match=f"1 to {MAX_KNOTS}"):
        settings.set(coef=([0.0] * (MAX_KNOTS + 1), [0.1] * (MAX_KNOTS + 1), False))


def test_a_schedule_acts_through_adaptation_only(champions):
    (by_strategy, _) = champions
    change = CoefSchedule((0.0, 0.15), (0.01, 0.8))
    for strategy, (cfg, champ) in by_strategy.items():
        base = _frames(_with_coef(cfg, constant(0.01)), champ)
        moved = _frames(_with_coef(cfg, change), champ)
        # frame t is after physics step t - 1; the step at 0.15 s is step 15
        np.testing.assert_array_equal(base.activation[:16], moved.activation[:16])
        if strategy == "adaptive":
            n = min(len(base.activation), len(moved.activation))  # the body may end apart
            assert np.abs(base.activation[17:n] - moved.activation[17:n]).max() > 1e-4
        else:
            np.testing.assert_array_equal(base.activation, moved.activation)
            np.testing.assert_array_equal(base.body_pos, moved.body_pos)


def test_adaptive_network_under_a_schedule_follows_the_numpy_reference(champions):
    (by_strategy, _) = champions
    cfg, champ = by_strategy["adaptive"]
    schedule = CoefSchedule((0.0, 0.1, 0.2), (0.01, 0.4, 0.1), "linear")
    traj = _frames(_with_coef(cfg, schedule), champ)
    n = cfg.ctrnn.n_neurons
    weight, tau, bias0 = (
        champ.weight.reshape(1, n, n),
        champ.tau.reshape(1, n),
        champ.bias0.reshape(1, n),
    )
    params = Params(weight, tau, bias0)
    y = np.zeros((1, n))
    bias = bias0.astype(np.float64)
    n_warmup, dt = cfg.fitness.warmup_steps, cfg.physics.dt

    def settings(coef):
        return Settings(dt=cfg.ctrnn.dt, coef=coef, variant="adaptive", adaptation_rule="relax")

    for k in range(n_warmup):
        y, bias = reference.step(y, bias, params, settings(schedule.at(0.0)), k)
    np.testing.assert_allclose(traj.activation[0], sigmoid(y + bias)[0], atol=2e-5)
    for t in range(len(traj.activation) - 1):
        y, bias = reference.step(y, bias, params, settings(schedule.at(t * dt)), n_warmup + t)
        np.testing.assert_allclose(traj.activation[t + 1], sigmoid(y + bias)[0], atol=1e-4)


# -- measures ------------------------------------------------------------------------


def test_settle_steps_on_a_constructed_step_train():
    # the left foot at 0, 40, 80, ...; the right at 20, 60, ... (period 40), then from
    # frame 400 a new rhythm of period 30 reached after two longer periods
    left = [0, 40, 80, 120, 160, 200, 240, 280, 320, 360, 400, 436, 470, 500, 530, 560, 590]
    right = [20, 60, 100, 140, 180, 220, 260, 300, 340, 380, 418, 453, 485, 515, 545, 575]
    steps = sorted([(t, 0) for t in left] + [(t, 1) for t in right])
    assert modulation.settle_steps(steps, 0, 400, 0.1) == 0
    # periods from 400: 40 (400), 38 (418), 36 (436), 35 (453), 34 (470), 32 (485),
    # 30 ...: the steady period is 30; within 10 % from the sixth step (485, 32) on,
    # so five steps until it settles
    assert modulation.settle_steps(steps, 400, 600, 0.1) == 5
    assert modulation.settle_steps(steps, 580, 600, 0.1) is None


def test_step_periods_pair_each_foot_with_its_own_previous_step():
    steps = [(0, 0), (10, 1), (25, 0), (40, 1), (45, 0)]
    assert modulation.step_periods(steps) == [(25, 25), (40, 30), (45, 20)]


# -- the study -----------------------------------------------------------------------


def test_modulation_study_runs_end_to_end(champions, tmp_path):
    _, files = champions
    path = tmp_path / "mod.toml"
    path.write_text(
        f"""
[experiment]
kind = "modulation"
seed = 1
[modulation]
champions = ["{files["adaptive"]}", "{files["center_crossing"]}"]
constants = [0.01, 0.3]
episode = 2.5
transient = 0.0
strip = "up"
[[modulation.schedules]]
name = "up"
coef = {{times = [0.0, 1.0], values = [0.01, 0.5]}}
target_speed = [0.0, 0.1]
"""
    )
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert [(r["champion"], r["coef"]) for r in res["constants"]] == [
        ("adaptive", 0.01),
        ("adaptive", 0.3),
        ("center_crossing", 0.01),
        ("center_crossing", 0.3),
    ]
    (up_a, up_c) = res["schedules"]
    assert [s["coef"] for s in up_a["segments"]] == [0.01, 0.5]
    assert up_a["label"] == "0.01 -> 0.5 at 1 s"
    # scored as the evolution scores it: 0 m commanded in [0, 1) s, 0.15 m in [1, 2.5) s
    assert up_a["tracking_best_m"] == pytest.approx(0.15)
    walked = [s["walked_m"] for s in up_a["segments"]]
    assert up_a["tracking_score_m"] == pytest.approx(
        max(0.0, -abs(walked[0]) + 0.15 - abs(walked[1] - 0.15))
    )
    for name in ("tables/constants.md", "tables/schedules.md", "tables/schedules.csv"):
        assert (out / name).is_file()
    for name in ("cadence_vs_coef", "transition_adaptive", "transition_center_crossing"):
        assert (out / "figures" / f"{name}.png").is_file()
    assert (out / "replays" / "adaptive__up.rrd").stat().st_size > 0
    # the control: a center-crossing champion walks the same under any coef
    c = [r for r in res["constants"] if r["champion"] == "center_crossing"]
    assert c[0]["distance_m"] == c[1]["distance_m"]


def test_a_missing_champion_file_is_refused_before_anything_is_written(tmp_path, capsys):
    path = tmp_path / "mod.toml"
    path.write_text('[experiment]\nkind = "modulation"\n[modulation]\nchampions = ["nope.toml"]\n')
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{path}" in err and "modulation.champions[0]: no such file 'nope.toml'" in err
    assert not out.exists()
