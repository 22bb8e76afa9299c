"""Figures of the evolution studies (Santos & Campo 2012, Figs. 5-10), from saved data.

- Fig. 5: best and average fitness per generation of each strategy, the mean
  over runs with the spread (one standard deviation) shaded;
- Figs. 6-8: a filmstrip of the gait (stick-figure snapshots of the body,
  side view, through the swing and stand phases) over the activation of the
  hip nodes (solid) and knee nodes (dashed) in the same steps;
- Fig. 9: hip and knee node activations for several adaptation coefficients;
- Fig. 10: final best and average fitness against the adaptation coefficient.

The functions take arrays (``curves``: ``{label: {"best": [runs, gens],
"mean": [runs, gens]}}``; trajectories: ``runner.measure.trajectory.BipedTrajectory``
with its ``physics.model.BipedModel``); ``runner.saved`` reads them from a run
directory. Saving goes through ``runner.see.plotting.save`` (PNG and SVG, pinned
metadata).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from physics.model import quat_to_mat
from runner import saved
from runner.measure import trajectory
from runner.see.plotting import plt, save
from runner.see.recording import node_groups

_STRATEGY_TITLES = {
    "random": "(1) random CTRNNs",
    "center_crossing": "(2) initial center-crossing",
    "adaptive": "(3) run-time adaptive center-crossing",
}
_LEFT, _RIGHT = "C0", "C1"


def _band(ax, x, runs: np.ndarray, color, label, style="-") -> None:
    runs = np.asarray(runs, dtype=float)
    with np.errstate(all="ignore"):  # generations no run reached are all-NaN
        mean, std = np.nanmean(runs, axis=0), np.nanstd(runs, axis=0)
    ax.plot(x, mean, style, color=color, lw=1.4, label=label)
    if len(runs) > 1:
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.18, lw=0)


def fig5(rundir, curves: dict[str, dict[str, np.ndarray]], name: str = "fig5") -> None:
    """Fig. 5: one panel per strategy, best (solid) and population average
    (dashed) fitness per generation, mean over runs +- one standard deviation."""
    labels = list(curves)
    fig, axes = plt.subplots(
        1, len(labels), figsize=(3.6 * len(labels), 3.4), sharey=True, squeeze=False
    )
    for ax, label in zip(axes[0], labels, strict=True):
        c = curves[label]
        gens = np.arange(np.shape(c["best"])[1])
        n_runs = len(c["best"])
        _band(ax, gens, c["best"], "C3", "best")
        _band(ax, gens, c["mean"], "C0", "average", "--")
        ax.set_title(f"{_STRATEGY_TITLES.get(label, label)}\n({n_runs} runs)", fontsize=9)
        ax.set_xlabel("generation")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("fitness: distance walked in 8 s (m)")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.suptitle("Fig. 5: fitness per generation (mean over runs, band: one std)", fontsize=10)
    fig.tight_layout()
    save(rundir, fig, name)


def _last(runs: np.ndarray) -> np.ndarray:
    """Each run's value at the last generation it reached."""
    runs = np.asarray(runs, dtype=float)
    return np.array([r[np.isfinite(r)][-1] if np.isfinite(r).any() else np.nan for r in runs])


def fig10(rundir, sweep: dict[float, dict[str, np.ndarray]], name: str = "fig10") -> None:
    """Fig. 10: final-generation best and average fitness against the
    adaptation coefficient ``coef`` (mean over runs, error bars one std)."""
    coefs = sorted(sweep)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for key, color, label in (("best", "C3", "best individual"), ("mean", "C0", "average")):
        final = [_last(sweep[c][key]) for c in coefs]
        ax.errorbar(
            coefs,
            [f.mean() for f in final],
            yerr=[f.std() for f in final],
            color=color,
            marker="o",
            ms=4,
            capsize=3,
            label=label,
        )
    runs = sorted({len(sweep[c]["best"]) for c in coefs})
    ax.set_xscale("log")
    ax.set_xlabel("adaptation coefficient coef")
    ax.set_ylabel("final fitness (m)")
    ax.set_title(f"Fig. 10: fitness against coef ({'/'.join(map(str, runs))} runs each)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(rundir, fig, name)


# ---------------------------------------------------------------------------
# Stick figures (Figs. 6-8)


def _geom_outline(model, g: int, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """A geom's side-view (x, z) outline in the world: cylinders and capsules as
    their axis segment, boxes as their side rectangle, spheres as a circle."""
    r_g = rot @ quat_to_mat(model.geom_quat[g])
    c = pos + rot @ model.geom_pos[g]
    size = model.geom_size[g]
    kind = model.geom_type[g]
    if kind in ("cylinder", "capsule"):
        half = r_g @ np.array([0.0, 0.0, size[1]])
        pts = np.array([c - half, c + half])
    elif kind == "box":
        ex = r_g @ np.array([size[0], 0.0, 0.0])
        ez = r_g @ np.array([0.0, 0.0, size[2]])
        pts = np.array([c - ex - ez, c + ex - ez, c + ex + ez, c - ex + ez, c - ex - ez])
    else:
        a = np.linspace(0, 2 * np.pi, 25)
        pts = c + size[0] * np.stack([np.cos(a), np.zeros_like(a), np.sin(a)], -1)
    return pts[:, [0, 2]]


def _draw_pose(ax, model, traj, k: int, dx: float) -> None:
    """Biped at step ``k``, shifted by ``dx`` along x."""
    for g in range(model.n_geoms):
        b = int(model.geom_body[g])
        name = model.body_name[b]
        if name.startswith("right"):
            color = _RIGHT
        elif name.startswith("left"):
            color = _LEFT
        else:
            color = "0.35"
        rot = quat_to_mat(traj.body_quat[k, b])
        xz = _geom_outline(model, g, np.asarray(traj.body_pos[k, b]), rot)
        is_limb = model.geom_type[g] in ("cylinder", "capsule")
        ax.plot(xz[:, 0] + dx, xz[:, 1], color=color, lw=2.2 if is_limb else 1.0)


def snapshot_steps(n_steps: int, first: int = 0, count: int = 8, every: int | None = None):
    """``count`` evenly spaced steps from ``first`` (every ``every`` steps if given)."""
    every = every or max(1, (n_steps - first) // count)
    return [s for s in range(first, n_steps, every)][:count]


def filmstrip(
    rundir,
    model,
    traj,
    name: str,
    title: str,
    steps: list[int] | None = None,
    slope_deg: float = 0.0,
) -> None:
    """Figs. 6-8: snapshots of the biped (side view, left limbs blue, right
    orange) at ``steps``, side by side, over the activation of the hip nodes
    (solid) and knee nodes (dashed) through the same steps (complete biped: the
    other nodes dotted, as Fig. 8 shows feet and shoulders too)."""
    steps = steps or snapshot_steps(traj.n_steps)
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(9, 5.6), gridspec_kw={"height_ratios": [3, 2]}, constrained_layout=True
    )
    # Frames side by side, as in the paper: each pose relative to its own base,
    # ``gap`` apart; on a slope the ground under frame i is the slope's line.
    base_x = np.asarray(traj.body_pos)[:, 0, 0]
    gap = 1.0
    s = np.tan(np.deg2rad(slope_deg))
    for i, k in enumerate(steps):
        dx = i * gap - base_x[k]
        _draw_pose(top, model, traj, k, dx)
        xs = np.array([base_x[k] - 0.45, base_x[k] + 0.45])
        top.plot(xs + dx, xs * s, color="0.5", lw=1)
        top.annotate(
            f"step {k}",
            (i * gap, base_x[k] * s),
            xytext=(0, -14),
            textcoords="offset points",
            ha="center",
            fontsize=7,
            color="0.3",
        )
    top.set_aspect("equal")
    top.set_xlim(-0.6, (len(steps) - 1) * gap + 0.6)
    top.set_xticks([])
    top.set_ylabel("z (m)")
    top.set_title(title, fontsize=10)
    _activation_axes(bottom, model, traj, steps[0], steps[-1] + 1, others=model.n_joints > 6)
    for k in steps:
        bottom.axvline(k, color="0.85", lw=0.8, zorder=0)
    save(rundir, fig, name)


def _activation_axes(ax, model, traj, lo: int, hi: int, others: bool = False) -> None:
    """Hip nodes solid, knee nodes dashed (and, with ``others``, the remaining
    nodes dotted: Fig. 8's feet and shoulders)."""
    groups = node_groups(model)
    t = np.arange(lo, hi) + traj.start_step
    styles = [("-", "hip"), ("--", "knee")] + ([(":", "other")] if others else [])
    for style, key in styles:
        for i in groups[key]:
            name = model.joint_name[i]
            color = (
                _LEFT if name.startswith("left") else _RIGHT if name.startswith("right") else "C2"
            )
            ax.plot(t, traj.activation[lo:hi, i], style, color=color, lw=1.3, label=name)
    ax.set_xlabel("step")
    ax.set_ylabel("node output")
    ax.set_ylim(0, 1)
    if ax.get_legend_handles_labels()[0]:  # the test-only chain body has no hips or knees
        ax.legend(fontsize=7, ncol=5, loc="upper right")
    ax.grid(alpha=0.3)


def fig9(rundir, model, trajs: dict[float, object], n_steps: int = 200, name: str = "fig9"):
    """Fig. 9: hip (solid) and knee (dashed) node activations, one row per
    adaptation coefficient, over the first ``n_steps`` control steps."""
    coefs = sorted(trajs)
    fig, axes = plt.subplots(len(coefs), 1, figsize=(8, 2.2 * len(coefs)), squeeze=False)
    for ax, coef in zip(axes[:, 0], coefs, strict=True):
        tr = trajs[coef]
        _activation_axes(ax, model, tr, 0, min(n_steps, tr.n_steps))
        ax.set_title(f"coef = {coef:g}", fontsize=9)
    fig.suptitle("Fig. 9: hip (solid) and knee (dashed) node activations", fontsize=10)
    fig.tight_layout()
    save(rundir, fig, name)


# ---------------------------------------------------------------------------
# cpg figures: what an evolution run directory can show.


def _gait_title(model, meta: dict, name: str) -> str:
    slope = float(meta.get("slope_deg", 0.0))
    paper = "Fig. 8" if model.kind == "complete" else "Fig. 7" if slope else "Fig. 6"
    fit = meta.get("fitness")
    fit_text = f", fitness {fit:.3f} m" if isinstance(fit, (int, float)) else ""
    where = f"slope {slope:g} deg" if slope else "flat ground"
    return f"{name} (as {paper}): {model.kind} biped, {where}{fit_text}"


def figures_of(path) -> list[tuple[str, object]]:
    """(name, draw(rundir)) of every figure the saved evolution data allows:
    Fig. 5 (or Fig. 10 for a coef sweep), a gait filmstrip per replay, and
    Fig. 9 when replays of two or more ``coef`` values are saved."""
    path = Path(path)
    out = []

    with open(path / saved.GENERATIONS_CSV, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    # A sweep's runs (runner.evolution.sweep: a "point" column) are compared per point.
    by = "point" if "point" in header else "strategy"

    def draw_fig5(rundir):
        fig5(rundir, saved.evolution_curves(rundir.path, by=by))

    def draw_fig10(rundir):
        fig10(rundir, saved.evolution_curves(rundir.path, by="coef"))

    out.append(("fig10", draw_fig10) if "coef" in header else ("fig5", draw_fig5))
    replays = sorted((path / "replays").glob("*.npz"))
    by_coef = {}
    for npz in replays:
        with np.load(npz, allow_pickle=False) as f:
            coef = json.loads(str(f["meta"])).get("coef")
        if isinstance(coef, (int, float)):
            by_coef.setdefault(float(coef), npz)
    if len(by_coef) >= 2:

        def draw_fig9(rundir):
            loaded = {c: trajectory.load(p) for c, p in by_coef.items()}
            model = next(iter(loaded.values()))[0]
            fig9(rundir, model, {c: t for c, (_, t, _) in loaded.items()})

        out.append(("fig9", draw_fig9))
    for npz in replays:

        def draw_gait(rundir, npz=npz):
            model, traj, meta = trajectory.load(npz)
            title = _gait_title(model, meta, npz.stem)
            filmstrip(
                rundir,
                model,
                traj,
                f"gait_{npz.stem}",
                title,
                slope_deg=float(meta.get("slope_deg", 0.0)),
            )

        out.append((f"gait_{npz.stem}", draw_gait))
    return out
