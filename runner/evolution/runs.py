"""One GA run in its own directory: the unit of work of a distributed evolution.

A point's run directory (the top one unswept, ``points/<label>/`` in a sweep) normally
holds the evolution of all its runs batched (``runner.evolution.evolve``: ``checkpoint.npz``,
``generations.csv``, ``champions.npz``). When its runs are computed apart (Dask tasks,
``runner.cluster.client``), each run ``<strategy>-<replicate>`` lives in
``runs/<strategy>-<replicate>/`` with its own ``checkpoint.npz`` (every generation,
atomic), ``generations.csv`` and, once finished, ``champions.npz``: the files of an
``Evolution`` restricted to that one ``RunSpec``. When every run is finished,
``assemble`` writes the point's ``checkpoint.npz`` and ``generations.csv`` from them,
equal to the batched evolution's, and the experiment goes on from there as after an
in-process evolution (its ``Evolution.run`` finds the last generation done).

A run's results depend only on its config and seed (each episode is independent of its
batch, each run's GA has its own generator), so a run computed alone is bit for bit the
run computed in the batch: ``tests/runner/test_cluster.py`` checks it.

Resume: a run whose checkpoint reached ``evolution.generations`` is done and not run
again; the others continue from their checkpoint. A point interrupted in-process (one
batched ``checkpoint.npz``) is split into per-run checkpoints first (``split``), so a
cluster continues it from where it was.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from runner.evolution import champions
from runner.evolution.evolve import CHECKPOINT, Evolution, RunSpec, expand_runs
from runner.progress import Progress
from runner.rundir import RunDir

RUNS = "runs"


def run_dir(point: Path, spec: RunSpec) -> RunDir:
    """The directory of one run of the point whose run directory is ``point``."""
    return RunDir(Path(point) / RUNS / spec.name)


def saved_generation(path: Path) -> int:
    """Generations done in the checkpoint of directory ``path`` (0 when it has none)."""
    file = Path(path) / CHECKPOINT
    if not file.is_file():
        return 0
    with np.load(file, allow_pickle=False) as data:
        return int(data["generation"])


def complete(cfg, point: Path) -> bool:
    """Whether the point's own (batched or assembled) checkpoint is at the last generation."""
    return saved_generation(point) >= cfg.evolution.generations


def started(point: Path) -> bool:
    """Whether the point's runs have been computed apart (it has a ``runs/``)."""
    return (Path(point) / RUNS).is_dir()


def split(cfg, point: Path) -> None:
    """Write the per-run checkpoint of every run that has none from the point's batched
    ``checkpoint.npz`` (an in-process evolution interrupted; nothing when it has none)."""
    if not (Path(point) / CHECKPOINT).is_file():
        return
    missing = [r for r in expand_runs(cfg) if not (run_dir(point, r).path / CHECKPOINT).is_file()]
    if not missing:
        return
    whole = Evolution(cfg, RunDir(point), Progress(quiet=True))
    whole.load()
    for i, spec in enumerate(whole.runs):
        if spec not in missing:
            continue
        one = Evolution(cfg, run_dir(point, spec), Progress(quiet=True), runs=[spec])
        one.states[0], one.champions[0] = whole.states[i], whole.champions[i]
        one.history[0] = whole.history[i]
        one.generation = whole.generation
        one.save()


def pending(cfg, point: Path) -> list[tuple[RunSpec, int]]:
    """(run, generations done) of the point's unfinished runs, in run order."""
    out = []
    for spec in expand_runs(cfg):
        done = saved_generation(run_dir(point, spec).path)
        if done < cfg.evolution.generations:
            out.append((spec, done))
    return out


def evolve_run(
    cfg,
    point: Path,
    spec: RunSpec,
    evaluator=None,
    stop: Callable[[], bool] | None = None,
    report: Callable[[dict], None] | None = None,
) -> dict:
    """Evolve one run to the last generation in ``runs/<name>/`` (continuing from its
    checkpoint), checkpointing after each generation.

    ``stop()`` is asked before each generation and before its checkpoint is written:
    True ends the run there (another attempt owns the directory). ``report(info)`` gets
    ``{"run", "generation", "best"}`` after each checkpoint. Returns what happened:
    ``{"run", "resumed_from", "generation", "stopped", "setup_s", "evolve_s", ...}``.
    """
    t0 = time.monotonic()
    evaluator = evaluator or champions.make_evaluator(cfg)
    rundir = run_dir(point, spec)
    evo = Evolution(cfg, rundir, Progress(quiet=True), evaluator=evaluator, runs=[spec])
    evo.load()
    resumed_from = evo.generation
    t1 = time.monotonic()
    stopped = False
    while evo.generation < cfg.evolution.generations:
        if stop is not None and stop():
            stopped = True
            break
        info = evo.step()
        if stop is not None and stop():
            stopped = True
            break
        evo.save()
        if report is not None:
            report({"run": spec.name, "generation": evo.generation, "best": info["best"]})
    if not stopped:
        evo.write_champions()
    return {
        "run": spec.name,
        "resumed_from": resumed_from,
        "generation": evo.saved_generation,
        "stopped": stopped,
        "setup_s": t1 - t0,
        "evolve_s": time.monotonic() - t1,
        "best": float(np.nanmax(evo.history[0, :, 0])) if evo.saved_generation else None,
    }


def load_kernel(cfg) -> None:
    """One throwaway episode on this process's evaluator for ``cfg``
    (``runner.evolution.champions.make_evaluator``): Taichi loads (or compiles) the episode
    kernel at its first launch, seconds even from the offline cache. Nothing is kept but
    that."""
    n = cfg.ctrnn.n_neurons
    evaluator = champions.make_evaluator(cfg)
    evaluator.evaluate(np.zeros((1, n, n)), np.ones((1, n)), np.zeros((1, n)), np.zeros(1, int))


def assemble(cfg, point: Path) -> None:
    """The point's ``checkpoint.npz`` and ``generations.csv`` from its finished runs
    (what the batched evolution writes); ValueError naming a run that is not finished."""
    whole = Evolution(cfg, RunDir(point), Progress(quiet=True))
    last = cfg.evolution.generations
    for i, spec in enumerate(whole.runs):
        one = Evolution(cfg, run_dir(point, spec), Progress(quiet=True), runs=[spec])
        if not one.load() or one.generation != last:
            where = one.rundir.path / CHECKPOINT
            raise ValueError(
                f"{where}: run {spec.name} is at generation {one.generation} of {last}, not "
                "finished (a worker's files must be visible here: the run directory needs a "
                "filesystem shared by the client and the workers)"
            )
        whole.states[i], whole.champions[i] = one.states[0], one.champions[0]
        whole.history[i] = one.history[0]
    whole.generation = last
    whole.save()
