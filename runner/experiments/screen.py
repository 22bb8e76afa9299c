"""The walker screen: a designed sweep over the paper's open readings (issue: walkers).

``experiment.kind = "walkers_screen"`` runs a ``paper_evolution`` sweep
(``runner.experiments.paper``: per point, short GA runs, every champion replayed and its
gait classified by ``runner.measure.gait``) over the keys of a fractional factorial design, given
as one ``experiment.sweep_zip`` group of equally long lists (a row per design point). Then:

- per point: best fitness (mean over runs), the fraction of runs whose champion is a
  walker, and the gait classes of the champions (``tables/points.md``, from ``paper``);
- **main effects**: per swept key and level, the mean of each response over the design
  points at that level, and the effect (the last level's mean minus the first's, levels
  in the order the file lists them) -> ``tables/main_effects.md|csv`` and
  ``figures/main_effects.png|svg``. A point that is alone at a level of some key (a
  reference point, such as the paper-literal reading added to a two-level design) is
  reported with the points but left out of the main effects, which would otherwise mix
  it into every other key's levels.
"""

from __future__ import annotations

import numpy as np

from runner.experiments import paper
from runner.see.plotting import plt, save

RESPONSES = (
    ("best_mean", "best fitness (m)"),
    ("walker_fraction", "walker fraction"),
    ("in_band_fraction", "8-s fraction"),
    ("heldout_walk_fraction", "held-out replays walking"),
    ("robust_fraction", "robust-walker fraction"),
)


def run(cfg, rundir, progress) -> dict:
    results = paper.run(cfg, rundir, progress)
    rows = point_responses(results["points"])
    effects = main_effects(cfg, rows)
    with progress.phase("main effects"):
        write_effects(rundir, cfg, rows, effects)
        draw_effects(rundir, effects)
    for e in effects:
        progress.log(
            f"main effect of {e['key']} ({e['low']} -> {e['high']}): best "
            f"{e['best_mean_effect']:+.2f} m, walkers {e['walker_fraction_effect']:+.2f}"
        )
    results["screen"] = {"points": rows, "main_effects": effects}
    return results


def point_responses(points: list[dict]) -> list[dict]:
    """Per design point: its swept values and the responses over its runs' champions."""
    rows = []
    for res in points:
        champs = res["champions"]
        classes = [c["gait_class"] for c in champs]
        best = [c["fitness"] for c in champs]
        rob = [c.get("robustness") for c in champs]
        measured = all(rob)
        rows.append(
            {
                "point": res["label"],
                "values": res["values"],
                "runs": len(champs),
                "best_mean": float(np.mean(best)),
                "best_max": float(np.max(best)),
                "walker_fraction": classes.count("walker") / len(champs),
                "in_band_fraction": sum(c in ("walker", "shuffler") for c in classes) / len(champs),
                "heldout_walk_fraction": (
                    float(np.mean([r["walkers"] / r["trials"] for r in rob]))
                    if measured
                    else float("nan")
                ),
                "robust_fraction": (
                    float(np.mean([r["robust"] for r in rob])) if measured else float("nan")
                ),
                "heldout_walkers": [r["walkers"] for r in rob] if measured else None,
                "classes": classes,
                "hip_periods": [c["gait"]["hip_period_steps"] for c in champs],
                "distances": [c["gait"]["distance_m"] for c in champs],
                "durations": [c["gait"]["duration_s"] for c in champs],
            }
        )
    return rows


def _design(rows: list[dict]) -> list[dict]:
    """The rows that are not alone at a level of some key (see the module docstring)."""
    keys = list(rows[0]["values"]) if rows else []
    count = {k: {} for k in keys}
    for r in rows:
        for k in keys:
            v = r["values"][k]
            count[k][v] = count[k].get(v, 0) + 1
    return [r for r in rows if all(count[k][r["values"][k]] > 1 for k in keys)]


def main_effects(cfg, rows: list[dict]) -> list[dict]:
    """Per swept key: the mean response at each level over the design points."""
    design = _design(rows)
    out = []
    for key in design[0]["values"] if design else {}:
        levels = []
        for r in design:
            if r["values"][key] not in levels:
                levels.append(r["values"][key])
        entry = {"key": key, "levels": levels, "low": levels[0], "high": levels[-1]}
        for name, _ in RESPONSES:
            means = [
                float(np.mean([r[name] for r in design if r["values"][key] == v])) for v in levels
            ]
            entry[f"{name}_by_level"] = means
            entry[f"{name}_effect"] = means[-1] - means[0]
        out.append(entry)
    out.sort(key=lambda e: -abs(e["walker_fraction_effect"]) - 1e-3 * abs(e["best_mean_effect"]))
    return out


def write_effects(rundir, cfg, rows: list[dict], effects: list[dict]) -> None:
    evo = cfg.evolution
    rundir.write_csv(
        "tables/main_effects.csv",
        [
            {
                "key": e["key"],
                "low": e["low"],
                "high": e["high"],
                **{f"{n}_low": e[f"{n}_by_level"][0] for n, _ in RESPONSES},
                **{f"{n}_high": e[f"{n}_by_level"][-1] for n, _ in RESPONSES},
                **{f"{n}_effect": e[f"{n}_effect"] for n, _ in RESPONSES},
            }
            for e in effects
        ],
    )
    n_design = len(_design(rows))
    lines = [
        f"# {cfg.experiment.name}: main effects",
        "",
        f"{len(rows)} points ({n_design} in the design), {evo.runs} runs x {evo.population} x "
        f"{evo.generations} each (adaptive CTRNNs unless the file says otherwise). Effect = "
        "mean at the second level minus mean at the first, over the design points.",
        "",
        "| key | levels | " + " | ".join(f"{label} | effect" for _, label in RESPONSES) + " |",
        "|---|---|" + "---|---|" * len(RESPONSES),
    ]
    for e in effects:
        cells = []
        for name, _ in RESPONSES:
            by = e[f"{name}_by_level"]
            cells += [" → ".join(f"{x:.2f}" for x in by), f"{e[f'{name}_effect']:+.2f}"]
        levels = " / ".join(str(v) for v in e["levels"])
        lines.append(f"| {e['key']} | {levels} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Points",
        "",
        "| point | best (mean, max) | walkers | champions' gait classes | held-out replays "
        "walking | robust walkers | hip periods (steps) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        periods = ", ".join("n/a" if p is None else f"{p:.0f}" for p in r["hip_periods"])
        held = r.get("heldout_walkers")
        held = "n/a" if held is None else ", ".join(str(w) for w in held)
        lines.append(
            f"| {r['point']} | {r['best_mean']:.2f}, {r['best_max']:.2f} | "
            f"{r['walker_fraction']:.2f} | {', '.join(r['classes'])} | {held} | "
            f"{r['robust_fraction']:.2f} | {periods} |"
        )
    rundir.write_text("tables/main_effects.md", "\n".join(lines) + "\n")


def draw_effects(rundir, effects: list[dict]) -> None:
    """One panel per response: each key's level means, joined (a main-effects plot)."""
    if not effects:
        return
    fig, axes = plt.subplots(
        1, len(RESPONSES), figsize=(4.2 * len(RESPONSES), 0.45 * len(effects) + 2)
    )
    ys = np.arange(len(effects))[::-1]
    for ax, (name, label) in zip(axes, RESPONSES, strict=True):
        for y, e in zip(ys, effects, strict=True):
            by = e[f"{name}_by_level"]
            ax.plot([by[0], by[-1]], [y, y], color="0.6", lw=1)
            ax.plot(by[0], y, "o", color="tab:blue", label="first level" if y == ys[0] else None)
            ax.plot(by[-1], y, "s", color="tab:red", label="second level" if y == ys[0] else None)
        ax.set_yticks(ys, [f"{e['key']}\n{e['low']} → {e['high']}" for e in effects], fontsize=7)
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("walker screen: main effects (mean over design points at each level)")
    fig.tight_layout()
    save(rundir, fig, "main_effects")
