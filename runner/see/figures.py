"""Static figures from saved data only (headless matplotlib, Agg).

Each function reads arrays an experiment already wrote (or is writing) and
saves ``figures/<name>.png`` and ``figures/<name>.svg``; nothing here
simulates; ``runner.see.plotting.save`` pins the metadata, so the same data gives the
same bytes.
``regenerate`` redraws a run directory's figures (``cpg figures``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from runner import saved
from runner.rundir import RunDir
from runner.see.plotting import FORMATS, plt, save


def example_starts(rows: list[dict], variant: str, n: int = 3) -> list[int]:
    """Up to ``n`` starts of ``variant`` showing different attractors (first of each)."""
    seen, picks = set(), []
    for r in rows:
        if r["variant"] == variant and r["attractor"] not in seen:
            seen.add(r["attractor"])
            picks.append(r["start"])
    for r in rows:  # fill up with further starts when there are fewer attractors
        if len(picks) >= n:
            break
        if r["variant"] == variant and r["start"] not in picks:
            picks.append(r["start"])
    return picks[:n]


def fig1(rundir, data: dict, rows: list[dict]) -> None:
    """Fig. 1 (a-f): phase plots of the two plotted nodes, three starts each,
    center-crossing (top) and adaptive (bottom)."""
    i, j = (int(n) for n in data["nodes"])
    fig, axes = plt.subplots(2, 3, figsize=(10, 6.4), sharex=True, sharey=True)
    for row, (variant, title) in enumerate(
        [("center_crossing", "center-crossing"), ("adaptive", "adaptive")]
    ):
        phase = data[f"{variant}_phase"]
        for col, start in enumerate(example_starts(rows, variant)):
            ax = axes[row, col]
            ax.plot(phase[start, :, 0], phase[start, :, 1], lw=0.6, color="C0")
            ax.plot(phase[start, 0, 0], phase[start, 0, 1], "o", color="C3", ms=3)
            ax.plot(phase[start, -1, 0], phase[start, -1, 1], "s", color="k", ms=3)
            r = next(r for r in rows if r["variant"] == variant and r["start"] == start)
            kind = "limit cycle" if r["oscillating"] else "fixed point"
            ax.set_title(f"{'abcdef'[3 * row + col]}) {title}, start {start}: {kind}", fontsize=8)
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
    for ax in axes[-1]:
        ax.set_xlabel(f"output of node {i}")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"output of node {j}")
    fig.suptitle("Fig. 1: robustness against initial conditions (o start, ■ end)")
    fig.tight_layout()
    save(rundir, fig, "fig1")


def fig2(rundir, data: dict, variances: list[float]) -> None:
    """Fig. 2: phase plots of the plotted nodes per noise variance (rows) and run
    (columns, up to three)."""
    phase = data["phase"]  # [n_var, n_runs, T, 2]
    n_var, n_runs = phase.shape[:2]
    cols = min(n_runs, 3)
    fig, axes = plt.subplots(n_var, cols, figsize=(3.3 * cols, 3.0 * n_var), squeeze=False)
    i, j = (int(n) for n in data["nodes"])
    for a, var in enumerate(variances):
        for b in range(cols):
            ax = axes[a, b]
            ax.plot(phase[a, b, :, 0], phase[a, b, :, 1], lw=0.4)
            ax.set_title(f"variance {var:g}, run {b}", fontsize=8)
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
            ax.set_xlabel(f"node {i}", fontsize=7)
            ax.set_ylabel(f"node {j}", fontsize=7)
    fig.suptitle("Fig. 2: the adaptive network under Gaussian node noise")
    fig.tight_layout()
    save(rundir, fig, "fig2")


_CENSUS_ORDER = ("random", "center_crossing", "adaptive_literal", "adaptive_relax", "adaptive")


def census_variants(settings: list[dict]) -> list[str]:
    """The census variants in a fixed order (results.json sorts its keys, the
    experiment does not: the figure must not depend on which one it read)."""
    names = set(settings[0]["fraction_oscillating"])
    return [n for n in _CENSUS_ORDER if n in names] + sorted(names - set(_CENSUS_ORDER))


def census(rundir, settings: list[dict]) -> None:
    """Bar chart of the fraction of oscillating networks per variant and setting."""
    names = census_variants(settings)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    width = 0.8 / len(settings)
    x = np.arange(len(names))
    for k, s in enumerate(settings):
        values = [s["fraction_oscillating"][n] for n in names]
        label = f"N = {s['n_neurons']}, tau in {list(s['tau_range'])}"
        bars = ax.bar(x + k * width, values, width, label=label)
        ax.bar_label(bars, fmt="%.3f", fontsize=7)
    ax.set_xticks(x + width * (len(settings) - 1) / 2, names, fontsize=8)
    ax.set_ylabel("fraction oscillating")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    ax.set_title("Oscillation census (Mathayomchan & Beer 2002 protocol)")
    fig.tight_layout()
    save(rundir, fig, "census")


# ---------------------------------------------------------------------------
# cpg figures: every figure of a run directory, from its saved data.


def _fig1_from(rundir) -> None:
    data, rows = saved.fig1(rundir.path)
    fig1(rundir, data, rows)


def _fig2_from(rundir) -> None:
    data, variances = saved.fig2(rundir.path)
    fig2(rundir, data, variances)


def _census_from(rundir) -> None:
    census(rundir, saved.census(rundir.path))


# kind -> [(figure name, function drawing it from the run directory)]
FIGURES: dict[str, list[tuple[str, object]]] = {
    "fig1_initial_conditions": [("fig1", _fig1_from)],
    "fig2_noise": [("fig2", _fig2_from)],
    "oscillation_census": [("census", _census_from)],
}


def regenerate(path) -> tuple[list[Path], list[tuple[str, str]]]:
    """Redraw every figure of the run directory ``path`` from its saved data.

    Returns (files written, [(figure, reason skipped)]). Raises
    ``saved.MissingData`` when ``path`` names no experiment kind.
    """
    rundir = RunDir(path)
    written, skipped = [], []
    todo = list(FIGURES.get(saved.kind(path), []))
    if saved.has_evolution(path):
        # deferred: its node_groups import brings rerun (0.4 s), which the other kinds' do not
        from runner.see import figures_evolution

        todo += figures_evolution.figures_of(path)
    for name, draw in todo:
        try:
            draw(rundir)
        except saved.MissingData as e:
            skipped.append((name, str(e)))
            continue
        written += [rundir.path / "figures" / f"{name}.{fmt}" for fmt in FORMATS]
    return written, skipped
