"""The episode kernels the test session shares, compiled by subprocesses while the
session's first tests run.

Why this is needed (measured, bench/RESULTS.md "Compile"): every ``Evaluator`` compiles
its own episode kernel (its fields are its own, 77 s cold for the toy chain body and
134 s for the simple biped on this machine); Taichi's offline cache key holds the ids of
the SNode trees of those fields and the compile config (the thread count is part of it),
so a process loads a cached kernel only if it allocated the same fields in the same order
under the same config; and Taichi writes the cache only when a process exits.

So the session allocates its shared evaluators first, in the order ``allocate`` gives
(``tests/conftest.py``), and starts two subprocesses (``start``):

- ``python -m tests.warm``: the same allocations, one episode on each (the compile),
  exit (the cache is written);
- ``python -m tests.warm --threads 1 --toy``: the toy's kernel at one thread, which the
  Dask workers (one thread each) and the one-thread ``cpg`` subprocesses load.

The runner tests wait for both (``wait``, ``tests/runner/conftest.py``) and then load the
kernels instead of compiling them. A ``cpg run`` of a toy allocates the toy evaluator
first too, so the tests' ``cpg`` subprocesses load it from the cache. When a warm-up
fails, the tests compile for themselves (slower, same results) and it is reported.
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


def allocate(toy_only: bool = False) -> list:
    """The shared evaluators (``runner.see.replay.make_evaluator``'s, so every test that asks
    for one of their body and capacity gets them), allocated in a fixed order."""
    import tests.bodies  # noqa: F401 (the chain body)
    from runner.see import replay

    evaluators = [replay.make_evaluator(toy_config())]
    if not toy_only:
        evaluators.append(replay.make_evaluator(replay.load_champion_file(CHAMPION)[0]))
    return evaluators


def start() -> None:
    """Start the warm-up subprocesses (once per session)."""
    if _PROCS:
        return
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ENABLE_TAICHI_HEADER_PRINT": "0"}
    for args in ([], ["--threads", "1", "--toy"]):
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
    a.add_argument("--toy", action="store_true", help="only the toy's kernel")
    args = a.parse_args(argv)
    init_taichi(args.threads, quiet=True)
    for ev in allocate(toy_only=args.toy):
        n = ev.n_neurons
        ev.evaluate(np.zeros((1, n, n)), np.ones((1, n)), np.zeros((1, n)), np.ones(1, np.int32))
    return 0


if __name__ == "__main__":
    sys.exit(main())
