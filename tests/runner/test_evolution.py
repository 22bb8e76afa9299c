"""The evolution end to end at toy size (Sect. 6, 7.1): fused episode kernel, GA, checkpoints.

The body is the test-only "chain" model (two hinged links on a welded anchor, 2 neurons):
the same fused kernel as the bipeds', but it compiles in well under a minute. Episodes
are 0.3 s. Checked bit for bit: batch invariance of the kernel, a run's independence of
the other runs of its experiment, in-process resume, and resume after SIGKILL of a real
``cpg run`` subprocess (which also runs on another thread count).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from runner import cli
from runner.config.schema import dump_config, load_config
from runner.config.schema_modulation import CoefSchedule
from runner.evolution import champions, genome
from runner.evolution.episode import END_ERROR, END_HIGH, END_LOW, END_TIME
from runner.evolution.evolve import (
    CHECKPOINT,
    FAILED_ERRNO,
    HISTORY_COLUMNS,
    CheckpointMismatch,
    Evolution,
    expand_runs,
    network_steps,
    oscillating,
    score,
)
from runner.experiments import table2
from runner.progress import Progress
from runner.rundir import RunDir
from tests.bodies import CPG
from tests.runner.toy import toy

ROOT = Path(__file__).resolve().parents[2]
TOY = toy(7)  # tests.runner.toy: one compiled episode kernel for the runner tests


def toy_config(tmp_path, extra: str = "", name: str = "toy.toml"):
    path = tmp_path / name
    path.write_text(TOY + extra)
    return load_config(path)


def _one_thread(text: str) -> str:
    return text.replace('name = "toy"', 'name = "toy"\nthreads = 1')


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """(config, evaluator): the process's toy evaluator
    (``runner.evolution.champions.make_evaluator``, shared with the other runner tests: one
    compile)."""
    cfg = toy_config(tmp_path_factory.mktemp("toy"))
    return cfg, champions.make_evaluator(cfg)


def _networks(n: int, seed: int = 0):
    """n decoded networks cycling through the strategies, with their adapt flags."""
    rng = np.random.default_rng(seed)
    ws, taus, biases, adapt = [], [], [], []
    for k in range(n):
        name = ("random", "center_crossing", "adaptive")[k % 3]
        spec = genome.STRATEGIES[name]
        w, tau, b = genome.decode(
            spec, rng.uniform(-1, 1, (1, spec.n_genes(2))), 2, 16, 16, (0.5, 5), 3
        )
        ws.append(w), taus.append(tau), biases.append(b), adapt.append(int(name == "adaptive"))
    return np.concatenate(ws), np.concatenate(taus), np.concatenate(biases), np.array(adapt)


def _evaluate(ev, nets, index):
    w, tau, b, a = nets
    return ev.evaluate(w[index], tau[index], b[index], a[index])


def test_episode_is_batch_invariant_bit_for_bit(toy):
    _, ev = toy
    nets = _networks(60)
    full = _evaluate(ev, nets, np.arange(60))  # two launches: capacity 48
    perm = np.random.default_rng(1).permutation(60)
    shuffled = _evaluate(ev, nets, perm)
    alone = _evaluate(ev, nets, np.array([37]))
    for key in ("distance", "ended", "steps", "errno"):
        np.testing.assert_array_equal(shuffled[key], full[key][perm])
        np.testing.assert_array_equal(alone[key], full[key][[37]])
    assert np.unique(full["distance"]).size > 10  # the networks really differ
    ended = full["ended"]
    assert set(ended) <= {END_TIME, END_LOW, END_HIGH, END_ERROR}
    n_steps = ev.n_steps
    assert np.all(full["steps"][ended == END_TIME] == n_steps)
    assert np.all(full["steps"][ended != END_TIME] < n_steps + 1)
    assert (ended != END_TIME).any() and (ended == END_TIME).any()  # the band ends some


def test_height_band_of_the_base_body(toy):
    """``fitness.height_of = "base"``: the chain's welded anchor never moves, so no episode
    ends by the band, while the COM reading ends some (test above)."""
    cfg, ev = toy
    base = dataclasses.replace(cfg, fitness=dataclasses.replace(cfg.fitness, height_of="base"))
    ev.configure(base)
    try:
        res = _evaluate(ev, _networks(20), np.arange(20))
    finally:
        ev.configure(cfg)
    assert set(res["ended"]) <= {END_TIME, END_ERROR}
    assert np.all(res["steps"][res["ended"] == END_TIME] == ev.n_steps)


def test_score_rules(tmp_path):
    cfg = toy_config(tmp_path)
    result = {
        "distance": np.array([1.5, -0.4, 2.0, 0.7, 0.9]),
        "ended": np.array([END_TIME, END_TIME, END_ERROR, END_LOW, END_HIGH]),
    }
    fit, failed = score(result, cfg)
    np.testing.assert_array_equal(fit, [1.5, 0.0, 0.0, 0.7, 0.9])
    np.testing.assert_array_equal(failed, [False, False, True, False, False])
    fit, _ = score(result, _with(cfg, fitness={"on_termination": "zero"}))
    np.testing.assert_array_equal(fit, [1.5, 0.0, 0.0, 0.0, 0.0])


def test_speed_tracking_score(tmp_path):
    """Segments [0, 0.1) and [0.1, 0.3) s commanded at 1 and 2 m/s: 0.1 m and 0.4 m."""
    cfg = _with(
        toy_config(tmp_path),
        ctrnn={"coef": CoefSchedule((0.0, 0.1), (0.01, 0.02))},
        fitness={"kind": "speed_tracking", "target_speed": (1.0, 2.0)},
    )
    pad = np.zeros((3, 14))
    result = {
        "distance": np.array([0.5, 0.05, 0.3]),
        "ended": np.array([END_TIME, END_LOW, END_TIME]),
        "steps": np.array([30, 5, 30]),
        "segment_distance": np.hstack([[[0.1, 0.5], [0.05, 0.0], [0.3, 0.3]], pad]),
    }
    fit, _ = score(result, cfg)
    # followed exactly; fell in the first segment after 0.05 m (the second walks 0 of
    # 0.4 m); 0.3 m in the first segment and none in the second: 0.1 - 0.2 + 0 < 0 -> 0
    np.testing.assert_allclose(fit, [0.5, 0.05, 0.0], atol=1e-12)


def _evolve(cfg, ev, path) -> Evolution:
    evo = Evolution(cfg, RunDir.create(path), Progress(quiet=True), evaluator=ev)
    evo.run()
    return evo


def test_the_oscillation_check_is_the_network_alone_over_the_episodes_network_steps():
    """Table 2's oscillating column (Sect. 7.1) runs the network for the episode's network
    steps, ``ctrnn.net_steps`` per physics step, without the episode's node noise. Neuron
    0, driven towards saturation by neuron 1 with time constant 50, still moves at the end
    of 900 network steps (net_steps = 1) and has settled by the end of 1700 (net_steps =
    2); a network at rest stays at rest, though the profile's noise would move it."""
    cfg = load_config(ROOT / "experiments" / "walker_quick.toml", ["ctrnn.net_steps=2"])
    assert cfg.ctrnn.noise_variance == 1e-4  # the robust profile's node noise
    n = cfg.ctrnn.n_neurons
    weight, tau, bias = np.zeros((2, n, n)), np.ones((2, n)), np.zeros((2, n))
    weight[0, 0, 1], tau[0, 0], bias[0, :2] = 16.0, 50.0, (-8.0, 16.0)  # 0: the transient
    once = dataclasses.replace(cfg, ctrnn=dataclasses.replace(cfg.ctrnn, net_steps=1))
    assert (network_steps(once), network_steps(cfg)) == (900, 1700)
    assert list(oscillating(once, "random", weight, tau, bias)) == [True, False]
    assert list(oscillating(cfg, "random", weight, tau, bias)) == [False, False]


def test_toy_evolution_outputs_and_elitism(toy, tmp_path):
    cfg, ev = toy
    evo = _evolve(cfg, ev, tmp_path / "run")
    best = evo.history[:, :, 0]
    assert np.all(np.diff(best, axis=1) >= 0)  # elitism with deterministic fitness
    assert np.all(evo.history[:, :, 1] <= best)
    results = table2.report(evo.rundir, evo, Progress(quiet=True))
    assert set(results["strategies"]) == {"random", "center_crossing", "adaptive"}
    for v in results["strategies"].values():
        assert v["runs"] == 2 and {"best_mean", "best_std", "average_mean", "average_std"} <= set(v)
    d = tmp_path / "run"
    for name in ("generations.csv", "champions.npz", "checkpoint.npz", "tables/table2.md",
                 "tables/table2.csv", "tables/fig5.csv", "figures/fig5.png"):  # fmt: skip
        assert (d / name).is_file(), name
    assert len((d / "generations.csv").read_text().splitlines()) == 1 + 6 * 4
    with np.load(d / "champions.npz") as champs:
        assert champs["adaptive_001_final_genome"].shape == (1, 6)
        assert champs["random_000_generation_weight"].shape == (4, 2, 2)
    assert "| adaptive |" in (d / "tables/table2.md").read_text()


def test_a_run_does_not_depend_on_the_other_runs(toy, tmp_path):
    cfg, ev = toy
    full = _evolve(cfg, ev, tmp_path / "all")
    evo = dataclasses.replace(cfg.evolution, strategies=("adaptive",), runs=1)
    alone = _evolve(dataclasses.replace(cfg, evolution=evo), ev, tmp_path / "one")
    k = next(r.index for r in expand_runs(cfg) if r.name == "adaptive-000")
    np.testing.assert_array_equal(alone.history[0], full.history[k])
    np.testing.assert_array_equal(alone.states[0].genomes, full.states[k].genomes)


def test_resume_in_process_is_bit_identical(toy, tmp_path):
    cfg, ev = toy
    reference = _evolve(cfg, ev, tmp_path / "ref")
    part = Evolution(cfg, RunDir.create(tmp_path / "part"), Progress(quiet=True), evaluator=ev)
    part.step()
    part.save()  # "killed" after generation 1
    resumed = Evolution(cfg, RunDir(tmp_path / "part"), Progress(quiet=True), evaluator=ev)
    resumed.run()
    assert resumed.generation == 4
    ref_arrays, res_arrays = reference.checkpoint_arrays(), resumed.checkpoint_arrays()
    assert ref_arrays.keys() == res_arrays.keys()
    for key in ref_arrays:
        np.testing.assert_array_equal(res_arrays[key], ref_arrays[key], err_msg=key)


def test_a_checkpoint_of_an_older_schema_resumes_another_config_does_not(toy, tmp_path):
    """A key added to the schema since the checkpoint (its default) is the same config;
    a changed value is another and is refused."""
    cfg, ev = toy
    part = Evolution(cfg, RunDir.create(tmp_path / "part"), Progress(quiet=True), evaluator=ev)
    part.step()
    arrays = part.checkpoint_arrays()
    older = "\n".join(
        line for line in part.config_text.splitlines() if not line.startswith("net_steps =")
    )
    assert older != part.config_text
    part.rundir.write_npz(CHECKPOINT, **{**arrays, "config": np.array(older)})
    resumed = Evolution(cfg, RunDir(tmp_path / "part"), Progress(quiet=True), evaluator=ev)
    assert resumed.load() and resumed.generation == 1
    other = part.config_text.replace("population = 6", "population = 7")
    part.rundir.write_npz(CHECKPOINT, **{**arrays, "config": np.array(other)})
    with pytest.raises(CheckpointMismatch, match="written under another config"):
        Evolution(cfg, RunDir(tmp_path / "part"), Progress(quiet=True), evaluator=ev).load()


# ``[sys.executable, *SIGINT_DEFAULT, *argv]`` runs ``argv`` with SIGINT at its default.
# A background job of a non-interactive shell (``./test > log &`` in a script) inherits
# SIGINT ignored (POSIX), and so would every process this session starts; a Python
# started so installs no KeyboardInterrupt handler, and a Ctrl-C of ``cpg`` is then lost.
# A wrapper resets it before exec, not ``preexec_fn``: the session has threads (Dask,
# tests/warm), and a preexec_fn may deadlock then (subprocess's documentation).
SIGINT_DEFAULT = (
    "-c",
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
    "os.execv(sys.argv[1], sys.argv[1:])",
)


def _cpg(*args, cwd):
    """A ``cpg`` process as a user's shell starts it: SIGINT at its default."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, *SIGINT_DEFAULT, sys.executable, *CPG, *args]
    return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _checkpoint_generation(path: Path) -> int:
    try:
        with np.load(path / CHECKPOINT) as data:
            return int(data["generation"])
    except (OSError, KeyError, ValueError, EOFError):
        return 0


def _interrupt_at(proc, out: Path, generation: int, sig) -> int:
    """Send ``sig`` once the checkpoint reaches ``generation``; the generation it held."""
    deadline = time.monotonic() + 900  # a cold compile on a loaded machine takes minutes
    while _checkpoint_generation(out) < generation and proc.poll() is None:
        assert time.monotonic() < deadline, "no checkpoint in time"
        time.sleep(0.01)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return _checkpoint_generation(out), proc.returncode, err.decode()


def test_ctrl_c_and_sigkill_then_cpg_resume_is_bit_identical(toy, tmp_path):
    """A real ``cpg run`` (1 thread) interrupted by Ctrl-C, resumed, killed by SIGKILL,
    resumed again: the same bits as an uninterrupted in-process run (2 threads)."""
    _, ev = toy
    longer = TOY.replace("generations = 4", "generations = 40").replace("seed = 7", "seed = 8")
    (tmp_path / "long.toml").write_text(_one_thread(longer))
    cfg = load_config(tmp_path / "long.toml")
    out = tmp_path / "cut"
    same = ["--set", "evolution.elite=1"]  # the default: its value, kept as the run's data
    proc = _cpg("run", str(tmp_path / "long.toml"), "--out", str(out), *same, cwd=tmp_path)
    at, rc, err = _interrupt_at(proc, out, 3, signal.SIGINT)
    assert rc == 130 and 3 <= at < 40, err
    assert f"Resume with: cpg resume {out}" in err
    proc = _cpg("resume", str(out), "--quiet", cwd=tmp_path)
    at2, rc, err = _interrupt_at(proc, out, at + 5, signal.SIGKILL)
    assert rc == -signal.SIGKILL and at + 5 <= at2 < 40, err
    resumed = _cpg("resume", str(out), "--quiet", cwd=tmp_path)
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err.decode()
    reference = Evolution(
        dataclasses.replace(cfg, experiment=dataclasses.replace(cfg.experiment, threads=0)),
        RunDir.create(tmp_path / "ref"),
        Progress(quiet=True),
        evaluator=ev,
    )
    reference.run()
    with np.load(out / CHECKPOINT) as data:
        assert int(data["generation"]) == 40
        np.testing.assert_array_equal(data["history"], reference.history)
        for r in reference.runs:
            genomes = reference.states[r.index].genomes
            np.testing.assert_array_equal(data[f"r{r.index}_genomes"], genomes)
            np.testing.assert_array_equal(
                data[f"r{r.index}_champions"], reference.champions[r.index]
            )
    assert (out / "results.json").is_file()
    manifest = json.loads((out / "manifest.json").read_text())
    previous = manifest["previous_manifests"]
    assert [m["status"] for m in previous] == ["interrupted", "running"]  # Ctrl-C, SIGKILL
    assert manifest["overrides"] == [{"key": "evolution.elite", "value": 1}]  # kept by resume


@pytest.mark.parametrize("cut", [0, 2])
def test_a_ctrl_c_says_what_checkpoint_is_on_disk(toy, tmp_path, capsys, monkeypatch, cut):
    """Ctrl-C in generation ``cut`` (0: before any checkpoint) of a ``cpg run``: the line
    names the checkpoint that is there, or says there is none; ``cpg resume`` finishes."""
    toy_config(tmp_path)  # writes toy.toml
    out = tmp_path / "cut"
    step = Evolution.step

    def step_or_ctrl_c(self):
        if self.generation == cut:
            raise KeyboardInterrupt  # what Python's SIGINT handler raises
        return step(self)

    monkeypatch.setattr(Evolution, "step", step_or_ctrl_c)
    assert cli.main(["run", str(tmp_path / "toy.toml"), "--out", str(out), "-q"]) == 130
    monkeypatch.undo()
    said = {
        0: f"interrupted before the first checkpoint: no checkpoint.npz in {out} yet (0 of 4 "
        f"generations saved). Resume with: cpg resume {out} (it starts again from generation 0)",
        2: f"interrupted; checkpoint at generation 2 of 4 saved in {out / CHECKPOINT}. "
        f"Resume with: cpg resume {out}",
    }
    assert capsys.readouterr().err.splitlines() == [
        said[cut],
        f"cpg: interrupted; partial run in {out}",
    ]
    assert (out / CHECKPOINT).is_file() == (cut > 0)
    assert cli.main(["resume", str(out), "-q"]) == 0
    assert _checkpoint_generation(out) == 4


def _with(cfg, **tables):
    """``cfg`` with some of its tables' fields replaced: ``_with(cfg, ctrnn={"coef": 0.1})``."""
    return dataclasses.replace(
        cfg, **{t: dataclasses.replace(getattr(cfg, t), **v) for t, v in tables.items()}
    )


def _under(ev, cfg, nets, index):
    """Results of ``nets[index]`` under ``cfg`` on the shared evaluator (restored after)."""
    base = ev.cfg
    ev.configure(cfg)
    try:
        return _evaluate(ev, nets, index)
    finally:
        ev.configure(base)


def test_launch_length_does_not_change_results(toy, monkeypatch):
    """An episode cut into launches of 7 steps equals one of 100-step launches, bit for bit
    (the state between launches lives in the fields)."""
    from runner.evolution import episode

    _, ev = toy
    nets = _networks(24, seed=3)
    whole = _evaluate(ev, nets, np.arange(24))
    monkeypatch.setattr(episode, "LAUNCH_STEPS", 7)
    cut = _evaluate(ev, nets, np.arange(24))
    for key in ("distance", "ended", "steps", "errno"):
        np.testing.assert_array_equal(cut[key], whole[key])


def test_node_noise_acts_and_is_keyed_by_genome(toy):
    """ctrnn.noise_variance reaches the evolution's episodes; the noise of a network depends
    on its parameters, not its slot, so the batch invariance holds under noise too."""
    cfg, ev = toy
    nets = _networks(30, seed=4)
    quiet = _evaluate(ev, nets, np.arange(30))
    noisy_cfg = _with(cfg, ctrnn={"noise_variance": 0.05})
    noisy = _under(ev, noisy_cfg, nets, np.arange(30))
    perm = np.random.default_rng(2).permutation(30)
    shuffled = _under(ev, noisy_cfg, nets, perm)
    assert not np.array_equal(noisy["distance"], quiet["distance"])
    np.testing.assert_array_equal(shuffled["distance"], noisy["distance"][perm])


@pytest.mark.parametrize(
    "tables",
    [
        {"ctrnn": {"net_steps": 2}},
        {"coupling": {"mapping": "spring"}},
        {"coupling": {"mapping": "servo"}},
        {"coupling": {"mapping": "servo_stand"}},
        {"coupling": {"max_velocity": 3.0}},
        {"fitness": {"height_hi": 1.01}},
    ],
    ids=lambda t: ",".join(f"{k}.{f}" for k, v in t.items() for f in v),
)
def test_episode_keys_change_the_episodes(toy, tables):
    cfg, ev = toy
    nets = _networks(24, seed=5)
    base = _evaluate(ev, nets, np.arange(24))
    changed = _under(ev, _with(cfg, **tables), nets, np.arange(24))
    assert not (
        np.array_equal(changed["distance"], base["distance"])
        and np.array_equal(changed["steps"], base["steps"])
    )
    assert not (changed["errno"] != 0).all()


def _fresh_process(cfg, nets, index, tmp: Path) -> dict:
    """``nets[index]`` evaluated by a new ``Evaluator(cfg)`` in a new process (its first
    allocation: it loads the toy's cached kernel, ``tests/warm.py``)."""
    w, tau, b, a = nets
    np.savez(tmp / "nets.npz", w=w[index], tau=tau[index], b=b[index], a=a[index])
    (tmp / "cfg.toml").write_text(dump_config(cfg))
    code = (
        "import sys, numpy as np, tests.bodies\n"
        "from runner.taichi_env import init_taichi\n"
        "from runner.config.schema import load_config\n"
        "from runner.evolution.evaluator import Evaluator\n"
        "init_taichi(quiet=True)\n"
        "cfg = load_config('cfg.toml')\n"
        "n = np.load('nets.npz')\n"
        "ev = Evaluator(cfg, cfg.evolution.batch_bipeds)\n"
        "r = ev.evaluate(n['w'], n['tau'], n['b'], n['a'])\n"
        "np.savez('out.npz', **r)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp, env=env, capture_output=True)
    assert r.returncode == 0, r.stderr.decode()
    with np.load(tmp / "out.npz") as data:
        return {k: data[k] for k in data.files}


def test_another_physics_table_of_the_same_body_needs_no_new_evaluator(toy, tmp_path):
    """configure() takes a heavier body into the compiled fields: the results equal a fresh
    evaluator's (in a fresh process), bit for bit."""
    cfg, ev = toy
    heavy = _with(cfg, physics={"mass_scale": 2.0, "armature": 0.001})
    assert ev.accepts(heavy)
    nets = _networks(12, seed=6)
    reused = _under(ev, heavy, nets, np.arange(12))
    fresh = _fresh_process(heavy, nets, np.arange(12), tmp_path)
    for key in ("distance", "ended", "steps"):
        np.testing.assert_array_equal(reused[key], fresh[key])
    base = _evaluate(ev, nets, np.arange(12))
    assert not np.array_equal(base["distance"], reused["distance"])
    assert not ev.accepts(_with(cfg, physics={"biped": "chain3"}))


class _FailingEvaluator:
    """Every fifth biped ends ok, the others with physics error code (slot % 5)."""

    n_steps = 30

    def __init__(self):
        from physics.model import build_model

        self.model = build_model("chain", chain_links=2)

    def configure(self, cfg) -> None:
        pass

    def noise(self, variance: float):
        return contextlib.nullcontext()

    def evaluate(self, weight, tau, bias0, adapt, sensor_weight=None, coef_gain=None, draws=None,
                 bodies=None):  # fmt: skip
        b = len(weight)
        errno = np.arange(b) % 5
        return {
            "distance": np.linspace(0.1, 1.0, b),
            "ended": np.where(errno > 0, END_ERROR, END_TIME),
            "steps": np.full(b, self.n_steps),
            "errno": errno,
            "segment_distance": np.zeros((b, 16)),
        }


def test_failed_evaluations_are_counted_per_error_code(toy, tmp_path):
    cfg, _ = toy
    evo = Evolution(cfg, RunDir.create(tmp_path / "f"), Progress(quiet=True), _FailingEvaluator())
    evo.step()
    evo.save()
    pop = cfg.evolution.population
    cols = {name: k for k, name in enumerate(HISTORY_COLUMNS)}
    for r in evo.runs:
        errno = np.arange(r.index * pop, (r.index + 1) * pop) % 5
        row = evo.history[r.index, 0]
        for code, name in zip(
            FAILED_ERRNO, ("nan", "velocity", "position", "contacts"), strict=True
        ):
            assert row[cols[f"failed_{name}"]] == (errno == code).sum(), (r.name, name)
        assert row[cols["failed"]] == (errno > 0).sum()
    header = (tmp_path / "f/generations.csv").read_text().splitlines()[0]
    assert "failed_velocity" in header and "failed_contacts" in header
