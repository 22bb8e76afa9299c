"""Running a sweep: each point of a config's sweep as its own run (``runner.config.sweep``).

An experiment that takes sweeps (``runner.experiments.SWEEP_KINDS``) hands its work
for one concrete config to ``run(cfg, rundir, progress, run_point)``:

- nothing swept: ``run_point`` runs in the run directory itself (one point, label "");
- a sweep: point by point, in sweep order, each in ``points/<label>/`` with its own
  resolved ``config.toml`` (no lists: ``cpg replay points/<label>`` works on it), a
  ``manifest.json``, its data (``generations.csv``, ``checkpoint.npz``,
  ``champions.npz``, ...) and its ``results.json``. So the runs of an experiment are
  sweep point x strategy x replicate; a point's runs are batched together, as in an
  unswept run, and each point's results depend only on its config and seed.

Seeds: a point's run ``(strategy, k)`` has the seed it would have unswept
(``runner.evolution.evolve.run_seed`` of the experiment seed, strategy and k), so every point
starts from the same initial populations: the points are compared on common random
numbers (a paired design), not on independent draws.

Resume: a point whose ``results.json`` is written is done and is not run again; the
others continue from their own checkpoint (``cpg resume`` of the top directory).

``merge_generations`` writes the top directory's ``generations.csv``: every point's
rows with a ``point`` column (the label), one column per swept key (named as in the
labels: ``coef``, ``mass_scale``) and ``run`` renumbered across the points, so that
the evolution figures and recording (``runner.see.figures_evolution``, ``by="coef"``)
group them by swept value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from runner import saved
from runner.config import sweep as config_sweep
from runner.config.schema import dump_config, sweep_points
from runner.rundir import CONFIG, MANIFEST, RESULTS, RunDir, new_manifest, now_iso

POINTS = "points"
GENERATIONS_CSV = "generations.csv"


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its place, label, swept values, concrete config and
    run directory (the top one when nothing is swept)."""

    index: int
    label: str
    values: dict[str, Any]
    cfg: Any
    rundir: RunDir

    @property
    def relpath(self) -> str:
        """The point's directory relative to the top run directory ("." unswept)."""
        return "." if not self.label else f"{POINTS}/{config_sweep.dirname(self.label)}"

    def columns(self, names: dict[str, str]) -> dict[str, Any]:
        """The point's swept values by their label names (``{"coef": 0.01}``)."""
        return {names[k]: _cell(v) for k, v in self.values.items()}


def _cell(v: Any) -> Any:
    return config_sweep.label_value(v) if isinstance(v, tuple) else v


def label_names(cfg) -> dict[str, str]:
    """Swept dotted key -> its name in labels and table columns."""
    return config_sweep.label_names([k for k, _ in cfg.sweep])


def points(cfg, rundir: RunDir) -> list[Point]:
    """The points of ``cfg``'s sweep with their run directories."""
    if not cfg.sweep:
        return [Point(0, "", {}, cfg, rundir)]
    values = config_sweep.point_values(dict(cfg.sweep), cfg.sweep_groups())
    out = []
    for i, ((label, point_cfg), vals) in enumerate(zip(sweep_points(cfg), values, strict=True)):
        sub = RunDir(rundir.path / POINTS / config_sweep.dirname(label))
        out.append(Point(i, label, vals, point_cfg, sub))
    return out


def todo(cfg, rundir: RunDir) -> list[Point]:
    """The points ``run`` will run (not done yet: no ``results.json``)."""
    return [
        p for p in points(cfg, rundir) if not p.label or not (p.rundir.path / RESULTS).is_file()
    ]


def run(
    cfg, rundir: RunDir, progress, run_point: Callable[[Point, Any], dict], all_points=None
) -> list[tuple[Point, dict]]:
    """Run ``run_point(point, progress) -> results`` for every point not done yet;
    returns (point, results) for all, in sweep order. ``all_points``: points built by
    the experiment (labelled, in ``points/``) instead of ``cfg``'s sweep."""
    done = []
    all_points = points(cfg, rundir) if all_points is None else all_points
    for p in all_points:
        if not p.label:
            done.append((p, run_point(p, progress)))
            continue
        if (p.rundir.path / RESULTS).is_file():
            progress.log(f"point {p.index + 1}/{len(all_points)} {p.label}: done earlier")
            done.append((p, saved.results(p.rundir.path)))
            continue
        progress.log(f"point {p.index + 1}/{len(all_points)}: {p.label}")
        p.rundir.write_text(CONFIG, dump_config(p.cfg))
        e = p.cfg.experiment
        manifest = new_manifest(e.seed, e.kind, e.name, ["(sweep point)", p.label])
        manifest["sweep_point"] = {"label": p.label, "index": p.index, "top": str(rundir.path)}
        p.rundir.write_json(MANIFEST, manifest)
        results = run_point(p, progress)
        p.rundir.write_json(RESULTS, results)
        p.rundir.update_manifest(status="complete", finished=now_iso())
        done.append((p, saved.results(p.rundir.path)))  # as saved (NaN -> null)
    return done


def merge_generations(cfg, rundir: RunDir, done: list[tuple[Point, dict]], names=None) -> None:
    """The top ``generations.csv`` of a sweep (see the module docstring); ``names``: the
    column of each of the points' value keys (default: the swept keys' label names)."""
    if names is None:
        if not cfg.sweep:
            return
        names = label_names(cfg)
    rows, offset = [], 0
    for p, _ in done:
        table = saved.rows(p.rundir.path / GENERATIONS_CSV)
        runs = sorted({(r["strategy"], r["run"]) for r in table})
        index = {key: offset + i for i, key in enumerate(runs)}
        offset += len(runs)
        for r in table:
            row = {"point": p.label, **p.columns(names)}
            row.update(r)
            row["run"] = index[(r["strategy"], r["run"])]
            row["replicate"] = r["run"]
            rows.append(row)
    rundir.write_csv(GENERATIONS_CSV, rows)
