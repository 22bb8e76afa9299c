"""Dask scale-out benchmark: one experiment in-process (1 Taichi thread) against local:N.

    python bench/cluster.py                                   # table2_quick, local:2
    python bench/cluster.py --workers 2 --file experiments/table2_quick.toml --json out.json

Both runs are real ``cpg run`` subprocesses of the same file, one after the other, in
one invocation: first in-process with ``experiment.threads = 1`` (every run batched
into one kernel launch per generation, on one thread), then ``--scheduler local:N`` (N
worker processes of one thread each, one GA run per task). Reported:

- the wall time of each ``cpg run`` (process start to exit: imports, kernel loads,
  evolution, champions' gaits, tables, figures) and of its evolution phase, and the
  speed-ups;
- the scheduling overhead per task: the mean gap on a worker between the end of one task
  and the start of its next (Dask's dispatch and the result's trip back), a task's own
  setup (evaluator, checkpoint; the first task of a worker also builds the evaluator's
  fields), and the idle time per task, (N x the span from the first task's start to the
  last one's end - the tasks' summed time) / tasks (the tail where a worker has nothing
  left); and the fixed cost of a worker process: its first task's time minus a later
  task's (the episode kernel loaded at the first launch);
- each worker's peak resident memory (from the tasks' records), the client's and the
  in-process run's (``wait4``);
- whether the two runs' ``results.json`` and tables are the same bytes (they must be);
- the 1-minute load average before, between and after (the machine may be shared).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAME = ["results.json", "generations.csv", "tables/table2.csv", "tables/table2.md",
        "tables/fig5.csv"]  # fmt: skip


def run(argv: list[str]) -> dict:
    """One ``cpg run`` subprocess: wall time and peak RSS (MiB) of that process."""
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "runner", *argv], cwd=ROOT)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"cpg {' '.join(argv)}: exit status {proc.returncode}")
    return {"wall_s": wall, "peak_rss_mb": usage.ru_maxrss / 1024}


def manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


def task_stats(tasks: list[dict], n_workers: int) -> dict:
    by_worker: dict[str, list[dict]] = {}
    for t in tasks:
        by_worker.setdefault(t["worker"], []).append(t)
    gaps, first, later, setup_first, setup_later = [], [], [], [], []
    for ts in by_worker.values():
        ts.sort(key=lambda t: t["start"])
        gaps += [b["start"] - a["end"] for a, b in zip(ts, ts[1:], strict=False)]
        first.append(ts[0]["end"] - ts[0]["start"])
        later += [t["end"] - t["start"] for t in ts[1:]]
        setup_first.append(ts[0]["setup_s"])
        setup_later += [t["setup_s"] for t in ts[1:]]
    busy = sum(t["end"] - t["start"] for t in tasks)
    span = max(t["end"] for t in tasks) - min(t["start"] for t in tasks)
    nan = float("nan")
    peak = {}
    for t in tasks:  # the worker process's peak so far, reported at the end of each task
        peak[t["pid"]] = max(peak.get(t["pid"], 0.0), t["peak_rss_mb"])
    return {
        "tasks": len(tasks),
        "workers_used": len(by_worker),
        "span_s": span,
        "gap_mean_s": statistics.mean(gaps) if gaps else nan,
        "gap_max_s": max(gaps) if gaps else nan,
        "idle_per_task_s": (n_workers * span - busy) / len(tasks),
        "task_first_s": statistics.mean(first),
        "task_later_s": statistics.mean(later) if later else nan,
        "setup_first_s": statistics.mean(setup_first),
        "setup_later_s": statistics.mean(setup_later) if setup_later else nan,
        "worker_peak_rss_mb": sorted(peak.values()),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--file", default="experiments/table2_quick.toml")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", help="directory for the two run directories (default: a temp)")
    p.add_argument("--json", help="write the numbers here too")
    p.add_argument("--set", action="append", default=[], help="passed to both runs")
    args = p.parse_args()
    base = Path(args.out or tempfile.mkdtemp(prefix="bench-cluster-"))
    sets = [a for s in args.set for a in ("--set", s)]
    here, dask = base / "in_process", base / f"local{args.workers}"
    load = [os.getloadavg()[0]]
    r_here = run(["run", args.file, "--set", "experiment.threads=1", *sets, "--out",
                  str(here), "--force", "-q"])  # fmt: skip
    load.append(os.getloadavg()[0])
    r_dask = run(["run", args.file, "--set", "experiment.threads=1", *sets, "--scheduler",
                  f"local:{args.workers}", "--out", str(dask), "--force", "-q"])  # fmt: skip
    load.append(os.getloadavg()[0])
    m_here, m_dask = manifest(here), manifest(dask)
    evo_here = m_here["timings"]["phases_s"]["evolution (run x generation)"]
    phases = m_dask["timings"]["phases_s"]
    # The client loads its kernel while the workers evolve: both phases are the evolution's.
    evo_dask = phases["evolution on Dask (run x generation)"] + phases.get(
        "loading the episode kernel here, for the champions", 0.0
    )
    gens = m_here["evolution"]["generations"]
    out = {
        "file": args.file,
        "workers": args.workers,
        "sets": args.set,
        "in_process": {
            **r_here,
            "evolution_s": evo_here,
            "first_generation_s": gens[0]["wall_s"],  # with the kernel's load
            "later_generations_s": sum(g["wall_s"] for g in gens[1:]),
        },
        "dask": {**r_dask, "evolution_s": evo_dask},
        "speedup_wall": r_here["wall_s"] / r_dask["wall_s"],
        "speedup_evolution": evo_here / evo_dask,
        "tasks": task_stats(m_dask["cluster"]["tasks"], args.workers),
        "same_bytes": {n: (here / n).read_bytes() == (dask / n).read_bytes() for n in SAME},
        "load_1min": load,
        "cpus": os.cpu_count(),
    }
    print(json.dumps(out, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0 if all(out["same_bytes"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
