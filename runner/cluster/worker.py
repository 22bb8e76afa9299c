"""What runs inside a Dask worker process (``runner.cluster.client`` is the client side).

- ``TaichiWorker``: the worker plugin the client registers. Its ``setup`` initialises
  Taichi once per worker process, on the CPU with one thread and the offline kernel
  cache (``runner.taichi_env``), before any task. ``dask_setup`` does the same as a
  preload (``dask worker --preload runner.cluster.worker``, the SLURM recipe of
  docs/cluster.md), so a worker is ready before a client connects.
- Taichi's LLVM context belongs to the thread that called ``ti.init`` (fields are
  materialised there only), and Dask runs tasks on other threads than a plugin's. So
  one thread of the worker process, ``taichi_thread()``, initialises Taichi and runs
  every task's Taichi work, one task at a time: the runtime and the evaluator (one
  compiled kernel per process) are shared by the worker's task threads.
- ``run_task``: one GA run (``runner.evolution.runs.evolve_run``) in its directory of
  the shared filesystem. It stops between generations when the attempt file of the run
  directory names another attempt (a resumed client, or one that was interrupted), so two
  attempts never write one run.
- ``describe``: what the client compares before it sends work (``cluster_probe``).
"""

from __future__ import annotations

import hashlib
import importlib
import os
import queue
import resource
import sys
import threading
import time
from concurrent.futures import Future
from pathlib import Path

import numpy
from distributed import get_worker
from distributed.diagnostics.plugin import WorkerPlugin

from runner.taichi_env import init_taichi

PACKAGES = ("runner", "ctrnn", "physics")


class TaichiThread:
    """The one thread of this process that runs Taichi: ``call(fn, ...)`` runs ``fn``
    there and returns its result (or raises its exception), one call at a time."""

    def __init__(self) -> None:
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name="cpg-taichi", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            fn, args, kwargs, done = self._jobs.get()
            try:
                done.set_result(fn(*args, **kwargs))
            except BaseException as e:  # noqa: BLE001 (handed to the caller)
                done.set_exception(e)

    def call(self, fn, *args, **kwargs):
        done: Future = Future()
        self._jobs.put((fn, args, kwargs, done))
        return done.result()


_thread: list[TaichiThread] = []
_thread_lock = threading.Lock()


def taichi_thread() -> TaichiThread:
    """This process's Taichi thread (started, and Taichi initialised there, on first use)."""
    with _thread_lock:
        if not _thread:
            t = TaichiThread()
            t.call(_init)
            _thread.append(t)
        return _thread[0]


def _init() -> None:
    """Taichi on the CPU, one thread, offline cache (idempotent)."""
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    init_taichi(1, quiet=True)


class TaichiWorker(WorkerPlugin):
    """Initialise Taichi once per worker process (registered by ``runner.cluster.client``)."""

    name = "cpg-taichi"

    def setup(self, worker) -> None:
        taichi_thread()


def dask_setup(worker) -> None:
    """Preload hook: ``dask worker --preload runner.cluster.worker``."""
    taichi_thread()


def code_fingerprint() -> str:
    """sha256 (12 hex digits) of this installation's ``runner``, ``ctrnn`` and ``physics``
    sources: equal on the client and a worker when they run the same code."""
    root = Path(__file__).resolve().parents[2]
    digest = hashlib.sha256()
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


_VERSIONS = ("code", "numpy", "taichi", "python")


def describe() -> dict:
    """The versions that decide a run's bits, and this process's id."""
    import taichi  # deferred: imports Taichi, after _init's ENABLE_TAICHI_HEADER_PRINT

    return {
        "code": _fingerprint(),
        "numpy": numpy.__version__,
        "taichi": taichi.__version__,
        "python": f"{sys.version_info.major}.{sys.version_info.minor}",
        "pid": os.getpid(),
    }


def versions(described: dict) -> dict:
    """The part of ``describe()`` that must be equal on the client and every worker."""
    return {k: described[k] for k in _VERSIONS}


def other_versions(got: dict, ours: dict) -> str:
    """Why ``got`` (a worker's ``versions``) would not give ``ours``'s bits; "" if equal."""
    differ = [f"{k} {got[k]} (here {ours[k]})" for k in _VERSIONS if got[k] != ours[k]]
    if not differ:
        return ""
    return (
        f"runs other code than this client: {', '.join(differ)}; results would not be "
        "bit-identical (install this checkout there)"
    )


_fingerprints: list[str] = []


def _fingerprint() -> str:
    if not _fingerprints:
        _fingerprints.append(code_fingerprint())
    return _fingerprints[0]


def peak_rss_mb() -> float:
    """This process's peak resident memory (MiB; Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _attempt(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8").strip()
    except OSError:
        return ""


def run_task(
    cfg,
    point: str,
    spec,
    attempt_file: str,
    attempt: str,
    topic: str,
    expected: dict,
    modules: tuple[str, ...] = (),
) -> dict:
    """Evolve one run in ``point/runs/<name>/`` for attempt ``attempt``; progress events
    go to the client on ``topic``. Returns ``evolution_runs.evolve_run``'s record plus
    where and when it ran. RuntimeError on a worker whose ``versions`` differ from the
    client's ``expected`` (one that joined after the client checked the others).
    ``modules`` are imported first: those that registered the client's bodies
    (``runner.config.schema_body.body_modules``)."""
    from runner.evolution import runs as evolution_runs  # deferred: imports Taichi

    for name in modules:
        importlib.import_module(name)
    worker = get_worker()
    differ = other_versions(versions(describe()), expected)
    if differ:
        raise RuntimeError(f"worker {worker.address} {differ}")
    attempt_path = Path(attempt_file)
    queued = time.time()
    thread = taichi_thread()
    started: list[float] = []

    def report(info: dict) -> None:
        worker.log_event(topic, {**info, "point": point, "event": "generation"})

    def evolve() -> dict:  # on the Taichi thread, after any other task's work there
        started.append(time.time())
        worker.log_event(topic, {"run": spec.name, "point": point, "event": "start"})
        return evolution_runs.evolve_run(
            cfg, Path(point), spec, stop=lambda: _attempt(attempt_path) != attempt, report=report
        )

    record = thread.call(evolve)
    start = started[0]
    return {
        **record,
        "point": point,
        "worker": worker.address,
        "pid": os.getpid(),
        "queued": queued,
        "start": start,
        "end": time.time(),
        "peak_rss_mb": peak_rss_mb(),
    }
