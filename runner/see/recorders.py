"""``recording.rrd`` of a run directory, one recorder per experiment kind.

Each recorder reads what the experiment saved (``runner.saved``), logs it
columnar (``runner.see.recording``) and gives the file a default blueprint that
lays out its figure:

- Fig. 1: the two plotted nodes' phase plots for three starts of each variant
  (a-c center-crossing, d-f adaptive), the state moving along its orbit with
  the time cursor, and the nodes' activation time series;
- Fig. 2: the phase plots per noise variance (rows) and run (columns), and
  the plotted node's activation per variance;
- census: bar charts of the fraction of oscillating networks per variant and
  setting, with a table of the numbers next to the paper's;
- evolution studies (a ``generations.csv``): fitness curves per strategy (best
  and average per generation, mean over runs with +- one standard deviation,
  and every run's best) and the champions' table; each champion replay
  (``cpg replay``) is its own ``replays/<champion>.rrd``, opened with it by
  ``cpg view DIR``.

``RECORDERS`` maps ``experiment.kind`` to a recorder ``(run_dir) -> Path``;
``record_run`` picks it from the run directory's manifest.
"""

from __future__ import annotations

import re
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from runner import saved
from runner.see import figures
from runner.see.recording import STEP, log_series, open_rrd, time_columns

RECORDING = "recording.rrd"
_C0, _C1, _C3 = (31, 119, 180), (255, 127, 14), (214, 39, 40)
_NODE_COLORS = ((31, 119, 180), (255, 127, 14))
_FRAME = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
_VARIANT_TITLES = {"center_crossing": "center-crossing", "adaptive": "adaptive"}


def _phase_plot(rec, path: str, phase: np.ndarray, idx, nodes: tuple[int, int]) -> None:
    """A unit-square phase plot at ``path``: the whole orbit (static), its start
    and end, and the current state over time. y points up (a flip below ``path``)."""
    plot = f"{path}/plot"
    rec.log(plot, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    rec.log(f"{plot}/frame", rr.LineStrips2D([_FRAME], colors=[(128, 128, 128)]), static=True)
    rec.log(
        f"{plot}/axes",
        rr.Points2D(
            [[0.5, -0.06], [-0.08, 0.5]],
            radii=0.0,
            colors=[(200, 200, 200)] * 2,
            labels=[f"node {nodes[0]}", f"node {nodes[1]}"],
            show_labels=True,
        ),
        static=True,
    )
    xy = np.asarray(phase, dtype=np.float32)
    rec.log(f"{plot}/orbit", rr.LineStrips2D([xy], colors=[_C0], radii=0.003), static=True)
    rec.log(
        f"{plot}/start_end",
        rr.Points2D([xy[0], xy[-1]], colors=[_C3, (0, 0, 0)], radii=0.015, labels=["start", "end"]),
        static=True,
    )
    rec.log(f"{plot}/state", rr.Points2D.from_fields(colors=[_C3], radii=0.02), static=True)
    rec.send_columns(f"{plot}/state", indexes=idx, columns=rr.Points2D.columns(positions=xy))


def _phase_view(path: str, name: str) -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        origin=path,
        name=name,
        visual_bounds=rrb.VisualBounds2D(x_range=[-0.12, 1.05], y_range=[-1.05, 0.16]),
    )


# ---------------------------------------------------------------------------
# Fig. 1


def record_fig1(run_dir: str | Path) -> Path:
    data, rows = saved.fig1(run_dir)
    nodes = tuple(int(n) for n in data["nodes"])
    dt = float(data["time"][1] - data["time"][0]) if len(data["time"]) > 1 else 1.0
    idx = time_columns(len(data["time"]), dt)
    views, series = [], []
    for row, variant in enumerate(("center_crossing", "adaptive")):
        phase = data[f"{variant}_phase"]
        picks = figures.example_starts(rows, variant)
        for col, start in enumerate(picks):
            r = next(r for r in rows if r["variant"] == variant and r["start"] == start)
            kind = "limit cycle" if r["oscillating"] else "fixed point"
            title = f"{'abcdef'[3 * row + col]}) {_VARIANT_TITLES[variant]}, start {start}: {kind}"
            views.append((f"fig1/{variant}/start{start}", title, phase[start]))
        series.append((variant, picks, phase))
    layout = rrb.Vertical(
        rrb.Grid(*[_phase_view(p, t) for p, t, _ in views], grid_columns=3),
        rrb.Horizontal(
            *[
                rrb.TimeSeriesView(
                    origin=f"fig1/{v}/activation",
                    name=f"{_VARIANT_TITLES[v]}: outputs of nodes {nodes[0]}, {nodes[1]}",
                )
                for v, _, _ in series
            ]
        ),
        row_shares=[3, 1],
    )
    bp = rrb.Blueprint(layout, rrb.TimePanel(state="collapsed"), collapse_panels=True)
    out = Path(run_dir) / RECORDING
    with open_rrd(out, bp) as rec:
        for path, _, phase in views:
            _phase_plot(rec, path, phase, idx, nodes)
        for variant, picks, phase in series:
            for start in picks:
                log_series(
                    rec,
                    f"fig1/{variant}/activation/start{start}",
                    phase[start],
                    idx,
                    names=[f"start {start}, node {n}" for n in nodes],
                    colors=_NODE_COLORS,
                )
    return out


# ---------------------------------------------------------------------------
# Fig. 2


def record_fig2(run_dir: str | Path) -> Path:
    data, variances = saved.fig2(run_dir)
    phase, out_node = data["phase"], data["node_output"]  # [n_var, n_runs, T, 2], [.., T]
    nodes = tuple(int(n) for n in data["nodes"])
    t = data["time"]
    idx = time_columns(len(t), float(t[1] - t[0]) if len(t) > 1 else 1.0)
    cols = min(phase.shape[1], 3)
    grid = [
        _phase_view(f"fig2/var{a}/run{b}", f"variance {var:g}, run {b}")
        for a, var in enumerate(variances)
        for b in range(cols)
    ]
    plots = [
        rrb.TimeSeriesView(
            origin=f"fig2/var{a}/activation", name=f"variance {v:g}: node {nodes[0]}"
        )
        for a, v in enumerate(variances)
    ]
    layout = rrb.Vertical(
        rrb.Grid(*grid, grid_columns=cols), rrb.Horizontal(*plots), row_shares=[3, 1]
    )
    bp = rrb.Blueprint(layout, rrb.TimePanel(state="collapsed"), collapse_panels=True)
    out = Path(run_dir) / RECORDING
    with open_rrd(out, bp) as rec:
        for a in range(len(variances)):
            for b in range(cols):
                _phase_plot(rec, f"fig2/var{a}/run{b}", phase[a, b], idx, nodes)
            log_series(
                rec,
                f"fig2/var{a}/activation",
                out_node[a, :cols].T,
                idx,
                names=[f"run {b}" for b in range(cols)],
                colors=[_C0, _C1, _C3][:cols],
                width=1.0,
            )
    return out


# ---------------------------------------------------------------------------
# Census


def _census_table(settings: list[dict]) -> str:
    names = figures.census_variants(settings)
    head = "| setting | " + " | ".join(names) + " |\n|---|" + "---|" * len(names) + "\n"
    body = ""
    for s in settings:
        cells = " | ".join(f"{s['fraction_oscillating'][n]:.3f}" for n in names)
        body += f"| N = {s['n_neurons']}, tau in {list(s['tau_range'])} | {cells} |\n"
    paper = (
        "\nMathayomchan & Beer (2002), N = 5, tau in [0.5, 10]: center-crossing 0.266, "
        "random 0.012.\n"
    )
    return "# Oscillation census\n\nFraction of networks that oscillate.\n\n" + head + body + paper


def record_census(run_dir: str | Path) -> Path:
    settings = saved.census(run_dir)
    names = figures.census_variants(settings)
    bars = [
        rrb.BarChartView(
            origin=f"census/setting{k}",
            name=f"N = {s['n_neurons']}, tau in {list(s['tau_range'])}: " + " | ".join(names),
        )
        for k, s in enumerate(settings)
    ]
    layout = rrb.Horizontal(rrb.Vertical(*bars), rrb.TextDocumentView(origin="census/table"))
    bp = rrb.Blueprint(layout, collapse_panels=True)
    out = Path(run_dir) / RECORDING
    with open_rrd(out, bp) as rec:
        for k, s in enumerate(settings):
            values = np.array([s["fraction_oscillating"][n] for n in names])
            rec.log(
                f"census/setting{k}",
                rr.BarChart(values, abscissa=np.arange(len(names)), color=_C0),
                static=True,
            )
        rec.log(
            "census/table",
            rr.TextDocument(_census_table(settings), media_type="text/markdown"),
            static=True,
        )
    return out


# ---------------------------------------------------------------------------
# Evolution studies: fitness curves and champions.

_LIGHT_RED, _LIGHT_BLUE, _GREY = (240, 150, 150), (150, 190, 225), (110, 110, 110)


def _champion_table(run_dir: Path) -> str:
    try:
        champs = saved.champions(run_dir)
    except saved.MissingData:
        return "# Champions\n\nNo champions.npz yet (the evolution has not finished).\n"
    lines = [
        "# Champions",
        "",
        "| run | seed | best fitness (m) | generation |",
        "|---|---|---|---|",
    ]
    for key, c in champs.items():
        f = np.asarray(c.get("generation_fitness", [np.nan]), dtype=float)
        g = int(np.nanargmax(f)) if np.isfinite(f).any() else -1
        seed = int(c["seed"]) if "seed" in c else ""
        lines.append(f"| {key} | {seed} | {np.nanmax(f):.3f} | {g} |")
    lines += ["", "Replay one: `cpg replay DIR --strategy S --run K`."]
    return "\n".join(lines) + "\n"


def _log_curves(rec, label: str, c: dict) -> None:
    """Mean over runs of the best and the average fitness per generation, each
    with mean +- one standard deviation (thin), and every run's best (grey)."""
    best, avg = c["best"], c["mean"]
    idx = [rr.TimeColumn("generation", sequence=np.arange(best.shape[1]))]
    with np.errstate(all="ignore"):  # generations no run reached are all-NaN
        bm, bs = np.nanmean(best, 0), np.nanstd(best, 0)
        am, as_ = np.nanmean(avg, 0), np.nanstd(avg, 0)
    n = len(best)
    log_series(
        rec,
        f"fitness/{label}/summary",
        np.stack([bm, bm - bs, bm + bs, am, am - as_, am + as_], -1),
        idx,
        names=["best (mean)", "best - sd", "best + sd", "average (mean)", "avg - sd", "avg + sd"],
        colors=[_C3, _LIGHT_RED, _LIGHT_RED, _C0, _LIGHT_BLUE, _LIGHT_BLUE],
        width=[2.5, 0.8, 0.8, 2.5, 0.8, 0.8],
    )
    log_series(
        rec,
        f"fitness/{label}/runs",
        best.T if n else best,
        idx,
        names=[f"run {r}: best" for r in c.get("runs", range(n))],
        colors=[_GREY] * n,
        width=0.5,
    )


def _label(by: str, key) -> str:
    """An entity-path-safe label of a group of runs."""
    text = f"coef_{key:g}" if by == "coef" else str(key)
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def record_evolution(run_dir: str | Path) -> Path:
    """Fitness curves per strategy (or per ``coef`` in a sweep) from
    ``generations.csv`` and the champions' table. Champion replays are their own
    recordings (``replays/*.rrd`` from ``cpg replay``, on the ``step`` timeline
    where these curves are on ``generation``); ``cpg view DIR`` opens them all."""
    run_dir = Path(run_dir)
    with open(run_dir / saved.GENERATIONS_CSV, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    # A coef sweep (Fig. 10), another sweep (runner.evolution.sweep's "point" labels), or Table 2.
    by = next((c for c in ("coef", "point") if c in header), "strategy")
    curves = saved.evolution_curves(run_dir, by=by)
    curves = {_label(by, k): c for k, c in curves.items()}
    views = [
        rrb.TimeSeriesView(
            origin=f"fitness/{label}",
            name=f"{label}: best (red) and average (blue), mean over {len(c['best'])} runs +- sd",
            plot_legend=rrb.PlotLegend(visible=False),
        )
        for label, c in curves.items()
    ]
    layout = rrb.Vertical(
        rrb.Horizontal(*views), rrb.TextDocumentView(origin="champions"), row_shares=[3, 2]
    )
    bp = rrb.Blueprint(
        layout, rrb.TimePanel(timeline="generation", state="collapsed"), collapse_panels=True
    )
    out = run_dir / RECORDING
    with open_rrd(out, bp) as rec:
        for label, c in curves.items():
            _log_curves(rec, label, c)
        rec.log(
            "champions",
            rr.TextDocument(_champion_table(run_dir), media_type="text/markdown"),
            static=True,
        )
    return out


# ---------------------------------------------------------------------------


RECORDERS: dict[str, Callable[[str | Path], Path]] = {
    "fig1_initial_conditions": record_fig1,
    "fig2_noise": record_fig2,
    "oscillation_census": record_census,
}


def record_run(run_dir: str | Path) -> Path | None:
    """Write ``run_dir/recording.rrd`` from its saved data; None when the kind
    has no recorder. Raises ``saved.MissingData`` when data is missing."""
    recorder = recorder_for(run_dir)
    return None if recorder is None else recorder(run_dir)


def recorder_for(run_dir: str | Path):
    """The recorder of a run directory's kind; any evolution study (one with a
    ``generations.csv``) gets ``record_evolution``."""
    recorder = RECORDERS.get(saved.kind(run_dir))
    if recorder is None and saved.has_evolution(run_dir):
        recorder = record_evolution
    return recorder


def record_after_run(rundir, progress) -> None:
    """The ``cpg run`` hook: ``recording.rrd`` from what the run saved, timed as
    the phase ``recording``. A failure is reported (traceback in
    ``recording-error.log``) but does not fail the run: the data is saved and
    ``cpg view DIR`` retries."""
    try:
        recorder = recorder_for(rundir.path)
    except saved.MissingData:
        return
    if recorder is None:
        return
    try:
        with progress.phase("recording"):
            recorder(rundir.path)
    except Exception as exc:
        rundir.write_text("recording-error.log", traceback.format_exc())
        line = f"{type(exc).__name__}: {exc}".splitlines()[0]
        progress.error(f"cpg: warning: recording.rrd not written: {line}")


__all__ = ["RECORDERS", "RECORDING", "STEP", "record_after_run", "record_run"]
