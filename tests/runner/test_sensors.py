"""Sensory feedback (runner.config.schema_sensors, runner.evolution.episode.func_sensors) and
the feedback experiment.

The readings are checked against the body's state on the real simple biped (a small
test kernel around ``func_sensors``); the closed loop against the open loop on the toy
chain (the runner tests' compiled episode kernel): zero sensor weights and a zero slope
change nothing, bit for bit; a weight on a nonzero reading or a surface gain on a slope
changes the episode; evolved sensor weights are saved with the champion and replay to
its recorded fitness.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

from physics.model import build_model
from runner import cli, saved
from runner.config.loader import ConfigError
from runner.config.schema import load_config
from runner.config.schema_sensors import MAX_SENSORS, SENSORS, Sensors
from runner.evolution import champions, episode
from runner.evolution.episode import EpisodeSettings, func_sensors
from tests.runner.toy import KERNEL_TABLES, evolve, toy

SLOPE_RAD = np.deg2rad(8.6)


# -- config -----------------------------------------------------------------------------


def _errors(write, sensors: str, physics: str = "") -> str:
    text = toy(1) + f"\n[sensors]\n{sensors}\n"
    if physics:
        text = text.replace('biped = "chain"', physics)
    with pytest.raises(ConfigError) as e:
        load_config(write(text))
    return "\n".join(e.value.messages)


def test_a_wiring_that_does_not_fit_the_network_is_an_error(write):
    msg = _errors(write, 'inputs = ["slope"]\nneurons = [[0, 5]]')
    assert "sensors.neurons[0]" in msg and "[5] do not exist" in msg and "n_neurons = 2" in msg
    msg = _errors(write, 'inputs = ["slope", "pitch"]\nneurons = [[0]]')
    assert "sensors.neurons" in msg and "one entry per input (2), got 1" in msg
    assert "need a body with feet" in _errors(write, 'inputs = ["contact_left"]')
    assert "unknown inputs 'lidar'" in _errors(write, 'inputs = ["lidar"]')


def test_gene_layout():
    s = Sensors(inputs=("pitch", "slope"), neurons=((0, 2), (1,)), evolve_coef_gain=True)
    assert s.wiring(3) == [(0, 2), (2, 2), (1, 4)] and s.n_genes(3) == 4
    weight, gain = s.decode(np.array([[0.5, -1.0, 0.25, 0.5]]), 3)
    assert weight.shape == (1, 3, MAX_SENSORS)
    assert weight[0, 0, SENSORS.index("pitch")] == 8.0 and weight[0, 1, 4] == 4.0
    assert weight[0, 2, 2] == -16.0 and np.count_nonzero(weight) == 3
    assert gain[0] == 0.5 * s.coef_gain_range
    assert Sensors().n_genes(6) == 0 and not Sensors().acts


# -- the readings on the simple biped ---------------------------------------------------


def _reader():
    """A kernel around ``func_sensors``: the readings and the raw slope into ``out`` [n,
    MAX_SENSORS + 1]. A new one compiles on first use with the ``SENSORS`` that
    ``runner.evolution.episode`` holds then."""

    @ti.kernel
    def read(
        model: ti.template(),
        state: ti.template(),
        params: ti.template(),
        es: ti.template(),
        out: ti.types.ndarray(),
    ):
        for i_e in range(out.shape[0]):
            com = state.xcom[i_e, 0]
            sensed, slope = func_sensors(model, state, params, i_e, com, es)
            for k in ti.static(range(MAX_SENSORS)):
                out[i_e, k] = sensed[k]
            out[i_e, MAX_SENSORS] = slope

    return read


_kernel_read = _reader()


@pytest.fixture(scope="module")
def feet():
    """Episode settings with the simple biped's feet and unit scales."""
    names = list(build_model("simple").body_name)
    return EpisodeSettings(
        sensor_scale=np.ones(MAX_SENSORS),
        foot_left=names.index("left_foot"),
        foot_right=names.index("right_foot"),
    )


def _read(sim, es) -> np.ndarray:
    sim.body_pos()  # forward kinematics of the current state
    out = np.zeros((sim.n_envs, MAX_SENSORS + 1))
    _kernel_read(sim.model, sim.state, sim.params, es, out)
    return out


def test_readings_follow_the_body(simple, feet):
    """On the 8.6 degree slope: pitch and pitch rate of the base as set, the slope; no
    contact before a step; after one, feet in contact except for the bipeds in the air."""
    sim, es, n = simple, feet, simple.n_envs
    m = sim.model_np
    sim.configure(slope_deg=8.6)
    pos, _, q = m.standing_pose(8.6)
    pitch = np.linspace(-0.2, 0.2, n)
    quats = np.stack([[np.cos(a / 2), 0.0, np.sin(a / 2), 0.0] for a in pitch])
    qvel = np.zeros((n, m.n_dofs))
    qvel[:, 4] = np.linspace(-1.5, 0.5, n)  # about +y (the base's angular DoFs are 3..5)
    base = np.tile(pos, (n, 1))
    air = np.arange(n) % 3 == 2
    base[air, 2] += 0.5  # every third biped in the air
    sim.reset(base_pos=base, base_quat=quats, joint_q=q, qvel=qvel)
    before = _read(sim, es)
    assert np.all(before[:, :2] == 0.0)  # no contacts detected before a step
    np.testing.assert_allclose(before[:, 2], pitch, atol=1e-6)
    np.testing.assert_allclose(before[:, 3], qvel[:, 4], atol=1e-6)
    np.testing.assert_allclose(before[:, 5], SLOPE_RAD, atol=1e-6)
    np.testing.assert_allclose(before[:, 4], SLOPE_RAD, atol=1e-6)  # scale 1
    sim.reset(base_pos=base, joint_q=q)
    sim.set_motors(np.zeros((n, m.n_joints)))
    sim.step(1)
    after = _read(sim, es)
    assert np.all(after[~air, :2] == 1.0) and np.all(after[air, :2] == 0.0)


def test_the_readings_are_laid_out_in_the_order_of_sensors(simple, feet, monkeypatch):
    """The kernel places each reading where ``SENSORS`` names it (the sensor weights and
    scales follow that order): under the reversed order every reading moves with its name."""
    sim, es, n = simple, feet, simple.n_envs
    m = sim.model_np
    pos, _, q = m.standing_pose(0.0)
    pitch = np.linspace(-0.2, 0.2, n)
    quats = np.stack([[np.cos(a / 2), 0.0, np.sin(a / 2), 0.0] for a in pitch])
    qvel = np.zeros((n, m.n_dofs))
    qvel[:, 4] = np.linspace(-1.5, 0.5, n)
    sim.configure(slope_deg=8.6)
    sim.reset(base_pos=np.tile(pos, (n, 1)), base_quat=quats, joint_q=q, qvel=qvel)
    sim.body_pos()
    as_declared = np.zeros((n, MAX_SENSORS + 1))
    _reader()(sim.model, sim.state, sim.params, es, as_declared)
    reversed_order = SENSORS[::-1]
    monkeypatch.setattr(episode, "SENSORS", reversed_order)
    as_reversed = np.zeros((n, MAX_SENSORS + 1))
    _reader()(sim.model, sim.state, sim.params, es, as_reversed)
    for name in SENSORS:
        k, j = SENSORS.index(name), reversed_order.index(name)
        assert np.array_equal(as_reversed[:, j], as_declared[:, k]), name
    assert not np.array_equal(as_reversed, as_declared)  # the readings differ


# -- closed loop against open loop on the toy chain -------------------------------------


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """The toy's evaluator and a batch of random adaptive networks."""
    path = tmp_path_factory.mktemp("chain") / "toy.toml"
    path.write_text(toy(5))
    cfg = load_config(path)
    evaluator = champions.make_evaluator(cfg)
    rng = np.random.default_rng(3)
    b, n = 6, cfg.ctrnn.n_neurons
    nets = (
        rng.uniform(-8, 8, (b, n, n)),
        rng.uniform(0.5, 5, (b, n)),
        rng.uniform(-8, 8, (b, n)),
        np.ones(b, dtype=int),
    )
    return cfg, evaluator, nets


def _run(cfg, evaluator, nets, sensor_weight=None, coef_gain=None):
    evaluator.configure(cfg)
    return evaluator.evaluate(*nets, sensor_weight, coef_gain)


def _with(cfg, slope=0.0, **sensors):
    return dataclasses.replace(
        cfg,
        physics=dataclasses.replace(cfg.physics, slope_deg=slope),
        ctrnn=dataclasses.replace(cfg.ctrnn, coef=0.05),
        sensors=Sensors(**sensors),
    )


def test_zero_weights_and_a_flat_ground_are_the_open_loop_bit_for_bit(chain):
    cfg, evaluator, nets = chain
    b, n = len(nets[0]), cfg.ctrnn.n_neurons
    open_loop = _run(_with(cfg, 8.6), evaluator, nets)
    closed = _run(
        _with(cfg, 8.6, inputs=("slope",)), evaluator, nets, np.zeros((b, n, MAX_SENSORS))
    )
    assert np.array_equal(open_loop["distance"], closed["distance"])
    flat = _run(_with(cfg), evaluator, nets)
    surface_on_flat = _run(_with(cfg, coef_slope_gain=1.0), evaluator, nets, None, np.ones(b))
    assert np.array_equal(flat["distance"], surface_on_flat["distance"])


def test_a_sensed_slope_changes_the_episode(chain):
    cfg, evaluator, nets = chain
    b, n = len(nets[0]), cfg.ctrnn.n_neurons
    open_loop = _run(_with(cfg, 8.6), evaluator, nets)
    weight = np.zeros((b, n, MAX_SENSORS))
    weight[:, :, SENSORS.index("slope")] = 4.0
    sensory = _run(_with(cfg, 8.6, inputs=("slope",)), evaluator, nets, weight)
    surface = _run(_with(cfg, 8.6, coef_slope_gain=1.0), evaluator, nets, None, np.ones(b))
    assert not np.array_equal(open_loop["distance"], sensory["distance"])
    assert not np.array_equal(open_loop["distance"], surface["distance"])


def test_evolved_sensor_weights_replay_to_the_recorded_fitness(tmp_path):
    text = toy(7, strategies='["adaptive"]', generations=2).replace(
        "[physics]", "[physics]\nslope_deg = 8.6"
    )
    text += '\n[sensors]\ninputs = ["slope", "pitch"]\nevolve_coef_gain = true\n'
    cfg, run_dir = evolve(tmp_path, text)
    arrays = saved.champions(run_dir)["adaptive_000"]
    assert arrays["final_genome"].shape[1] == 2 * 2 + 2 + 2 * 2 + 1
    champ = champions.select(run_dir, "adaptive", 0)
    assert champ.sensor_weight.shape == (2, MAX_SENSORS) and champ.coef_gain != 0.0
    fitness, _ = champions.evaluate(cfg, champ)
    assert fitness == champ.fitness
    path = tmp_path / "champ.toml"
    path.write_text(champions.champion_toml(cfg, champ))
    _, loaded, _ = champions.load_champion_file(path)
    assert np.array_equal(loaded.sensor_weight, champ.sensor_weight)
    assert champions.evaluate(cfg, loaded)[0] == fitness


# -- the feedback experiment -------------------------------------------------------------


FEEDBACK = (
    '[experiment]\nkind = "feedback"\nname = "fb"\nseed = 3\n'
    '[ctrnn]\nn_neurons = 2\nadaptation = "relax"\n'
    '[evolution]\nstrategies = ["adaptive"]\nruns = 3\npopulation = 6\ngenerations = 2\n'
    "batch_bipeds = 48\nmutation_probability = 0.5\n"
    + KERNEL_TABLES
    + '[sensors]\ninputs = ["slope"]\nevolve_coef_gain = true\n'
    '[feedback]\ncontrollers = ["open_loop", "sensory", "surface"]\n'
    'tests = ["flat", "transition", "mass2"]\n'
)


def test_feedback_experiment_writes_its_tables_and_replays(write, capsys):
    assert cli.main(["run", write(FEEDBACK), "--quiet", "--out", "runs/fb"]) == 0
    res = saved.results(Path("runs/fb"))
    assert set(res["controllers"]) == {"open_loop", "sensory", "surface"}
    assert len(res["champions"]) == 3 * 3 * 3  # controllers x runs x conditions
    assert len(res["tests"]) == 2 * 3  # the closed-loop controllers x conditions
    for name in ("feedback.md", "feedback_tests.md", "feedback.csv", "champions.csv"):
        assert (Path("runs/fb/tables") / name).is_file(), name
    assert Path("runs/fb/figures/feedback_distance.png").is_file()
    for controller in res["controllers"]:
        assert Path(f"runs/fb/replays/{controller}__transition.rrd").is_file()
    for controller in res["controllers"]:  # a point's config loads again (cpg replay POINT)
        point = Path(f"runs/fb/points/controller={controller}")
        assert champions.run_config(point).feedback.controllers == (controller,)
    flat = {r["controller"]: r for r in res["champions"] if r["condition"] == "flat"}
    assert flat["open_loop"]["coef_gain"] == 0.0 and flat["surface"]["coef_gain"] != 0.0


def test_feedback_controllers_need_their_sensors(write, capsys):
    text = FEEDBACK.replace('inputs = ["slope"]\nevolve_coef_gain = true\n', "")
    assert cli.main(["run", write(text), "--quiet", "--out", "runs/bad"]) == 2
    err = capsys.readouterr().err
    assert "feedback.controllers: 'sensory' needs sensors.inputs" in err
    assert not Path("runs/bad").exists()
