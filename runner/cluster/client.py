"""Scale-out on Dask: an evolution's GA runs as tasks (``[execution]``, docs/cluster.md).

The unit of work is one GA run (sweep point x strategy x replicate). ``evolve`` is the
step an evolution experiment takes before its in-process evolution: with a scheduler it
sends every unfinished run of every unfinished point to the Dask workers, one task each
(``runner.cluster.worker.run_task``: ``runner.evolution.runs.evolve_run`` in
``<point>/runs/<name>/`` on the shared filesystem), waits, and assembles each point's
``checkpoint.npz`` and ``generations.csv``. The experiment then goes on exactly as after
an in-process evolution (its ``Evolution.run`` finds the last generation done): the
champions, tables, figures, recording and ``results.json`` are the client's, unchanged.
With ``scheduler = "local"`` nothing happens here, except for a point whose runs were
started apart (a cluster run resumed in-process): its unfinished runs go on one by one.

``session`` opens the scheduler before the run directory is written (``cpg run`` and
``cpg resume``): a ``LocalCluster`` for ``"local:N"`` (N worker processes of one thread,
scheduler, nannies, workers and the HTTP endpoints on 127.0.0.1; the dashboard, when on,
too), or a client of ``"tcp://HOST:PORT"``. Before any work it checks every worker runs
this code (``runner.cluster.probe``) and registers ``cluster_worker.TaichiWorker``
(Taichi once per worker, one thread). What cannot work is a ``ClusterError``: one line
naming the file and key, exit status 2, nothing written.

A worker that dies has its task run again by Dask (``distributed.scheduler.allowed-
failures``, 3 by default) on another worker, from the run's last checkpoint. Ctrl-C (or a
failed run) stops the other tasks at their next generation: the run directory's
``ATTEMPT`` file names the attempt that owns it, and a task of another attempt stops.
"""

from __future__ import annotations

import contextlib
import os
import queue
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runner.cluster import probe as cluster_probe
from runner.config.schema_body import body_modules
from runner.config.schema_execution import parse_scheduler
from runner.evolution import champions
from runner.evolution import runs as evolution_runs

ATTEMPT = "ATTEMPT"  # in the top run directory while runs are out on the workers
_POLL_S = 0.2


class ClusterError(Exception):
    """Where to run cannot work (exit status 2, nothing written): ``key`` (in
    ``[execution]``) and the message; ``line(where)`` is the error line."""

    def __init__(self, key: str, message: str):
        super().__init__(f"execution.{key}: {message}")
        self.key, self.message = key, message

    def line(self, where: str) -> str:
        return f"{where}: execution.{self.key}: {self.message}"


@dataclass
class Session:
    """An open Dask client (and the LocalCluster it started, if any)."""

    client: Any
    cluster: Any
    scheduler: str
    dashboard: str | None
    workers: dict = field(default_factory=dict)  # address -> describe() of the worker

    nthreads: dict = field(default_factory=dict)  # address -> threads of the worker

    def line(self) -> str:
        n = len(self.workers)
        where = (
            f"dask: scheduler {self.scheduler}, {n} workers"
            if n
            else (f"dask: scheduler {self.scheduler}, no workers yet (the runs wait for them)")
        )
        where += f", dashboard {self.dashboard}" if self.dashboard else ", no dashboard"
        many = sorted(a for a, t in self.nthreads.items() if t > 1)
        if many:  # a process runs one task at a time (its one Taichi thread)
            where += (f"; {len(many)} workers have more than one thread, each runs one run at "
                      "a time (start workers with --nthreads 1 and more processes)")  # fmt: skip
        return where

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()


_current: list[Session] = []


def current() -> Session | None:
    """The session ``session`` opened, if any."""
    return _current[-1] if _current else None


@contextlib.contextmanager
def session(execution, quiet: bool = False):
    """Open the scheduler of ``execution`` for the duration (nothing for "local").
    Raises ClusterError before anything is written."""
    if not execution.distributed:
        yield None
        return
    s = open_session(execution)
    if not quiet:
        print(s.line(), flush=True)
    _current.append(s)
    try:
        yield s
    finally:
        _current.remove(s)
        s.close()


def open_session(execution) -> Session:
    """A checked client of ``execution.scheduler`` (ClusterError when it cannot work)."""
    kind, arg = parse_scheduler(execution.scheduler)
    from distributed import Client  # deferred: 0.4 s, only with a scheduler

    if kind == "local":
        if execution.dashboard and not _has_bokeh():
            raise ClusterError("dashboard", "needs bokeh (pip install bokeh), or set it false")
        cluster = _local_cluster(int(arg), execution.dashboard)
        client = Client(cluster, timeout=execution.connect_timeout)
    else:
        cluster = None
        try:
            client = Client(arg, timeout=execution.connect_timeout)
        except (OSError, TimeoutError) as e:
            raise ClusterError(
                "scheduler",
                f"cannot reach {arg} within {execution.connect_timeout:g} s (is a Dask "
                f"scheduler running there? --scheduler local runs here): "
                f"{str(e).splitlines()[0]}",
            ) from None
    s = Session(client, cluster, client.scheduler.address, None)
    try:
        s.workers = _check_workers(client)
        info = client.scheduler_info(n_workers=-1)["workers"]
        s.nthreads = {a: w.get("nthreads", 1) for a, w in info.items()}
        s.dashboard = _dashboard(client, cluster, execution.dashboard)
        from runner.cluster.worker import TaichiWorker  # deferred: imports distributed

        client.register_plugin(TaichiWorker())
    except BaseException:
        s.close()
        raise
    return s


def _has_bokeh() -> bool:
    try:
        import bokeh  # noqa: F401 (deferred: optional, tried where it is used)
    except ImportError:
        return False
    return True


def _local_cluster(n: int, dashboard: bool):
    from distributed import LocalCluster  # deferred: 0.4 s, only with a scheduler

    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # the workers inherit it
    return LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0" if dashboard else None,
        worker_dashboard_address=None,
        # Without a dashboard the scheduler still serves /health and /metrics: on a free
        # loopback port, not on 8787 of every interface.
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    )


def _dashboard(client, cluster, on: bool) -> str | None:
    """The dashboard's address when the scheduler serves one."""
    if cluster is not None:
        return client.dashboard_link if on else None
    try:
        served = client.run_on_scheduler(cluster_probe.has_dashboard)
    except Exception:  # noqa: BLE001 (a scheduler may refuse it: then say nothing)
        return None
    return client.dashboard_link if served else None


def _check_workers(client) -> dict:
    """describe() of every worker there now; ClusterError for one that cannot run ours."""
    import cloudpickle  # deferred: comes with distributed, only with a scheduler

    from runner.cluster.worker import describe, other_versions, versions  # deferred: distributed

    cloudpickle.register_pickle_by_value(cluster_probe)
    ours = versions(describe())
    answers = client.run(cluster_probe.probe, on_error="return")
    for address, got in sorted(answers.items()):
        if isinstance(got, BaseException):
            got = {"error": f"{type(got).__name__}: {got}"}
        if "error" in got:
            raise ClusterError(
                "scheduler",
                f"worker {address} cannot import the cpg-biped package (install it there: "
                f"pip install -e .): {got['error']}",
            )
        differ = other_versions(versions(got), ours)
        if differ:
            raise ClusterError("scheduler", f"worker {address} {differ}")
    return answers


# ---------------------------------------------------------------------------
# The evolution's runs.


@dataclass
class _Work:
    cfg: Any
    point: Path  # absolute: the workers may run elsewhere
    spec: Any
    done: int  # generations already in its checkpoint


def evolve(top, points: list[tuple[Any, Any]], progress) -> None:
    """Evolve the runs of ``points`` ([(point config, point RunDir)]) apart where that is
    asked for, and assemble each point (see the module docstring); ``top``: the run
    directory (its manifest gets the tasks' records)."""
    s = current()
    if s is None and any(cfg.execution.distributed for cfg, _ in points):
        with session(points[0][0].execution, quiet=progress.quiet):
            return evolve(top, points, progress)
    todo, work = [], []
    for cfg, rundir in points:
        path = Path(rundir.path).resolve()
        if evolution_runs.complete(cfg, path):
            continue
        if s is None and not evolution_runs.started(path):
            continue  # in-process: the batched evolution, unchanged
        evolution_runs.split(cfg, path)
        todo.append((cfg, path))
        work += [_Work(cfg, path, spec, done) for spec, done in evolution_runs.pending(cfg, path)]
    if not todo:
        return
    if work and s is None:
        _evolve_here(top, work, progress)
    elif work:
        records = _evolve_on(s, top, work, progress)
        top.update_manifest(cluster={"scheduler": s.scheduler, "workers": len(s.workers),
                                     "tasks": records})  # fmt: skip
    for cfg, path in todo:
        evolution_runs.assemble(cfg, path)


class _Tally:
    """Runs done / running and the best fitness so far, from the workers' events (a run is
    named by its point's directory and its own name)."""

    def __init__(self, work: list[_Work]):
        self.total = sum(w.cfg.evolution.generations for w in work)
        self.generations = {(str(w.point), w.spec.name): w.done for w in work}
        self.running: set[tuple[str, str]] = set()
        self.finished = 0
        self.best = float("-inf")

    def event(self, msg: dict) -> int:
        """Take one event; returns the generations it adds."""
        name = (msg["point"], msg["run"])
        if msg["event"] == "start":
            self.running.add(name)
            return 0
        self.best = max(self.best, msg["best"])
        before = self.generations[name]
        self.generations[name] = max(before, msg["generation"])
        return self.generations[name] - before

    def finish(self, w: _Work) -> int:
        """A run is done (its last events may still be on their way); returns the
        generations this adds."""
        name = (str(w.point), w.spec.name)
        self.finished += 1
        self.running.discard(name)
        before, self.generations[name] = self.generations[name], w.cfg.evolution.generations
        return max(w.cfg.evolution.generations - before, 0)

    def fields(self) -> dict:
        best = {} if self.best == float("-inf") else {"best": self.best}
        n = len(self.generations)
        return {"runs_done": f"{self.finished}/{n}", "running": len(self.running), **best}


def _evolve_here(top, work: list[_Work], progress) -> None:
    """The runs one after the other in this process (a distributed run resumed locally)."""

    progress.log(f"{len(work)} runs were started apart: continuing them one by one here")
    tally = _Tally(work)
    with progress.task("evolution, run by run (run x generation)", tally.total) as task:
        task.advance(sum(w.done for w in work))
        for w in work:
            tally.running = {(str(w.point), w.spec.name)}

            def report(info, w=w):
                n = tally.event({**info, "point": str(w.point), "event": "generation"})
                task.advance(n, **tally.fields())

            try:
                evolution_runs.evolve_run(
                    w.cfg, w.point, w.spec, evaluator=champions.make_evaluator(w.cfg), report=report
                )
            except KeyboardInterrupt:
                _interrupted(progress, top, work)
                raise
            task.advance(tally.finish(w), **tally.fields())


def _interrupted(progress, top, work: list[_Work]) -> None:
    """The line a Ctrl-C prints: how many runs have a checkpoint on disk now (a run cut
    before its first generation was saved has none and starts again from generation 0)."""
    saved = sum(
        (evolution_runs.run_dir(w.point, w.spec).path / evolution_runs.CHECKPOINT).is_file()
        for w in work
    )
    progress.error(
        f"interrupted; {saved} of {len(work)} runs have a checkpoint under {top.path} "
        f"(runs/*/{evolution_runs.CHECKPOINT}: the last generation each completed; the others "
        f"start again from generation 0). Resume with: cpg resume {top.path}"
    )


def _evolve_on(s: Session, top, work: list[_Work], progress) -> list[dict]:
    """Every run as a Dask task; returns the tasks' records in run order."""
    from runner.cluster.worker import describe, run_task, versions  # deferred: distributed

    ours = versions(describe())
    top_path = Path(top.path).resolve()
    attempt = uuid.uuid4().hex
    attempt_file = top_path / ATTEMPT
    top.write_text(ATTEMPT, attempt + "\n")
    topic = f"cpg-progress-{attempt}"
    events: queue.SimpleQueue = queue.SimpleQueue()
    s.client.subscribe_topic(topic, lambda event: events.put(event[1]))
    futures = {}
    for i, w in enumerate(work):
        key = f"cpg-{attempt[:8]}-{i:05d}-{w.spec.name}"
        future = s.client.submit(run_task, w.cfg, str(w.point), w.spec, str(attempt_file),
                                 attempt, topic, ours, body_modules(), key=key,
                                 pure=False)  # fmt: skip
        futures[future] = i
    tally = _Tally(work)
    records: list[dict | None] = [None] * len(work)
    try:
        # What follows the evolution here (the champions' replays) needs the kernel: load
        # it while the workers evolve, not after them.
        with progress.phase("loading the episode kernel here, for the champions"):
            for cfg in {id(w.cfg): w.cfg for w in work}.values():
                evolution_runs.load_kernel(cfg)
        with progress.task("evolution on Dask (run x generation)", tally.total) as task:
            task.advance(sum(w.done for w in work))
            pending = dict(futures)
            while pending:
                added = 0
                with contextlib.suppress(queue.Empty):
                    while True:
                        added += tally.event(events.get_nowait())
                for f in [f for f in pending if f.done()]:
                    i = pending.pop(f)
                    records[i] = f.result()  # a failed run raises its error here
                    added += tally.finish(work[i])
                task.advance(added, **tally.fields())
                if pending:
                    time.sleep(_POLL_S)
    except BaseException as e:
        top.write_text(ATTEMPT, "stopped\n")  # the running tasks stop at their next generation
        s.client.cancel(list(futures))
        if isinstance(e, KeyboardInterrupt):
            _interrupted(progress, top, work)
        raise
    finally:
        with contextlib.suppress(Exception):
            s.client.unsubscribe_topic(topic)
    attempt_file.unlink(missing_ok=True)
    return [r for r in records if r is not None]
