"""GA runs as Dask tasks (runner.cluster.client): bit-identical to the in-process evolution.

One ``LocalCluster`` of 2 workers for the module, opened as ``--scheduler local:2`` opens
it (``runner.cluster.client.open_session``), and reached by the runs through its address
(``--scheduler tcp://127.0.0.1:PORT``). Each worker process loads the toy's episode
kernel once (seconds, from the offline cache); the runs are the toy of
``tests/runner/toy.py`` with ``GENERATIONS`` generations, so that a worker can be killed
and a client interrupted while runs are out.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from runner import cli
from runner.cluster import client as cluster
from runner.cluster import worker as cluster_worker
from runner.config.schema import load_config
from runner.config.schema_execution import Execution
from runner.evolution import runs as evolution_runs
from runner.evolution.evolve import CHECKPOINT, Evolution
from runner.evolution.runs import RUNS
from runner.progress import Progress
from runner.rundir import RunDir
from tests.runner.test_evolution import _checkpoint_generation
from tests.runner.toy import toy

ROOT = Path(__file__).resolve().parents[2]
GENERATIONS = 20
TOY = toy(11, generations=GENERATIONS)  # 3 strategies x 2 runs x 6 individuals
NAMES = [f"{s}-{k:03d}" for s in ("random", "center_crossing", "adaptive") for k in range(2)]
SAME_BYTES = ["results.json", "generations.csv", "tables/table2.csv", "tables/table2.md",
              "tables/fig5.csv", "tables/mann_whitney.csv", "figures/fig5.png"]  # fmt: skip


def _load_kernel(cfg) -> None:
    """On a worker: its episode kernel loaded (what its first task would do)."""
    cluster_worker.taichi_thread().call(evolution_runs.load_kernel, cfg)


@pytest.fixture(scope="module")
def workers(tmp_path_factory):
    """The module's cluster: a Session of ``local:2``. Each worker starts loading the toy's
    kernel at once (what its first task would do), while this process runs the reference."""
    s = cluster.open_session(Execution(scheduler="local:2"))
    path = tmp_path_factory.mktemp("warm") / "toy.toml"
    path.write_text(TOY)
    cfg = load_config(path)
    warm = [s.client.submit(_load_kernel, cfg, workers=[a], pure=False) for a in s.workers]
    yield s
    s.client.cancel(warm)  # (done, or bound to a worker that a test killed)
    s.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The toy evolved in this process, every run batched: (toy file, run directory)."""
    tmp = tmp_path_factory.mktemp("reference")
    (tmp / "toy.toml").write_text(TOY)
    assert cli.main(["run", str(tmp / "toy.toml"), "--out", str(tmp / "ref"), "-q"]) == 0
    return tmp / "toy.toml", tmp / "ref"


def _run(toy_file, out: Path, *args) -> int:
    return cli.main(["run", str(toy_file), "--out", str(out), *args])


def _assert_same_results(got: Path, ref: Path) -> None:
    """Byte-identical results, tables and CSVs (per-run ones too); equal arrays."""
    for name in SAME_BYTES:
        assert (got / name).read_bytes() == (ref / name).read_bytes(), name
    header, *rows = (ref / "generations.csv").read_text().splitlines()
    for name in NAMES:  # each run's CSV: its rows of the batched generations.csv
        strategy, k = name.rsplit("-", 1)
        mine = [r for r in rows if r.startswith(f"{strategy},{int(k)},")]
        assert len(mine) == GENERATIONS
        per_run = (got / RUNS / name / "generations.csv").read_text()
        assert per_run == "\n".join([header, *mine]) + "\n", name
    for npz in (CHECKPOINT, "champions.npz"):
        with np.load(got / npz) as a, np.load(ref / npz) as b:
            assert sorted(a.files) == sorted(b.files), npz
            for key in b.files:
                np.testing.assert_array_equal(a[key], b[key], err_msg=f"{npz}: {key}")


def _tasks(run_dir: Path) -> list[dict]:
    return json.loads((run_dir / "manifest.json").read_text())["cluster"]["tasks"]


def test_two_workers_give_the_in_process_bytes(workers, reference, tmp_path, capsys):
    toy_file, ref = reference
    assert _run(toy_file, tmp_path / "dask", "--scheduler", workers.scheduler) == 0
    out = capsys.readouterr().out
    assert f"dask: scheduler {workers.scheduler}, 2 workers, no dashboard" in out
    last = [line for line in out.splitlines() if line.startswith("evolution on Dask")][-1]
    assert f"{6 * GENERATIONS}/{6 * GENERATIONS} 100%" in last
    assert "runs_done=6/6 running=0 best=" in last
    _assert_same_results(tmp_path / "dask", ref)
    tasks = _tasks(tmp_path / "dask")
    assert sorted(t["run"] for t in tasks) == sorted(NAMES)
    assert {t["resumed_from"] for t in tasks} == {0}
    # In the workers' processes, not here (which of the two took how many is Dask's call).
    assert {t["pid"] for t in tasks} <= set(workers.client.run(os.getpid).values())
    assert not (tmp_path / "dask" / cluster.ATTEMPT).exists()


def _listening(pid: int) -> set[str]:
    return {
        c.laddr.ip
        for c in psutil.Process(pid).net_connections("inet")
        if c.status == psutil.CONN_LISTEN
    }


def test_scheduler_and_workers_listen_on_loopback_only(workers):
    pids = workers.client.run(os.getpid)
    assert len(pids) == 2
    # The scheduler and the nannies live in this process (LocalCluster), the workers in
    # their own processes.
    for pid in [os.getpid(), *pids.values()]:
        ips = _listening(pid)
        assert ips and ips <= {"127.0.0.1"}, (pid, ips)
    assert workers.scheduler.startswith("tcp://127.0.0.1:")


@contextlib.contextmanager
def _sigint_raises():
    """While inside, SIGINT raises KeyboardInterrupt in this process, as in any Python
    started with SIGINT at its default. A session started as a background job of a
    non-interactive shell (``./test > log &`` in a script) inherits SIGINT ignored (POSIX),
    Python then installs no handler, and a SIGINT sent to it is lost (as the os.kill and
    the ``_thread.interrupt_main`` of this test's earlier versions were in full sessions)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def test_resume_of_an_interrupted_cluster_run_recomputes_only_unfinished_runs(
    workers, reference, tmp_path, capsys, monkeypatch
):
    """Ctrl-C of the client once 2 runs are done; then ``cpg resume``: only the others are
    computed, from their checkpoints.

    The Ctrl-C is a SIGINT to this process, which runs the client, sent as the client
    counts the second finished run (so the other runs are still out, whatever the
    machine's load). cpg's Ctrl-C of a ``cpg`` process is tested by
    test_evolution.py::test_ctrl_c_and_sigkill_then_cpg_resume_is_bit_identical."""
    toy_file, ref = reference
    out = tmp_path / "cut"
    finish = cluster._Tally.finish

    def finish_then_ctrl_c(self, w):
        added = finish(self, w)
        if self.finished == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return added

    monkeypatch.setattr(cluster._Tally, "finish", finish_then_ctrl_c)
    with _sigint_raises():
        assert _run(toy_file, out, "-q", "--scheduler", workers.scheduler) == 130
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert f"Resume with: cpg resume {out}" in err
    saved = re.search(rf"interrupted; (\d) of {len(NAMES)} runs have a checkpoint under {out} ",
                      err)  # fmt: skip
    assert saved and 2 <= int(saved.group(1)) <= len(NAMES), err
    time.sleep(0.5)  # the tasks still running stop at their next generation (ATTEMPT)
    gens = {n: _checkpoint_generation(out / RUNS / n) for n in NAMES}
    finished = {n for n, g in gens.items() if g == GENERATIONS}
    assert 2 <= len(finished) < len(NAMES), gens
    stamps = {n: (out / RUNS / n / CHECKPOINT).stat().st_mtime_ns for n in finished}
    local = tmp_path / "local"
    shutil.copytree(out, local)
    assert cli.main(["resume", str(out), "-q", "--scheduler", workers.scheduler]) == 0
    _assert_same_results(out, ref)
    assert {n: (out / RUNS / n / CHECKPOINT).stat().st_mtime_ns for n in finished} == stamps
    tasks = _tasks(out)
    assert sorted(t["run"] for t in tasks) == sorted(set(NAMES) - finished)
    assert {t["run"]: t["resumed_from"] for t in tasks} == {
        n: g for n, g in gens.items() if n not in finished
    }
    # The same state resumed in this process: the unfinished runs one by one, same bits.
    assert cli.main(["resume", str(local), "-q", "--scheduler", "local"]) == 0
    _assert_same_results(local, ref)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "toy.toml").write_text(TOY)
    address = f"tcp://127.0.0.1:{_free_port()}"
    status = _run(tmp_path / "toy.toml", tmp_path / "out", "--scheduler", address,
                  "--set", "execution.connect_timeout=1")  # fmt: skip
    assert status == 2 and not (tmp_path / "out").exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        f"--scheduler: execution.scheduler: cannot reach {address} within 1 s "
        "(is a Dask scheduler running there? --scheduler local runs here): "
    ), err


def test_a_bad_scheduler_value_names_the_file_and_key(tmp_path, capsys):
    (tmp_path / "toy.toml").write_text(TOY + '[execution]\nscheduler = "local:0"\n')
    assert _run(tmp_path / "toy.toml", tmp_path / "out") == 2
    assert not (tmp_path / "out").exists()
    lines = TOY.count("\n") + 2
    assert capsys.readouterr().err.splitlines() == [
        f"{tmp_path / 'toy.toml'}:{lines}: execution.scheduler: 'local:0' has no workers: "
        "local:N needs N >= 1"
    ]
    (tmp_path / "ok.toml").write_text(TOY)
    assert _run(tmp_path / "ok.toml", tmp_path / "out", "--scheduler", "tcp://nowhere") == 2
    assert capsys.readouterr().err.splitlines() == [
        '--scheduler: execution.scheduler: must be "local", "local:N" (N >= 1 worker '
        "processes) or \"tcp://HOST:PORT\", got 'tcp://nowhere'"
    ]


def test_execution_is_not_a_sweep_axis_and_a_kind_without_runs_runs_here(
    tmp_path, capsys, monkeypatch
):
    from runner.experiments import EXPERIMENTS

    fig9 = str(ROOT / "experiments" / "fig9_coef_activation.toml")
    assert cli.main(["validate", fig9, "--set", 'execution.scheduler=["local", "local:2"]']) == 2
    assert capsys.readouterr().err.splitlines() == ["--set: execution.scheduler: cannot be swept"]
    monkeypatch.setitem(EXPERIMENTS, "tiny", lambda cfg, rundir, progress: {"ok": 1})
    (tmp_path / "tiny.toml").write_text('[experiment]\nkind = "tiny"\n')
    assert _run(tmp_path / "tiny.toml", tmp_path / "out", "-q", "--scheduler", "local:2") == 0
    assert capsys.readouterr().err.splitlines() == [
        "--scheduler: warning: execution.scheduler has no effect on experiment.kind 'tiny' "
        "(it has no GA runs): it runs here"
    ]
    assert json.loads((tmp_path / "out" / "results.json").read_text()) == {"ok": 1}


def test_a_worker_without_the_package_is_refused(tmp_path, capsys):
    from distributed import LocalCluster

    (tmp_path / "toy.toml").write_text(TOY)
    with LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None) as lc:
        # A worker whose Python cannot import the package (as on a machine without it).
        code = ("import sys; sys.modules.update(runner=None, ctrnn=None, physics=None); "
                "from distributed.cli.dask_worker import main; main()")  # fmt: skip
        worker = subprocess.Popen(
            [
                sys.executable,
                "-c",
                code,
                lc.scheduler_address,
                "--nthreads",
                "1",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
                "--no-nanny",
            ],  # fmt: skip
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            deadline = time.monotonic() + 60
            while not lc.scheduler.workers:
                assert worker.poll() is None and time.monotonic() < deadline
                time.sleep(0.05)
            status = _run(tmp_path / "toy.toml", tmp_path / "out", "--scheduler",
                          lc.scheduler_address)  # fmt: skip
        finally:
            worker.terminate()
            worker.wait(timeout=30)
    assert status == 2 and not (tmp_path / "out").exists()
    (err,) = capsys.readouterr().err.splitlines()
    assert err.startswith("--scheduler: execution.scheduler: worker tcp://127.0.0.1:")
    assert "cannot import the cpg-biped package (install it there: pip install -e .): " in err
    assert "ImportError" in err or "ModuleNotFoundError" in err


def test_a_worker_running_other_code_is_refused(workers, tmp_path, capsys, monkeypatch):
    here = cluster_worker.describe()
    monkeypatch.setattr(cluster_worker, "describe", lambda: {**here, "code": "0" * 12})
    (tmp_path / "toy.toml").write_text(TOY)
    assert _run(tmp_path / "toy.toml", tmp_path / "out", "--scheduler", workers.scheduler) == 2
    assert not (tmp_path / "out").exists()
    (err,) = capsys.readouterr().err.splitlines()
    assert f"runs other code than this client: code {here['code']} (here 000000000000)" in err


@pytest.mark.slow  # (seconds: kept out of the default suite's 5 minutes)
def test_an_in_process_checkpoint_continues_on_the_cluster(workers, reference, tmp_path):
    """A batched checkpoint (an in-process run interrupted at generation 3) is split into
    per-run checkpoints and the workers go on from there."""
    from runner.evolution import champions

    toy_file, ref = reference
    cfg = load_config(toy_file)
    rd = RunDir.create(tmp_path / "part")
    rd.write_text("config.toml", (ref / "config.toml").read_text())
    part = Evolution(cfg, rd, Progress(quiet=True), evaluator=champions.make_evaluator(cfg))
    for _ in range(3):
        part.step()
    part.save()
    assert cli.main(["resume", str(rd.path), "-q", "--scheduler", workers.scheduler]) == 0
    _assert_same_results(rd.path, ref)
    assert {t["resumed_from"] for t in _tasks(rd.path)} == {3}


def test_a_sweep_s_points_and_runs_go_out_together(workers, tmp_path):
    """A coef sweep (paper_evolution): every point's runs are tasks; the points' and the
    top directory's results, tables and CSVs are the in-process bytes."""
    from tests.runner.test_paper_experiments import recipe

    argv = ["run", str(ROOT / "experiments" / "fig9_coef_activation.toml"),
            *recipe("fig9_coef_activation", "toy"), "--set", "analysis.replay_frames=false",
            "-q"]  # fmt: skip
    assert cli.main([*argv, "--out", str(tmp_path / "here")]) == 0
    assert cli.main([*argv, "--out", str(tmp_path / "dask"), "--scheduler", workers.scheduler]) == 0
    names = ["results.json", "generations.csv", "tables/points.csv", "tables/champions.csv",
             "tables/points.md"]  # fmt: skip
    for label in ("coef=0.005", "coef=0.01", "coef=0.1"):
        names += [f"points/{label}/{n}" for n in ("results.json", "generations.csv")]
    for name in names:
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()
    tasks = _tasks(tmp_path / "dask")
    assert len(tasks) == 3 * 2 and len({t["point"] for t in tasks}) == 3


@pytest.mark.slow  # (seconds: kept out of the default suite's 5 minutes)
def test_the_dashboard_is_on_loopback_and_printed(tmp_path, capsys, monkeypatch):
    """``execution.dashboard``: refused without bokeh (one line, exit 2); with it, served
    on 127.0.0.1 and its address printed. (bokeh is not a dependency: the scheduler then
    serves its page that asks for bokeh, at the same address.)"""
    (tmp_path / "toy.toml").write_text(TOY)
    args = ["--scheduler", "local:1", "--set", "execution.dashboard=true"]
    monkeypatch.setattr(cluster, "_has_bokeh", lambda: False)
    assert _run(tmp_path / "toy.toml", tmp_path / "out", *args) == 2
    assert not (tmp_path / "out").exists()
    assert capsys.readouterr().err.splitlines() == [
        "--set: execution.dashboard: needs bokeh (pip install bokeh), or set it false"
    ]
    monkeypatch.setattr(cluster, "_has_bokeh", lambda: True)
    with cluster.session(Execution(scheduler="local:1", dashboard=True)) as s:
        assert s.dashboard.startswith("http://127.0.0.1:") and s.dashboard.endswith("/status")
        port = int(s.dashboard.split(":")[2].split("/")[0])
        listening = {(c.laddr.ip, c.laddr.port) for c in psutil.Process().net_connections("inet")
                     if c.status == psutil.CONN_LISTEN}  # fmt: skip
        assert ("127.0.0.1", port) in listening
    assert f"dashboard {s.dashboard}" in capsys.readouterr().out


SLURM = ROOT / "experiments" / "cluster" / "slurm_example.toml"


def test_cluster_script_prints_the_job_script(tmp_path, capsys):
    assert cli.main(["cluster-script", str(SLURM), "--scheduler", "tcp://10.1.2.3:8786"]) == 0
    script = capsys.readouterr().out
    assert script.startswith("#!/usr/bin/env bash\n")
    for part in ("#SBATCH --cpus-per-task=32", "#SBATCH -t 08:00:00", "#SBATCH --exclusive",
                 "export TI_OFFLINE_CACHE_FILE_PATH=/shared/cpg-biped/taichi-cache",
                 "/shared/cpg-biped/.venv/bin/python -m distributed.cli.dask_worker "
                 "tcp://10.1.2.3:8786", "--nthreads 1", "--nworkers 32",
                 "--preload runner.cluster.worker"):  # fmt: skip
        assert part in script, part
    assert cli.main(["cluster-script", str(SLURM), "-o", str(tmp_path / "job.sh")]) == 0
    assert (tmp_path / "job.sh").read_text() == script.replace("tcp://10.1.2.3", "tcp://SCHEDULER")


def test_cluster_script_without_dask_jobqueue_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask_jobqueue", None)  # import fails, as uninstalled
    assert cli.main(["cluster-script", str(SLURM), "-o", str(tmp_path / "job.sh")]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "cpg: cluster-script: dask-jobqueue is not installed (the optional extra: "
        "pip install -e '.[cluster]')"
    ]
    assert not (tmp_path / "job.sh").exists()


# Last: the nanny restarts the killed worker, which loads the kernel again.
def test_a_killed_worker_s_run_is_retried_from_its_checkpoint(workers, reference, tmp_path):
    """SIGKILL of the worker process evolving a run, half-way: Dask runs the task again
    on a worker, from the run's last checkpoint; the results are the same bytes. (Late in
    the experiment, so that the survivor takes the retried task and the restarted worker,
    which would load the kernel again, gets none.)"""
    toy_file, ref = reference
    out = tmp_path / "killed"
    victim: dict = {}

    def kill_a_worker_mid_run():
        pids = workers.client.run(os.getpid)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = sum(_checkpoint_generation(out / RUNS / n) == GENERATIONS for n in NAMES)
            for address, keys in workers.client.processing().items():
                for name in (n for n in NAMES for k in keys if str(k).endswith(n)):
                    if done >= 3 and 3 <= _checkpoint_generation(out / RUNS / name) < 15:
                        victim.update(run=name, pid=pids[address])
                        os.kill(pids[address], signal.SIGKILL)
                        return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_a_worker_mid_run, daemon=True)
    killer.start()
    assert _run(toy_file, out, "-q", "--scheduler", workers.scheduler) == 0
    killer.join(timeout=5)
    assert victim, "no worker was killed"
    _assert_same_results(out, ref)
    retried = [t for t in _tasks(out) if t["run"] == victim["run"]]
    assert len(retried) == 1 and retried[0]["resumed_from"] >= 3, retried
    assert retried[0]["pid"] != victim["pid"]
