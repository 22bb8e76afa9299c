"""Closed loop against open loop: sensory feedback into the CPG (beyond the paper, Sect. 8).

``experiment.kind = "feedback"`` evolves one set of runs per controller of
``feedback.controllers`` (``runner.config.schema_sensors``), each on ``feedback.train`` ground:

- ``open_loop``: the paper's networks, no input (I = 0);
- ``sensory``: the file's ``[sensors]`` inputs (foot contacts, pitch, pitch rate, slope)
  into the networks, their weights genes;
- ``surface``: no input, but Eq. 4's coef driven by the sensed slope, ``coef = max(ctrnn.coef
  + gain * slope, 0)``, the gain given or a gene (Sect. 8: "automatically adjust its cyclic
  behavior to the current surface it detects").

Each controller's runs are one point (``points/controller=<name>/``: its own config,
checkpoint, champions and results, resumable as a sweep point). Then every run's champion
is tested, with the fused kernel, under each condition of ``feedback.tests``: flat ground,
the flat-to-slope transition (``physics.transition_x``), the slope everywhere
(``feedback.slope_deg``) and every mass x2 and x5 on flat ground. Per condition: the
distance (the evolution's fitness), how the episode ended and the champion's gait class
(``runner.measure.gait``, from its replayed frames).

Written: ``tables/feedback.csv|md`` (controller x condition: distance mean +- sd, walkers,
falls), ``tables/feedback_tests.md`` (per condition, each closed-loop controller against
open loop: two-sided Mann-Whitney U on the champions' distances), ``tables/champions.csv``
(every champion under every condition), ``figures/feedback_distance`` (the distances by
condition and controller), with ``feedback.replay`` each controller's best champion on the
transition terrain as ``replays/<controller>__transition.rrd``, and ``results.json``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from runner.cluster import client as cluster
from runner.config.schema_sensors import controller_sensors
from runner.evolution import champions, frames, sweep
from runner.evolution.episode import END_NAMES, END_TIME
from runner.evolution.evolve import Evolution, expand_runs
from runner.measure import gait
from runner.measure.stats import mann_whitney_u
from runner.rundir import RESULTS, RunDir
from runner.see import recording
from runner.see.plotting import plt, save

REPLAYS = "replays"
TRANSITION = "transition"


def run(cfg, rundir, progress) -> dict:
    points = controller_points(cfg, rundir)

    def run_point(point, progress) -> dict:
        return evolve_and_test(point, progress)

    # The runs of every unfinished controller on Dask first ([execution]; runner.cluster.client).
    todo = [p for p in points if not (p.rundir.path / RESULTS).is_file()]
    cluster.evolve(rundir, [(p.cfg, p.rundir) for p in todo], progress)
    done = sweep.run(cfg, rundir, progress, run_point, all_points=points)
    sweep.merge_generations(cfg, rundir, done, names={"controller": "controller"})
    rows = [row for _, res in done for row in res["champions"]]
    summary = summarise(cfg, rows)
    tests = compare(cfg, rows)
    with progress.phase("tables and figures"):
        write_tables(rundir, cfg, rows, summary, tests)
        draw(rundir, cfg, rows)
    if cfg.feedback.replay:
        with progress.phase("replays"):
            for p, res in done:
                record_best(rundir, p, res["champions"])
    for line in summary_lines(cfg, summary, tests):
        progress.log(line)
    return {"controllers": summary, "tests": tests, "champions": rows}


def controller_points(cfg, rundir) -> list[sweep.Point]:
    """One sweep point per controller: the config it evolves under, in ``points/``."""
    out = []
    for i, name in enumerate(cfg.feedback.controllers):
        c_cfg = dataclasses.replace(
            cfg,
            sensors=controller_sensors(name, cfg.sensors),
            feedback=dataclasses.replace(cfg.feedback, controllers=(name,)),
        )  # a point's config is its own controller's: cpg replay POINT loads it
        if cfg.feedback.train == TRANSITION:
            c_cfg = condition_config(c_cfg, TRANSITION)
        label = f"controller={name}"
        sub = RunDir(rundir.path / sweep.POINTS / label)
        out.append(sweep.Point(i, label, {"controller": name}, c_cfg, sub))
    return out


def condition_config(cfg, condition: str):
    """``cfg`` under test condition ``condition`` (``runner.config.schema_sensors.CONDITIONS``)."""
    p, slope = cfg.physics, cfg.feedback.slope_deg
    changes = {
        "flat": dict(ground="plane", slope_deg=0.0),
        "transition": dict(ground="transition", slope_deg=slope),
        "slope": dict(ground="plane", slope_deg=slope),
        "mass2": dict(ground="plane", slope_deg=0.0, mass_scale=2.0 * p.mass_scale),
        "mass5": dict(ground="plane", slope_deg=0.0, mass_scale=5.0 * p.mass_scale),
    }[condition]
    return dataclasses.replace(cfg, physics=dataclasses.replace(p, **changes))


def evolve_and_test(point, progress) -> dict:
    cfg = point.cfg
    evaluator = champions.make_evaluator(cfg)
    Evolution(cfg, point.rundir, progress, evaluator=evaluator).run()
    runs = expand_runs(cfg)
    rows = []
    with progress.task(
        "champion tests (run x condition)", len(runs) * len(cfg.feedback.tests)
    ) as t:
        for r in runs:
            champ = champions.select(point.rundir.path, r.strategy, r.replicate)
            for condition in cfg.feedback.tests:
                rows.append(test_row(cfg, point, champ, condition))
                t.advance(run=r.name, condition=condition)
    return {"controller": point.values["controller"], "champions": rows}


def test_row(cfg, point, champ, condition: str) -> dict:
    """One champion under one condition: its distance, end and gait class."""
    t_cfg = champions.body_config(condition_config(cfg, condition), champ)
    evaluator = champions.make_evaluator(t_cfg)
    fitness, result = champions.evaluate(t_cfg, champ, evaluator)
    ended = int(result["ended"][0])
    g = frames.gait_of(t_cfg, champ, evaluator, ended)
    return {
        "controller": point.values["controller"],
        "key": champ.key,
        "strategy": champ.strategy,
        "replicate": champ.replicate,
        "evolved_fitness": champ.fitness,
        "coef_gain": champ.coef_gain,
        "condition": condition,
        "distance_m": fitness,
        "ended": END_NAMES[ended],
        "fell": ended != END_TIME,
        "gait_class": g["gait_class"],
        "alternating_steps": g["alternating_steps"],
        "cadence_per_min": g["cadence_per_min"],
    }


def _cell(rows, controller, condition) -> list[dict]:
    return [r for r in rows if r["controller"] == controller and r["condition"] == condition]


def summarise(cfg, rows: list[dict]) -> dict:
    """Per controller and condition: distance mean and sd, walkers and falls of N."""
    out: dict = {}
    for c in cfg.feedback.controllers:
        out[c] = {}
        for k in cfg.feedback.tests:
            cell = _cell(rows, c, k)
            d = np.array([r["distance_m"] for r in cell])
            out[c][k] = {
                "n": len(cell),
                "distance_mean": float(d.mean()),
                "distance_sd": float(d.std(ddof=1)) if len(d) > 1 else 0.0,
                "walkers": sum(r["gait_class"] == "walker" for r in cell),
                "falls": sum(r["fell"] for r in cell),
                "classes": gait.counts([r["gait_class"] for r in cell]),
            }
    return out


def compare(cfg, rows: list[dict]) -> list[dict]:
    """Per condition, each closed-loop controller's champion distances against open loop's
    (two-sided Mann-Whitney U)."""
    if "open_loop" not in cfg.feedback.controllers:
        return []
    out = []
    for k in cfg.feedback.tests:
        base = [r["distance_m"] for r in _cell(rows, "open_loop", k)]
        for c in cfg.feedback.controllers:
            if c == "open_loop":
                continue
            other = [r["distance_m"] for r in _cell(rows, c, k)]
            test = mann_whitney_u(other, base)
            out.append(
                {
                    "condition": k,
                    "controller": c,
                    "against": "open_loop",
                    "median_m": float(np.median(other)),
                    "median_open_loop_m": float(np.median(base)),
                    **test,
                }
            )
    return out


def write_tables(rundir, cfg, rows, summary, tests) -> None:
    rundir.write_csv("tables/champions.csv", rows)
    flat = []
    for c, per in summary.items():
        for k, v in per.items():
            flat.append({"controller": c, "condition": k, **{x: v[x] for x in v if x != "classes"}})
    rundir.write_csv("tables/feedback.csv", flat)
    f = cfg.feedback
    lines = [
        f"# Closed loop vs open loop: {cfg.evolution.runs} runs x {cfg.evolution.population} x "
        f"{cfg.evolution.generations} per controller, evolved on {f.train} ground",
        "",
        "Champion distance (m, mean +- sd), walkers and falls of N per test condition "
        f"(slope {f.slope_deg:g} deg, transition at x = {cfg.physics.transition_x:g} m).",
        "",
        "| controller | " + " | ".join(f.tests) + " |",
        "|---|" + "---|" * len(f.tests),
    ]
    for c, per in summary.items():
        cells = [
            f"{v['distance_mean']:.2f} +- {v['distance_sd']:.2f} "
            f"(W {v['walkers']}/{v['n']}, F {v['falls']}/{v['n']})"
            for v in (per[k] for k in f.tests)
        ]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    rundir.write_text("tables/feedback.md", "\n".join(lines) + "\n")
    lines = [
        "# Closed loop against open loop (two-sided Mann-Whitney U on champion distances)",
        "",
        "| condition | controller | median (m) | open-loop median (m) | U | p | method |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in tests:
        lines.append(
            f"| {t['condition']} | {t['controller']} | {t['median_m']:.2f} | "
            f"{t['median_open_loop_m']:.2f} | {t['u']:.1f} | {t['p']:.3g} | {t['method']} |"
        )
    rundir.write_text("tables/feedback_tests.md", "\n".join(lines) + "\n")


def draw(rundir, cfg, rows) -> None:
    """``figures/feedback_distance``: every champion's distance, by condition (groups) and
    controller (colours), with each cell's median."""
    f = cfg.feedback
    fig, ax = plt.subplots(figsize=(1.6 + 1.5 * len(f.tests), 3.6))
    width = 0.8 / len(f.controllers)
    for j, c in enumerate(f.controllers):
        for i, k in enumerate(f.tests):
            d = np.array([r["distance_m"] for r in _cell(rows, c, k)])
            x = i - 0.4 + width * (j + 0.5)
            jitter = np.linspace(-0.3, 0.3, len(d)) * width if len(d) > 1 else np.zeros(1)
            ax.scatter(x + jitter, d, s=12, color=f"C{j}", label=c if i == 0 else None)
            ax.hlines(np.median(d), x - 0.4 * width, x + 0.4 * width, color=f"C{j}")
    ax.set_xticks(range(len(f.tests)), f.tests)
    ax.set_ylabel("champion distance (m)")
    ax.set_title(f"evolved on {f.train} ground, tested on each")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(rundir, fig, "feedback_distance")


def record_best(rundir, point, rows: list[dict]) -> None:
    """The controller's best champion on the transition terrain, recorded."""
    cells = [r for r in rows if r["condition"] == TRANSITION]
    if not cells:
        return
    best = max(cells, key=lambda r: (r["distance_m"], -r["replicate"]))
    champ = champions.select(point.rundir.path, best["strategy"], best["replicate"])
    t_cfg = champions.body_config(condition_config(point.cfg, TRANSITION), champ)
    evaluator = champions.make_evaluator(t_cfg)
    traj = frames.frames(t_cfg, champ, evaluator)
    name = f"{point.values['controller']}__{TRANSITION}"
    text = (
        f"# {name}\n{best['key']}: {best['distance_m']:.2f} m on the transition "
        f"({best['gait_class']}, ended {best['ended']})"
    )
    with rundir.atomic_path(f"{REPLAYS}/{name}.rrd") as tmp:
        recording.write_replay(tmp, evaluator.model, traj, t_cfg.physics.ground_profile, name, text)


def summary_lines(cfg, summary, tests) -> list[str]:
    out = []
    for c, per in summary.items():
        cells = ", ".join(
            f"{k} {v['distance_mean']:.2f} m (W {v['walkers']}/{v['n']})" for k, v in per.items()
        )
        out.append(f"{c}: {cells}")
    for t in tests:
        if t["p"] < 0.05:
            out.append(
                f"{t['condition']}: {t['controller']} median {t['median_m']:.2f} m vs open loop "
                f"{t['median_open_loop_m']:.2f} m (Mann-Whitney p = {t['p']:.2g})"
            )
    return out
