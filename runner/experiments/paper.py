"""The rest of the paper: Figs. 6-10 and the mass study (Santos & Campo 2012, Sect. 7.1 end, 7.2).

One kind, ``paper_evolution``, for every experiment file of them (``analysis.claim``
names the claim: fig6, fig7, fig8, fig9, fig10, mass). Per sweep point
(``runner.evolution.sweep``; an unswept config is one point):

1. the evolution of ``runner.evolution.evolve`` (strategies x runs, checkpointed, resumable);
2. every run's champion is evaluated again by the same kernel
   (``runner.evolution.champions.evaluate``):
   how its episode ended, the distance, and whether it is a *stable walker* (it ran all
   of ``fitness.episode`` inside the height band and walked at least
   ``analysis.walker_distance``);
3. the champions' rhythm: their networks run open loop (the CTRNN takes no input from
   the body, so its activations in the episode do not depend on it) for the warm-up and
   the episode, float64 (``ctrnn.simulate_reference``); over the episode's iterations,
   the hip nodes' and the knee nodes' dominant period (the peak of their summed power
   spectra, ``runner.measure.analysis.rhythm``; cycle detection as a cross-check), in network
   iterations (one per physics step of ``physics.dt``) and as a frequency in Hz;
4. with ``analysis.replay_frames``, the point's best champion is replayed frame by frame
   (``runner.see.replay.replay``) into ``replays/<point>-<champion>.rrd`` and ``.npz``; the
   body's own cycle is the cycle-detection period of its left hip angle.

Then, from the saved data: the top ``generations.csv`` of a sweep (``runner.evolution.sweep``),
``tables/points.csv|md`` (a row per point and strategy), ``tables/champions.csv``, the
figures of ``cpg figures`` (Fig. 10 for a coef sweep, Fig. 9 from the replays of two or
more coef values, gait filmstrips) plus ``cycle_<replay>`` (a filmstrip through one gait
cycle over the activations, as Figs. 6-8) and ``fitness_by_point``; ``results.json``
holds the per-point numbers that ``cpg report`` reads.
"""

from __future__ import annotations

import numpy as np

import ctrnn
from runner import saved
from runner.cluster import client as cluster
from runner.config.schema_modulation import coef_label
from runner.config.sweep import dirname
from runner.evolution import champions, frames, genome, sweep
from runner.evolution.episode import END_NAMES
from runner.evolution.evolve import Evolution, expand_runs
from runner.experiments import bodies, table2
from runner.measure import analysis, gait, robustness, trajectory
from runner.see import figures, figures_evolution, replay
from runner.see.recording import node_groups

REPLAYS = "replays"


def run(cfg, rundir, progress) -> dict:
    names = sweep.label_names(cfg)

    def run_point(point, progress) -> dict:
        return evolve_and_measure(point, rundir, progress, names)

    # The runs of every unfinished point on Dask first ([execution]; runner.cluster.client).
    cluster.evolve(rundir, [(p.cfg, p.rundir) for p in sweep.todo(cfg, rundir)], progress)
    done = sweep.run(cfg, rundir, progress, run_point)
    sweep.merge_generations(cfg, rundir, done)
    return summarise(cfg, rundir, done, progress)


# ---------------------------------------------------------------------------
# One point.


def evolve_and_measure(point, top, progress, names: dict) -> dict:
    cfg = point.cfg
    # The replay's evaluator (one per [physics] table and process) evolves too, so the
    # episode kernel is compiled once per body, not once more for the replays.
    evaluator = champions.make_evaluator(cfg)
    evolution = Evolution(cfg, point.rundir, progress, evaluator=evaluator)
    evolution.run()
    with progress.phase("champions"):
        champs = [champion_measures(cfg, point.rundir.path, r, evolution.evaluator)
                  for r in expand_runs(cfg)]  # fmt: skip
    best = max(champs, key=lambda c: (c["fitness"], -c["index"]))
    out = {
        "label": point.label,
        "dir": point.relpath,
        "values": point.columns(names),
        "strategies": table2.summarise(evolution),
        "champions": champs,
        "best": dict(best),
        "walker_distance": cfg.analysis.walker_distance,
        "biped": cfg.physics.biped,
        "mass_scale": cfg.physics.mass_scale,
        "slope_deg": cfg.physics.slope_deg,
        "coef": cfg.ctrnn.coef0,
        "coef_schedule": coef_label(cfg.ctrnn.coef),
        "physics_dt": cfg.physics.dt,
    }
    if cfg.analysis.replay_frames:
        with progress.phase("replay"):
            out["best"]["replay"] = replay_best(point, top, best)
    return out


def champion_measures(cfg, run_dir, run_spec, evaluator) -> dict:
    """How one run's champion walks (re-evaluated) and its nodes' rhythm (open loop)."""
    champ = champions.select(run_dir, run_spec.strategy, run_spec.replicate)
    cfg = champions.body_config(cfg, champ)
    fitness, result = champions.evaluate(cfg, champ, evaluator)
    ended = int(result["ended"][0])
    gait = frames.gait_of(cfg, champ, evaluator, ended)
    walker = gait["gait_class"] == "walker"
    outputs = open_loop_outputs(cfg, champ, evaluator.n_steps)
    groups = _groups(evaluator.model)
    hz = 1.0 / cfg.physics.dt  # iterations per second
    hip = analysis.rhythm(outputs, groups["hip"])
    knee = analysis.rhythm(outputs, groups["knee"]) if groups["knee"] else None
    return {
        "index": run_spec.index,
        "key": champ.key,
        "strategy": champ.strategy,
        "replicate": champ.replicate,
        "seed": champ.seed,
        "fitness": fitness,
        "fitness_recorded": champ.fitness,
        "ended": END_NAMES[ended],
        "steps": int(result["steps"][0]),
        "walker": bool(walker),
        "gait_class": gait["gait_class"],
        "gait": gait,
        "robustness": robustness.champion_robustness(cfg, champ, evaluator),
        "hip": {**hip, "frequency_hz": hip["frequency"] * hz},
        "knee": None if knee is None else {**knee, "frequency_hz": knee["frequency"] * hz},
        "body": dict(champ.body),  # its evolved [physics] dimensions ([morphology]); {}: fixed
    }


def _groups(model) -> dict[str, list[int]]:
    """Hip and knee nodes (``runner.see.recording.node_groups``); a body without hips (the
    test chain) has all its nodes as "hip" and none as "knee"."""
    g = node_groups(model)
    if not g["hip"]:
        return {"hip": list(range(model.n_joints)), "knee": [], "other": []}
    return g


def open_loop_outputs(cfg, champ, n_steps: int) -> np.ndarray:
    """[n_steps, N] node outputs in the episode's iterations (after the warm-up),
    float64: the champion's network from y = 0 as in the evaluation kernel."""
    spec = genome.get_strategy(champ.strategy)
    settings = genome.settings_for(cfg, spec.ctrnn_variant)
    weight = champ.weight[None] if champ.weight.ndim == 2 else champ.weight
    params = ctrnn.Params(weight, champ.tau.reshape(1, -1), champ.bias0.reshape(1, -1))
    warm = cfg.fitness.warmup_steps
    res = ctrnn.simulate_reference(params, np.zeros(params.tau.shape), warm + n_steps, settings)
    return res.output[0, warm + 1 :]


def replay_name(point, champ_key: str) -> str:
    return f"{dirname(point.label)}-{champ_key}" if point.label else champ_key


def replay_best(point, top, best: dict) -> dict:
    """Replay the point's best champion frame by frame into the top ``replays/``;
    the body's cycle from the saved trajectory."""
    name = replay_name(point, best["key"])
    rrd = top.path / REPLAYS / f"{name}.rrd"
    info = replay.replay(point.rundir.path, best["strategy"], best["replicate"], out=rrd)
    model, traj, _ = trajectory.load(info["npz"])
    return {
        "name": name,
        "frames": int(info["frames"]),
        "bit_identical": info["bit_identical"],  # None: the fitness is a trials' aggregate
        "body_cycle_period": body_cycle(model, traj, point.cfg.fitness.warmup_steps),
    }


def body_cycle(model, traj, skip: int = 100) -> float:
    """Cycle-detection period (iterations) of the first hip joint's angle after the
    first ``skip`` frames (the first steps from the standing pose); NaN if too short."""
    hips = _groups(model)["hip"]
    q = np.asarray(traj.joint_q)[skip:, hips[0]] if hips else np.zeros(0)
    return analysis.cycle_period(q) if len(q) else float("nan")


# ---------------------------------------------------------------------------
# The whole experiment, from what the points saved.


def _mean_sd(values) -> tuple[float, float]:
    x = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if not len(x):
        return float("nan"), float("nan")
    return float(x.mean()), float(x.std(ddof=1)) if len(x) > 1 else float("nan")


def point_row(res: dict) -> list[dict]:
    """Rows of ``tables/points.csv`` for one point's results (one per strategy)."""
    rows = []
    for strategy, s in res["strategies"].items():
        champs = [c for c in res["champions"] if c["strategy"] == strategy]
        hip = [c["hip"]["period"] for c in champs if c["hip"]["rhythmic"]]
        hip_hz = [c["hip"]["frequency_hz"] for c in champs if c["hip"]["rhythmic"]]
        knee_hz = [c["knee"]["frequency_hz"] for c in champs if c["knee"] and c["knee"]["rhythmic"]]
        best = max(champs, key=lambda c: c["fitness"])
        hip_period_mean, hip_period_std = _mean_sd(hip)
        row = {"point": res["label"], **res["values"], "strategy": strategy, "runs": s["runs"]}
        row.update({k: res[k] for k in ("biped", "mass_scale", "slope_deg", "coef")})
        row.update(
            best_mean=s["best_mean"],
            best_std=s["best_std"],
            average_mean=s["average_mean"],
            average_std=s["average_std"],
            walkers=sum(c["walker"] for c in champs),
            robust_walkers=robustness.robust_count([c.get("robustness") for c in champs]),
            **{
                f"{k}s": v
                for k, v in gait.counts([c["gait_class"] for c in champs]).items()
                if k != "walker"
            },
            rhythmic=len(hip),
            hip_period_mean=hip_period_mean,
            hip_period_std=hip_period_std,
            hip_hz_mean=_mean_sd(hip_hz)[0],
            knee_hz_mean=_mean_sd(knee_hz)[0],
            champion=best["key"],
            champion_fitness=best["fitness"],
            champion_ended=best["ended"],
            champion_gait=best["gait_class"],
            champion_hip_period=best["hip"]["period"],
            champion_hip_cycle=best["hip"]["cycle_period"],
        )
        rows.append(row)
    return rows


def _robust_cells(rob: dict | None) -> dict:
    """The champions.csv cells of a champion's robustness (empty when not measured)."""
    if not rob:
        return {"robust_replays_walking": None, "robust": None}
    return {"robust_replays_walking": rob["walkers"], "robust": rob["robust"]}


def _fmt(v, digits=3) -> str:
    if v is None:  # NaN, as read back from a saved results.json
        return "n/a"
    if isinstance(v, float):
        return "n/a" if not np.isfinite(v) else f"{v:.{digits}f}"
    return str(v)


def write_tables(rundir, cfg, results: list[dict]) -> list[dict]:
    rows = [row for res in results for row in point_row(res)]
    rundir.write_csv("tables/points.csv", rows)
    champs = [
        {"point": res["label"],
         **{k: v for k, v in c.items() if k not in ("hip", "knee", "gait", "robustness", "body")},
         **{f"body_{k}": v for k, v in c.get("body", {}).items()},
         **_robust_cells(c.get("robustness")),
         **{f"gait_{k}": v for k, v in c["gait"].items() if k not in ("gait_class", "ended")},
         "hip_period": c["hip"]["period"], "hip_hz": c["hip"]["frequency_hz"],
         "hip_share": c["hip"]["share"], "hip_cycle": c["hip"]["cycle_period"],
         "knee_hz": c["knee"]["frequency_hz"] if c["knee"] else float("nan")}
        for res in results for c in res["champions"]
    ]  # fmt: skip
    rundir.write_csv("tables/champions.csv", champs)
    evo, f = cfg.evolution, cfg.fitness
    fitness = f"distance walked in {f.episode:g} s (m)"
    if f.kind == "speed_tracking":
        fitness = (
            f"speed tracking under coef {coef_label(cfg.ctrnn.coef)} for "
            f"{', '.join(f'{v:g}' for v in f.target_speed)} m/s (m; sum of v T - |d - v T|)"
        )
    lines = [
        f"# {cfg.experiment.name}: per sweep point (claim {cfg.analysis.claim or '-'})",
        "",
        f"{evo.runs} runs x {evo.population} individuals x {evo.generations} generations per "
        f"point and strategy; fitness = {fitness}, "
        "mean ± sd over runs at the last generation. Gait classes of the runs' champions "
        "(runner.measure.gait): walkers ran the whole episode in the height band with "
        f">= {cfg.analysis.walker_steps} alternating steps and walked >= "
        f"{cfg.analysis.walker_distance:g} m; shufflers stayed in the band short of that; "
        "lungers and fallers left it (>= or < "
        f"{cfg.analysis.lunge_distance:g} m). "
        "Periods in network iterations (one per physics step), frequencies in Hz.",
        "",
        robustness.criterion(cfg.robustness),
        "",
        "| point | strategy | best | average | walker / shuffler / lunger / faller | robust "
        "walkers | hip period | hip Hz | knee Hz | champion (fitness, gait, hip period) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['point'] or '-'} | {r['strategy']} | {_fmt(r['best_mean'])} ± "
            f"{_fmt(r['best_std'])} | {_fmt(r['average_mean'])} ± {_fmt(r['average_std'])} "
            f"| {r['walkers']} / {r['shufflers']} / {r['lungers']} / {r['fallers']} "
            f"| {_fmt(r['robust_walkers'])} | {_fmt(r['hip_period_mean'], 1)} "
            f"| {_fmt(r['hip_hz_mean'], 2)} | {_fmt(r['knee_hz_mean'], 2)} "
            f"| {r['champion']} ({_fmt(r['champion_fitness'])} m, {r['champion_gait']}, "
            f"{_fmt(r['champion_hip_period'], 1)}) |"
        )
    rundir.write_text("tables/points.md", "\n".join(lines) + "\n")
    return rows


def draw(rundir, cfg, results: list[dict], progress) -> None:
    """Figures from the saved data: those of ``cpg figures``, one gait cycle per replay
    (``cycle_<replay>``) and the fitness curves per point."""
    written, skipped = figures.regenerate(rundir.path)
    for name, reason in skipped:
        progress.log(f"figure {name} skipped: {reason}")
    if cfg.sweep:
        curves = saved.evolution_curves(rundir.path, by="point")
        figures_evolution.fig5(rundir, curves, name="fitness_by_point")
    for res in results:
        rep = res["best"].get("replay")
        path = rundir.path / REPLAYS / f"{rep['name']}.npz" if rep else None
        if path is None or not path.is_file():
            continue
        model, traj, meta = trajectory.load(path)
        period = res["best"]["hip"]["period"]
        steps = cycle_steps(traj.n_steps, period, cfg.analysis.snapshots)
        where = f"slope {res['slope_deg']:g} deg" if res["slope_deg"] else "flat"
        title = (
            f"{rep['name']}: {res['biped']} biped, {where}, mass x{res['mass_scale']:g}, "
            f"coef {res['coef']:g}; fitness {res['best']['fitness']:.3f} m; hip period "
            f"{_fmt(period, 1)} iterations"
        )
        figures_evolution.filmstrip(
            rundir, model, traj, f"cycle_{rep['name']}", title, steps, res["slope_deg"]
        )


def cycle_steps(n_frames: int, period: float, count: int, first: int = 100) -> list[int]:
    """``count`` frames through one gait cycle (``period`` iterations) from ``first``
    (past the first steps from standing); evenly over the replay when there is no
    period or the replay is shorter."""
    if n_frames <= 1:
        return [0]
    first = min(first, n_frames // 2)
    if np.isfinite(period) and first + period < n_frames:
        return sorted({first + int(round(i * period / count)) for i in range(count)})
    return figures_evolution.snapshot_steps(n_frames, count=count)


def summary_line(name: str, r: dict) -> str:
    """The log line of a ``tables/points.csv`` row. Its best is Table 2's "best" column,
    the mean over the runs of each run's best fitness, so it says so and gives the
    champion's own fitness (results.json's best) beside it."""
    return (
        f"{name} {r['strategy']}: mean of the runs' best {_fmt(r['best_mean'])} m, champion "
        f"{_fmt(r['champion_fitness'])} m, average {_fmt(r['average_mean'])} m, walkers "
        f"{r['walkers']}/{r['runs']}, robust walkers {_fmt(r['robust_walkers'])}/{r['runs']}, "
        f"hip period {_fmt(r['hip_period_mean'], 1)} it"
    )


def summarise(cfg, rundir, done, progress) -> dict:
    results = [res for _, res in done]
    with progress.phase("tables and figures"):
        rows = write_tables(rundir, cfg, results)
        draw(rundir, cfg, results, progress)
        if bodies.has_bodies(results):  # co-evolved bodies (issue 25)
            rundir.write_text("tables/bodies.md", bodies.table(results))
            bodies.figure(rundir, results)
    for r in rows:
        progress.log(summary_line(r["point"] or cfg.experiment.name, r))
    for res in results:
        rob = [c["robustness"] for c in res["champions"] if c.get("robustness")]
        if rob:
            progress.log(
                f"{res['label'] or cfg.experiment.name}: held-out replays that walk at node noise "
                f"{rob[0]['noise_variance']:g}, per champion: "
                + ", ".join(f"{r['walkers']}/{r['trials']}" for r in rob)
            )
    evo = cfg.evolution
    return {
        "claim": cfg.analysis.claim,
        "sweep": {k: list(v) for k, v in cfg.sweep},
        "points": results,
        "rows": rows,
        "protocol": {
            "runs": evo.runs,
            "population": evo.population,
            "generations": evo.generations,
            "strategies": list(evo.strategies),
            "episode_s": cfg.fitness.episode,
            "adaptation": cfg.ctrnn.adaptation,
            "walker_distance": cfg.analysis.walker_distance,
        },
    }
