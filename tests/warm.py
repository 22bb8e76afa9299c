"""The toy's episode kernel for the processes the tests start, compiled by subprocesses
while the session's first tests run.

Why (measured, bench/RESULTS.md "Compile"): every ``Evaluator`` compiles its own episode
kernel (77 s cold for the toy chain body on this machine). Taichi's offline cache key holds
the ids of the SNode trees of its fields and the compile config (the thread count is part
of it). Taichi writes the cache only when a process exits, and reads its index only when
a process starts. So a kernel this session compiles is of no use to the processes it
starts. And a process loads a cached kernel only if it allocated the same fields first.

The runner tests start such processes: ``cpg run`` subprocesses, a fresh process that
builds its own evaluator, and Dask workers (one thread each). Each allocates the toy's
evaluator first. So, when the session collected one of the ``USERS`` modules, two
subprocesses do the same at once (``start``), run one episode (the compile) and exit
(the cache is written):

- ``python -m tests.warm``: the toy's kernel at every core;
- ``python -m tests.warm --threads 1``: at one thread, for the workers and the one-thread
  ``cpg`` subprocesses.

The runner tests wait for both (``wait``, ``tests/runner/conftest.py``). The session
itself compiles its own evaluators as it needs them: they load from the cache the next
time the same tests run, since their allocation order is the same. When a warm-up fails,
the processes compile for themselves (slower, same results), and it is reported.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_PROCS: list[tuple[list[str], subprocess.Popen]] = []
_ERRORS: dict[int, list[str]] = {}  # pid -> the last line of its stderr

# The test modules that start processes which evolve or evaluate the toy.
USERS = ("test_cluster", "test_evolution")


def wanted(session) -> bool:
    """Whether the pytest ``session`` collected a test of one of the ``USERS`` modules."""
    return any(
        item.nodeid.startswith("tests/runner/") and item.nodeid.split("/")[2].split(".")[0] in USERS
        for item in session.items
    )


def toy_config():
    """The config every toy of ``tests/runner/toy.py`` shares the kernel of."""
    from runner.config.schema import load_config
    from tests.runner.toy import toy

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "toy.toml"
        path.write_text(toy(0))
        return load_config(path)


def start() -> None:
    """Start the warm-up subprocesses (once per session)."""
    if _PROCS:
        return
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ENABLE_TAICHI_HEADER_PRINT": "0"}
    for args in ([], ["--threads", "1"]):
        cmd = [sys.executable, "-m", "tests.warm", *args]
        proc = subprocess.Popen(
            cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        _PROCS.append((cmd, proc))


def wait() -> list[str]:
    """Wait for the warm-ups; one line per warm-up that failed (empty: all done)."""
    failed = []
    for cmd, proc in _PROCS:
        if proc.returncode is None:
            _, err = proc.communicate()
            _ERRORS[proc.pid] = err.decode(errors="replace").strip().splitlines()[-1:] or ["?"]
        if proc.returncode:
            failed.append(f"{' '.join(cmd[1:])} exited {proc.returncode}: {_ERRORS[proc.pid][0]}")
    return failed


def main(argv=None) -> int:
    import numpy as np

    import tests.bodies  # noqa: F401 (the chain body)
    from runner.evolution.episode import Evaluator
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
