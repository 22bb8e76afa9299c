"""``cpg resume DIR``: continue an interrupted run from its checkpoint.

The run directory holds the resolved ``config.toml`` and, for experiments that
checkpoint (the evolution, ``runner.evolution.evolve``), ``checkpoint.npz`` written
atomically after every generation. Resuming loads that config unchanged and runs the
experiment again in the same directory; the experiment continues from the checkpoint,
so the results are bit-identical to an uninterrupted run; a run killed before its
first checkpoint starts again from the beginning. The manifest of the
interrupted attempts are kept in ``previous_manifests.json`` (and copied into the
manifest's ``previous_manifests`` when the resumed attempt ends).
"""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path

from runner import execute as run
from runner.cluster import cli as cluster_cli
from runner.experiments import resolve
from runner.rundir import CONFIG, MANIFEST, RESULTS, RunDir

CHECKPOINT = "checkpoint.npz"  # keep equal to runner.evolution.evolve.CHECKPOINT
# Where checkpoints are: a point's (the top unswept, points/<label>/ swept), or its runs'
# when they ran on Dask (runs/<name>/, runner.evolution.runs).
CHECKPOINTS = [
    f"{point}{run}{CHECKPOINT}" for point in ("", "points/*/") for run in ("", "runs/*/")
]
PREVIOUS = "previous_manifests.json"  # the manifests of the interrupted attempts, oldest first


def _args_resume(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="run directory of an interrupted run")
    p.add_argument(
        "--remeasure",
        action="store_true",
        help="also a complete run: keep its evolution (the final checkpoint), measure its "
        "champions again (gaits, rhythm) and rewrite its results, tables and figures",
    )
    cluster_cli.add_argument(p)
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")


def cmd_resume(args: argparse.Namespace) -> int:
    with contextlib.ExitStack() as stack:  # the scheduler ([execution]) is open throughout
        return _resume(args, stack)


def _resume(args: argparse.Namespace, stack: contextlib.ExitStack) -> int:
    path = Path(args.dir)
    if not (path / CONFIG).is_file():
        run.print_error(f"cpg: {path}: no {CONFIG}; not a run directory")
        return run.EXIT_USAGE
    # A run killed before its first checkpoint has none: it starts again from generation 0.
    fresh = not any(any(path.glob(p)) for p in CHECKPOINTS)
    previous = []
    if (path / PREVIOUS).is_file():
        previous = json.loads((path / PREVIOUS).read_text(encoding="utf-8"))
    if (path / MANIFEST).is_file():
        old = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
        if old.get("status") == "complete" and not args.remeasure:
            run.print_error(
                f"cpg: {path}: the run is already complete (--remeasure to measure again)"
            )
            return run.EXIT_USAGE
        old.pop("previous_manifests", None)
        previous.append(old)
    cfg = run.load_or_report(str(path / CONFIG), [])
    if cfg is None:
        return run.EXIT_USAGE
    cfg = cluster_cli.open_or_report(stack, cfg, args.scheduler, str(path / CONFIG), (), args.quiet)
    if cfg is None:
        return run.EXIT_USAGE
    try:
        experiment = resolve(cfg.experiment.kind)
    except (ImportError, AttributeError) as e:
        run.print_error(f"cpg: experiment {cfg.experiment.kind!r} is not available: {e}")
        return run.EXIT_FAILED
    rundir = RunDir(path)
    if args.remeasure:
        # A sweep point with results.json counts as done (runner.evolution.sweep): drop them, so
        # every point's champions are measured again from its final checkpoint.
        for done in [path / RESULTS, *path.glob(f"points/*/{RESULTS}")]:
            done.unlink(missing_ok=True)
    if fresh and not args.quiet:
        print(f"cpg: {path}: no {CHECKPOINT} yet: the run starts again from the beginning")
    # Written before the attempt, so a resume that is killed in turn keeps the chain.
    rundir.write_json(PREVIOUS, previous)
    # The run's --set stay its own (the first attempt's), whatever resumed it.
    overrides = next((m["overrides"] for m in previous if "overrides" in m), [])
    status = run.execute(cfg, rundir, experiment, args.argv, quiet=args.quiet, overrides=overrides)
    rundir.update_manifest(previous_manifests=previous)
    return status
