"""The episode kernels the test session shares, compiled by subprocesses while the
session's first tests run.

Why this is needed (measured, bench/RESULTS.md "Compile"): every ``Evaluator`` compiles
its own episode kernel (its fields are its own, 77 s cold for the toy chain body and
134 s for the simple biped on this machine); Taichi's offline cache key holds the ids of
the SNode trees of those fields and the compile config (the thread count is part of it),
so a process loads a cached kernel only if it allocated the same fields in the same order
under the same config; Taichi writes the cache only when a process exits, and reads its
index only when it starts.

So, when the session collected tests that use them (``USERS``), it starts three
subprocesses at once (``start``), which allocate the evaluators in a fixed order
(``allocate``), run one episode on each (the compile) and exit (the cache is written):

- ``python -m tests.warm --champion``: the simple biped's kernel (the committed champions);
- ``python -m tests.warm --toy``: the toy chain's kernel (the toys of the runner tests);
- ``python -m tests.warm --toy --threads 1``: the toy's kernel at one thread, which the
  Dask workers (one thread each) and the one-thread ``cpg`` subprocesses load.

Meanwhile the session runs the CTRNN and physics tests. Taichi reads its cache's index
only when it starts, so before the first runner test the session waits for the warm-ups,
starts Taichi again (``restart_taichi``; the physics fixtures are rebuilt after it) and
allocates the evaluators as the warm-ups did (``tests/runner/conftest.py``): they load.
A ``cpg run`` of a toy allocates the toy evaluator first too, so the tests' ``cpg``
subprocesses and workers load it as well. When a warm-up fails, the tests compile for
themselves (slower, same results) and it is reported.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHAMPION = ROOT / "experiments" / "champions" / "fig6_flat_walker.toml"
_PROCS: list[tuple[list[str], subprocess.Popen]] = []
_ERRORS: dict[int, list[str]] = {}  # pid -> the last line of its stderr


# The test modules that evolve the toy or replay simple-biped champions in process (or
# start cpg processes and Dask workers that do): a session that runs none of them warms
# nothing.
USERS = (
    "test_champions", "test_cluster", "test_evolution", "test_figures", "test_modulation",
    "test_paper_experiments", "test_recording", "test_replay", "test_sensors",
)  # fmt: skip


def uses_shared_kernels(nodeid: str) -> bool:
    """Whether the test ``nodeid`` is in one of the ``USERS`` modules."""
    return nodeid.startswith("tests/runner/") and nodeid.split("/")[2].split(".")[0] in USERS


def toy_config():
    """The config every toy of ``tests/runner/toy.py`` shares the kernel of."""
    from runner.config.schema import load_config
    from tests.runner.toy import toy

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "toy.toml"
        path.write_text(toy(0))
        return load_config(path)


def allocate(toy: bool = True, champion: bool = True) -> list:
    """The shared evaluators (``runner.see.replay.make_evaluator``'s, so every test that asks
    for one of their body and capacity gets them), allocated in a fixed order."""
    import tests.bodies  # noqa: F401 (the chain body)
    from runner.see import replay

    evaluators = [replay.make_evaluator(toy_config())] if toy else []
    if champion:
        evaluators.append(replay.make_evaluator(replay.load_champion_file(CHAMPION)[0]))
    return evaluators


_GENERATION = [0]


def generation() -> int:
    """How often ``restart_taichi`` ran (objects of an earlier Taichi start are dead)."""
    return _GENERATION[0]


def restart_taichi() -> None:
    """``ti.reset()`` (which writes this process's compiled kernels into the cache) and
    ``init_taichi`` again, which reads the cache's index anew."""
    import taichi as ti

    from runner import taichi_env
    from runner.see import replay

    ti.reset()
    replay._EVALUATORS.clear()  # (evaluators of the earlier start are dead)
    taichi_env._initialised.clear()
    taichi_env.init_taichi(quiet=True)
    _GENERATION[0] += 1


def start() -> None:
    """Start the warm-up subprocesses (once per session)."""
    if _PROCS:
        return
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ENABLE_TAICHI_HEADER_PRINT": "0"}
    for args in (["--champion"], ["--toy"], ["--toy", "--threads", "1"]):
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

    from runner.taichi_env import init_taichi

    a = argparse.ArgumentParser()
    a.add_argument("--threads", type=int, default=0)
    a.add_argument("--toy", action="store_true", help="the toy's kernel")
    a.add_argument("--champion", action="store_true", help="the simple biped's kernel")
    args = a.parse_args(argv)
    init_taichi(args.threads, quiet=True)
    for ev in allocate(toy=args.toy, champion=args.champion):
        n = ev.n_neurons
        ev.evaluate(np.zeros((1, n, n)), np.ones((1, n)), np.zeros((1, n)), np.ones(1, np.int32))
    return 0


if __name__ == "__main__":
    sys.exit(main())
