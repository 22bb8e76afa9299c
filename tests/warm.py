"""Subprocesses the test session starts at once and runs beside its own tests: the
warm-ups of the toy's episode kernel, and the runs at another thread count or batch size.

Why (measured, bench/RESULTS.md "Compile"): most of a cold session is Taichi compiling
kernels, and Taichi compiles a kernel on one thread. The processes a test starts
compile their own kernels: a process reads the offline cache's index only when it starts,
and Taichi writes the cache only when a process exits. So the subprocesses the tests need
run from the session's start, in ``LANES`` lanes beside the session, and a test only
collects the output (``output``); such tests run at the session's end (``reorder``). Each
job is registered by name (``job``) with the test node ids that want it; ``start`` runs
those that a collected test wants, in the order the session reaches them.

The warm-up jobs: the runner tests start processes that evaluate the toy (``cpg run``
subprocesses, a fresh process that builds its own evaluator, Dask workers at one thread).
A cached kernel's key holds the ids of the SNode trees of its fields and the thread count,
so ``python -m tests.warm`` allocates the toy's evaluator first, as those processes do,
runs one episode (the compile) and exits (the cache is written), at every core and at
one thread. The runner tests wait for both (``tests/runner/conftest.py``). When a warm-up
fails, the processes compile for themselves (slower, same results), and it is reported.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Lanes: one per core. The session compiles on one core too, but it mostly waits.
LANES = os.cpu_count() or 1
# The session runs at every core (runner.taichi_env.init_taichi(0)); a thread-count check
# compares it with a subprocess at another count.
OTHER_THREADS = 2 if (os.cpu_count() or 1) == 1 else 1
JOB_TIMEOUT_S = 1800  # a job is a compile or two and a short run: minutes, even cold


@dataclass
class _Job:
    argv: list[str]
    wanted_by: tuple[str, ...]  # node-id prefixes of the tests that use its output
    last: bool  # those tests run at the session's end (``reorder``)
    env: dict = field(default_factory=dict)  # environment variables besides the session's
    done: threading.Event = field(default_factory=threading.Event)
    started: bool = False
    returncode: int | None = None
    stdout: str = ""
    stderr: str = ""

    def run(self) -> None:
        env = {**os.environ, "PYTHONPATH": str(ROOT), "ENABLE_TAICHI_HEADER_PRINT": "0",
               **self.env}  # fmt: skip
        try:
            r = subprocess.run(self.argv, cwd=ROOT, env=env, capture_output=True, text=True,
                               timeout=JOB_TIMEOUT_S)  # fmt: skip
            self.returncode, self.stdout, self.stderr = r.returncode, r.stdout, r.stderr
        except subprocess.TimeoutExpired:
            self.returncode, self.stderr = -1, f"timed out after {JOB_TIMEOUT_S} s"
        finally:
            self.done.set()


_JOBS: dict[str, _Job] = {}
_LOCK = threading.Lock()


def job(
    name: str, argv: list[str], *wanted_by: str, last: bool = True, env: dict | None = None
) -> None:
    """Register the subprocess ``argv`` (run in the repository root, with ``env`` added to
    the environment) as ``name``, wanted by the tests whose node ids start with one of
    ``wanted_by``; with ``last``, those tests read its output (``output``) and run at the
    session's end (``reorder``). Test modules call this at import, that is at collection."""
    _JOBS.setdefault(name, _Job(list(argv), wanted_by, last, env=dict(env or {})))


def reorder(items: list) -> None:
    """Move the tests that read a job's output to the end of the session (in place, in
    their order), so that the session runs its own tests while the jobs run."""
    prefixes = tuple(p for j in _JOBS.values() if j.last for p in j.wanted_by)
    if prefixes:
        items.sort(key=lambda item: item.nodeid.startswith(prefixes))  # stable


def node(file: str, test: str) -> str:
    """The node id of the test function ``test`` of the test module at path ``file``."""
    return f"{Path(file).resolve().relative_to(ROOT).as_posix()}::{test}"


def python(code: str, *args: str) -> list[str]:
    """The argv of ``python -c code args``."""
    return [sys.executable, "-c", code, *args]


def start(session) -> None:
    """Run, in ``LANES`` background lanes, the jobs a collected test of the pytest
    ``session`` wants, in the order of their first such test."""
    order: dict[str, int] = {}
    for pos, item in enumerate(session.items):
        for name, j in _JOBS.items():
            if name not in order and item.nodeid.startswith(j.wanted_by):
                order[name] = pos
    queue = sorted(order, key=order.get)
    with _LOCK:
        queue = [n for n in queue if not _JOBS[n].started]
        for n in queue:
            _JOBS[n].started = True

    def lane():
        while True:
            with _LOCK:
                if not queue:
                    return
                name = queue.pop(0)
            _JOBS[name].run()

    for _ in range(min(LANES, len(queue))):
        threading.Thread(target=lane, daemon=True).start()


def output(name: str) -> str:
    """The job's stdout, once it is done (run here and now if the session did not start
    it); AssertionError with its stderr's tail when it failed."""
    j = _JOBS[name]
    with _LOCK:
        run_here = not j.started
        j.started = True
    if run_here:
        j.run()
    j.done.wait()
    assert j.returncode == 0, f"{name} exited {j.returncode}:\n{j.stderr[-3000:]}"
    return j.stdout


def failed(*names: str) -> list[str]:
    """Wait for the jobs ``names`` that were started; one line per failed one."""
    lines = []
    for name in names:
        j = _JOBS[name]
        if j.started:
            j.done.wait()
            if j.returncode:
                last = (j.stderr.strip().splitlines() or ["?"])[-1]
                lines.append(f"{name} exited {j.returncode}: {last}")
    return lines


def wait_all() -> None:
    """Wait for every started job (the session's end: no process outlives it)."""
    failed(*_JOBS)


# The warm-ups of the toy's kernel, for the runner tests that start processes evaluating it.
WARM_UPS = ("warm-toy-all-cores", "warm-toy-1-thread")
_USERS = ("tests/runner/test_cluster.py", "tests/runner/test_evolution.py")
job(WARM_UPS[0], [sys.executable, "-m", "tests.warm"], *_USERS, last=False)
job(WARM_UPS[1], [sys.executable, "-m", "tests.warm", "--threads", "1"], *_USERS, last=False)


def toy_config():
    """The config every toy of ``tests/runner/toy.py`` shares the kernel of."""
    from runner.config.schema import load_config
    from tests.runner.toy import toy

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "toy.toml"
        path.write_text(toy(0))
        return load_config(path)


def main(argv=None) -> int:
    import numpy as np

    import tests.bodies  # noqa: F401 (the chain body)
    from runner.evolution.evaluator import Evaluator
    from runner.taichi_env import init_taichi

    a = argparse.ArgumentParser()
    a.add_argument("--threads", type=int, default=0)
    args = a.parse_args(argv)
    init_taichi(args.threads, quiet=True)
    cfg = toy_config()
    ev = Evaluator(cfg, cfg.evolution.batch_bipeds)  # the first allocation, as cpg run's
    n = ev.n_neurons
    ev.evaluate(np.zeros((1, n, n)), np.ones((1, n)), np.zeros((1, n)), np.ones(1, np.int32))
    return 0


if __name__ == "__main__":
    sys.exit(main())
