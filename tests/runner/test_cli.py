"""The cpg CLI end to end (in process and as a subprocess)."""

from __future__ import annotations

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
from runner.config.schema import load_config
from runner.experiments import EXPERIMENTS

ROOT = Path(__file__).resolve().parents[2]
GOOD = '[experiment]\nkind = "tiny"\nseed = 3\n\n[ctrnn]\nn_neurons = 4\n'


def tiny(config, rundir, progress):
    """A test-only experiment: counts, writes a file, returns results."""
    with progress.task("count", total=3) as t:
        for i in range(3):
            t.advance(1, best=0.5 * i)
    with progress.phase("write"):
        rundir.write_npz("data.npz", x=np.arange(config.ctrnn.n_neurons))
    return {"seed": config.experiment.seed, "score": float("nan"), "n": np.int64(4)}


def boom(config, rundir, progress):
    raise ValueError("bad things\nsecond line")


def interrupted(config, rundir, progress):
    raise KeyboardInterrupt


def sleepy(config, rundir, progress):
    """Signals that it started, then waits to be killed."""
    rundir.write_text("started", "")
    time.sleep(60)
    return {}


@pytest.fixture
def env(tmp_path, monkeypatch):
    """A temp cwd with good.toml and the test experiments registered."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(EXPERIMENTS, "tiny", tiny)
    monkeypatch.setitem(EXPERIMENTS, "boom", boom)
    monkeypatch.setitem(EXPERIMENTS, "interrupted", interrupted)
    (tmp_path / "good.toml").write_text(GOOD)
    return tmp_path


def manifest(d: Path) -> dict:
    return json.loads((d / "manifest.json").read_text())


def test_run_writes_a_complete_run_directory(env, capsys):
    assert cli.main(["run", "good.toml", "--out", "out", "--set", "experiment.seed=5"]) == 0
    out = env / "out"
    assert sorted(p.name for p in out.iterdir()) == [
        "config.toml",
        "data.npz",
        "manifest.json",
        "results.json",
    ]
    assert json.loads((out / "results.json").read_text()) == {"n": 4, "score": None, "seed": 5}
    m = manifest(out)
    assert m["status"] == "complete" and m["experiment"] == {
        "kind": "tiny",
        "name": "good",
        "seed": 5,
    }
    assert m["argv"] == ["cpg", "run", "good.toml", "--out", "out", "--set", "experiment.seed=5"]
    assert m["overrides"] == [{"key": "experiment.seed", "value": 5}]  # --set as data
    assert set(m["timings"]["phases_s"]) == {"count", "write"} and m["timings"]["total_s"] > 0
    resolved = load_config(out / "config.toml")
    assert resolved == load_config("good.toml", ["experiment.seed=5"])
    printed = capsys.readouterr()
    assert "count 3/3 100%" in printed.out and "best=1" in printed.out
    assert printed.out.endswith("run complete: out\n") and printed.err == ""


def test_default_run_directory(env):
    assert cli.main(["run", "good.toml", "--quiet"]) == 0
    (run,) = (env / "runs").iterdir()
    assert run.name.startswith("good-") and len(run.name) == len("good-20261213-101500")


def test_quiet_prints_nothing(env, capsys):
    assert cli.main(["run", "good.toml", "--out", "q", "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


def test_existing_run_directory_is_refused_then_forced(env, capsys):
    (env / "out").mkdir()
    (env / "out" / "old.txt").write_text("x")
    assert cli.main(["run", "good.toml", "--out", "out", "-q"]) == 2
    assert capsys.readouterr().err == (
        "cpg: out: run directory exists and is not empty (use --force to replace it)\n"
    )
    assert [p.name for p in (env / "out").iterdir()] == ["old.txt"]
    assert cli.main(["run", "good.toml", "--out", "out", "-q", "--force"]) == 0
    assert not (env / "out" / "old.txt").exists() and manifest(env / "out")["status"] == "complete"


def test_bad_input_prints_every_error_and_writes_nothing(env, capsys):
    (env / "bad.toml").write_text('[experiment]\nkind = "tiny"\n[ctrnn]\ndtt = 1\ndt = -1\n')
    code = cli.main(["run", "bad.toml", "--set", "ctrnn.adaptation=relx", "--out", "never"])
    assert code == 2
    assert capsys.readouterr() == (
        "",
        "bad.toml:4: ctrnn.dtt: unknown key (did you mean 'dt'?)\n"
        "bad.toml:5: ctrnn.dt: must be > 0, got -1\n"
        "--set: ctrnn.adaptation: unknown adaptation 'relx' (valid: literal, relax)\n",
    )
    assert cli.main(["run", "missing.toml"]) == 2
    assert capsys.readouterr().err == "missing.toml: no such file\n"
    assert sorted(p.name for p in env.iterdir()) == ["bad.toml", "good.toml"]


def test_failed_experiment(env, capsys):
    (env / "boom.toml").write_text('[experiment]\nkind = "boom"\n')
    assert cli.main(["run", "boom.toml", "--out", "b"]) == 1
    err = capsys.readouterr().err
    assert (
        err == f"cpg: run failed: ValueError: bad things (traceback in {Path('b', 'error.log')})\n"
    )
    m = manifest(env / "b")
    assert m["status"] == "failed" and m["error"] == "ValueError: bad things"
    assert "Traceback" in (env / "b" / "error.log").read_text()
    assert not (env / "b" / "results.json").exists()


def test_interrupted_experiment(env, capsys):
    (env / "int.toml").write_text('[experiment]\nkind = "interrupted"\n')
    assert cli.main(["run", "int.toml", "--out", "i", "-q"]) == 130
    assert capsys.readouterr().err == "cpg: interrupted; partial run in i\n"
    assert manifest(env / "i")["status"] == "interrupted"


def test_validate(env, capsys):
    (env / "bad.toml").write_text('[experiment]\nkind = "tiny"\nseed = -1\n')
    assert cli.main(["validate", "good.toml"]) == 0
    assert capsys.readouterr().out == "good.toml: ok\n"
    assert cli.main(["validate", "good.toml", "bad.toml"]) == 2
    assert capsys.readouterr() == (
        "good.toml: ok\n",
        "bad.toml:3: experiment.seed: must be >= 0, got -1\n",
    )


def test_a_table_the_kind_does_not_read_is_a_warning(env, capsys):
    (env / "extra.toml").write_text(
        '[experiment]\nkind = "fig1_initial_conditions"\n[ctrnn]\ndt = 0.1\n'
        "[physics]\nslope_deg = 1.0\n"
    )
    assert cli.main(["validate", "extra.toml", "--set", "fitness.episode=2"]) == 0
    assert capsys.readouterr() == (
        "extra.toml: ok\n",
        "extra.toml: warning: [physics] has no effect on experiment.kind "
        "'fig1_initial_conditions' (it reads [ctrnn], [fig1])\n"
        "extra.toml: warning: [fitness] has no effect on experiment.kind "
        "'fig1_initial_conditions' (it reads [ctrnn], [fig1])\n",
    )
    assert cli.main(["show", "extra.toml"]) == 0  # a resolved config holds every table
    (env / "resolved.toml").write_text(capsys.readouterr().out)
    assert cli.main(["validate", "resolved.toml"]) == 0
    assert capsys.readouterr().err == ""


def test_a_run_killed_before_its_first_checkpoint_resumes_from_the_start(env, capsys):
    assert cli.main(["run", "good.toml", "--out", "out", "--quiet"]) == 0
    out = env / "out"
    killed = {**manifest(out), "status": "running"}  # SIGKILL: no status written after
    (out / "manifest.json").write_text(json.dumps(killed))
    (out / "results.json").unlink()
    assert cli.main(["resume", "out"]) == 0
    assert "no checkpoint.npz yet: the run starts again" in capsys.readouterr().out
    assert json.loads((out / "results.json").read_text())["seed"] == 3
    assert manifest(out)["status"] == "complete"


def test_show_prints_resolved_config(env, capsys):
    assert cli.main(["show", "good.toml", "--set", "ctrnn.dt=0.05"]) == 0
    text = capsys.readouterr().out
    assert "dt = 0.05\n" in text and 'name = "good"\n' in text and "[[census.settings]]" in text


def test_usage_errors_and_help(env, capsys):
    assert cli.main([]) == 2
    assert "run" in capsys.readouterr().err
    assert cli.main(["frobnicate"]) == 2
    assert cli.main(["run", "--help"]) == 0
    assert "--set KEY.PATH=VALUE" in capsys.readouterr().out
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("cpg ")


def _python(args, cwd, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120, **kw
    )


def test_subprocess_python_m_runner(tmp_path):
    (tmp_path / "bad.toml").write_text(
        '[experiment]\nkind = "fig1_initial_conditions"\nseed = "x"\n'
    )
    r = _python(["-m", "runner", "validate", "bad.toml"], tmp_path)
    assert (r.returncode, r.stdout) == (2, "")
    assert r.stderr == "bad.toml:3: experiment.seed: expected an integer, got string 'x'\n"
    r = _python(["-m", "runner", "run", "bad.toml", "--set", "experiment.name=foo"], tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def _run_code(experiment: str, *args: str) -> str:
    """Python code running `cpg run t.toml --out o` with EXPERIMENTS['tiny'] = experiment."""
    return (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from runner.experiments import EXPERIMENTS\n"
        f"EXPERIMENTS['tiny'] = {experiment!r}\n"
        "from runner.cli import main\n"
        f"raise SystemExit(main(['run', 't.toml', '--out', 'o', *{list(args)!r}]))\n"
    )


def test_subprocess_run_end_to_end(tmp_path):
    # A real process (real ti.init) with the test experiment registered by path.
    (tmp_path / "t.toml").write_text(GOOD)
    r = _python(["-c", _run_code("test_cli:tiny")], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "run complete: o" in r.stdout
    assert "count: started (3 to do)" in r.stdout  # not a terminal: plain lines
    assert manifest(tmp_path / "o")["status"] == "complete"


def test_sigterm_marks_the_run_interrupted(tmp_path):
    (tmp_path / "t.toml").write_text(GOOD)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", _run_code("test_cli:sleepy", "--quiet")]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "o" / "started").exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and err == "cpg: interrupted; partial run in o\n"
    assert manifest(tmp_path / "o")["status"] == "interrupted"


def test_init_taichi_is_idempotent():
    from runner.taichi_env import init_taichi

    # The session fixture already initialised Taichi: nothing is reset.
    assert init_taichi(1) is False and init_taichi() is False


@pytest.mark.parametrize(
    "argv",
    [
        ["validate", "experiments/walker_quick.toml", "experiments/fig8_complete.toml"],
        ["show", "experiments/walker_quick.toml", "--set", "ctrnn.dt=0.05"],
        ["cluster-script", "experiments/cluster/slurm_example.toml"],
    ],
)
def test_commands_whose_output_is_data_do_not_import_taichi(argv):
    """cpg validate, show and cluster-script load configs only: no Taichi (its import and
    banner cost a second and wrote '[Taichi] version ...' into `cpg show > config.toml`);
    `show`'s stdout is exactly a TOML that loads back."""
    code = (
        "import sys; from runner import cli; status = cli.main(sys.argv[1:]); "
        "assert 'taichi' not in sys.modules, 'taichi imported'; sys.exit(status)"
    )
    env = {k: v for k, v in os.environ.items() if k != "ENABLE_TAICHI_HEADER_PRINT"}
    out = subprocess.run([sys.executable, "-c", code, *argv], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "[Taichi]" not in out.stdout + out.stderr
    if argv[0] == "show":
        from runner.config.loader import tomllib

        assert tomllib.loads(out.stdout)["experiment"]["resolved"] is True
