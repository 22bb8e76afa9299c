"""The bodies of a sweep's champions (issue 25, co-evolution): a table and a figure of
each point's champions' held-out walking, distance and evolved dimensions, and
Mann-Whitney U tests between the points.

Written by ``runner.experiments.paper`` for a sweep whose points include an evolved body
(``[morphology] mode = "evolved"``): ``tables/bodies.md`` and ``figures/bodies.png``, the
evolved sole length (6 arcs) of every champion against Table 1's literal 3 cm sole and
the walkable profile's 60 cm one.
"""

from __future__ import annotations

import itertools

import numpy as np

from runner.config.schema_morphology import MORPHOLOGY_KEYS, N_SOLE_ARCS
from runner.measure.stats import mann_whitney_u

LITERAL_SOLE, WALKABLE_SOLE = 6 * 0.005, 6 * 0.1  # m: Table 1 as printed; the walkable profile


def _walking(c: dict) -> float:
    rob = c.get("robustness")
    return float(rob["walkers"]) if rob else float("nan")


def _body_value(c: dict, res: dict, key: str) -> float:
    """A champion's dimension: evolved, else its point's fixed one (``res['values']``)."""
    if key in c.get("body", {}):
        return float(c["body"][key])
    return float(res["values"].get(key, np.nan))


def _climbed(c: dict) -> float:
    """Steps climbed by the champion's replay (stairs only; ``frames.gait_of``)."""
    return float(c.get("gait", {}).get("steps_climbed", np.nan))


def has_bodies(results: list[dict]) -> bool:
    return any(c.get("body") for res in results for c in res.get("champions", []))


def _fmt(x: float, digits: int = 3) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}f}"


def table(results: list[dict]) -> str:
    """``tables/bodies.md``: per point the champions' held-out walking, distance and
    dimensions (and on stairs the steps climbed); Mann-Whitney U between every two points
    on each measure."""
    stairs = any(np.isfinite(_climbed(c)) for res in results for c in res["champions"])
    measures = [("held-out walking", _walking), ("distance", lambda c: c["fitness"])]
    climbed_head = ""
    if stairs:
        measures.append(("steps climbed", _climbed))
        climbed_head = "steps climbed per champion | "
    lines = [
        "# Champions' bodies per sweep point",
        "",
        "Held-out walking: replays of 16 under held-out node noise that are walkers "
        "(the [robustness] test); distance: the champion's fitness in its evolution. "
        "Evolved dimensions: mean ± sd over the point's champions (fixed: the point's "
        f"value). Sole: {N_SOLE_ARCS} arcs of foot_segment_length (Table 1 as printed: "
        f"{LITERAL_SOLE:g} m; the walkable profile: {WALKABLE_SOLE:g} m)."
        + (" Steps climbed: the risers both ankles had passed at the end of the "
           "champion's replay." if stairs else ""),
        "",
        "| point | held-out walking per champion | distance (m) per champion | "
        + climbed_head
        + " | ".join(MORPHOLOGY_KEYS)
        + " | sole (m) |",
        "|---|---|---|" + "---|" * (len(MORPHOLOGY_KEYS) + 1 + int(stairs)),
    ]  # fmt: skip
    for res in results:
        cs = res["champions"]
        cells = []
        for key in MORPHOLOGY_KEYS:
            v = np.array([_body_value(c, res, key) for c in cs])
            if any(key in c.get("body", {}) for c in cs):
                sd = v.std(ddof=1) if len(v) > 1 else 0.0
                cells.append(f"{_fmt(v.mean())} ± {_fmt(sd)}")
            else:
                cells.append("fixed" if np.isnan(v).all() else _fmt(v[0]))
        sole = [N_SOLE_ARCS * _body_value(c, res, "foot_segment_length") for c in cs]
        lines.append(
            f"| {res['label'] or '-'} | {', '.join(_fmt(_walking(c), 0) for c in cs)} | "
            f"{', '.join(_fmt(c['fitness'], 2) for c in cs)} | "
            + (f"{', '.join(_fmt(_climbed(c), 0) for c in cs)} | " if stairs else "")
            + " | ".join(cells)
            + f" | {', '.join(_fmt(s, 2) for s in sole)} |"
        )
    lines += [
        "",
        "Two-sided Mann-Whitney U between the points:",
        "",
        "| a | b | measure | U | p | method |",
        "|---|---|---|---|---|---|",
    ]
    for a, b in itertools.combinations(results, 2):
        for name, f in measures:
            x, y = [f(c) for c in a["champions"]], [f(c) for c in b["champions"]]
            if len(x) < 2 or len(y) < 2 or np.isnan(x + y).any():
                continue
            t = mann_whitney_u(x, y)
            lines.append(f"| {a['label']} | {b['label']} | {name} | {t['u']:g} | "
                         f"{t['p']:.3g} | {t['method']} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def figure(rundir, results: list[dict], name: str = "bodies") -> None:
    """Every evolved champion's sole length and leg length (thigh + shank), coloured by
    its held-out walking, against the literal and walkable soles."""
    from runner.see.plotting import plt, save  # matplotlib: only where a figure is drawn

    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    for res in results:
        cs = [c for c in res["champions"] if c.get("body")]
        if not cs:
            continue
        sole = [N_SOLE_ARCS * c["body"].get("foot_segment_length", np.nan) for c in cs]
        leg = [_body_value(c, res, "thigh_length") + _body_value(c, res, "shank_length")
               for c in cs]  # fmt: skip
        walk = [_walking(c) for c in cs]
        sc = ax.scatter(sole, leg, c=walk, cmap="viridis", vmin=0, vmax=16, s=40,
                        edgecolors="k", label=res["label"])  # fmt: skip
        fig.colorbar(sc, ax=ax, label="held-out replays that walk (of 16)")
    for x, label in ((LITERAL_SOLE, "Table 1 (3 cm)"), (WALKABLE_SOLE, "walkable (60 cm)")):
        ax.axvline(x, color="0.4", ls="--", lw=1)
        ax.text(x, ax.get_ylim()[1], f" {label}", fontsize=8, va="top", rotation=90)
    ax.axhline(1.0, color="0.4", ls=":", lw=1, label="Table 1 legs (1 m)")
    ax.set_xlabel("evolved sole length (m)")
    ax.set_ylabel("evolved leg length, thigh + shank (m)")
    ax.set_title("Co-evolved champions' bodies", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save(rundir, fig, name)
