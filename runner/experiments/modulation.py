"""Run-time gait modulation through coef (beyond the paper; Sect. 7.2 and 8).

``experiment.kind = "modulation"`` takes committed champions (``[modulation]
champions``: their genomes and resolved configs, not re-evolved) and replays each one
with the fused kernel, 16 s by default, under:

- every constant coef of ``modulation.constants``: cadence, forward speed and the hip
  node's period against coef, measured after ``modulation.transient`` (``tables/constants.md``,
  ``figures/cadence_vs_coef``);
- every schedule of ``modulation.schedules`` (``ctrnn.coef`` as a schedule, computed per
  physics step in the kernel): per segment of the schedule, the same three numbers
  before and after each change, and how many steps the gait takes to settle after it
  (``settle_steps``: steps until every later step period of that segment stays within
  ``modulation.settle_tolerance`` of the segment's steady period, the median of its
  second half; ``tables/schedules.md``); whether it stays a walker over the whole
  episode (``runner.measure.gait``); its recording ``replays/<champion>__<schedule>.rrd``; and,
  for ``modulation.strip``, the time strip of its first change
  (``figures/transition_<champion>``: node outputs, steps, COM speed and coef).

coef acts through Eq. 4 only, so a champion that does not adapt its biases (random or
center-crossing) is the control: its gait must not change with coef.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from runner.config.schema import steps as steps_of
from runner.config.schema_modulation import CoefSchedule, constant, resolve_path
from runner.evolution import champions, frames
from runner.evolution.evolve import score, segment_walked
from runner.evolution.evolve import segments as segments_of
from runner.measure import analysis, gait
from runner.see import recording
from runner.see.plotting import plt, save

MIN_WINDOW_S = 1.0  # s: a shorter window (a fall soon after a change) gives no numbers


def run(cfg, rundir, progress) -> dict:
    m = cfg.modulation
    loaded = []
    for path in m.champions:
        c_cfg, champ, _ = champions.load_champion_file(resolve_path(path))
        loaded.append((resolve_path(path).stem, c_cfg, champ))
    constants, schedules = [], []
    n = len(loaded) * (len(m.constants) + len(m.schedules))
    with progress.task("replays (champion x coef)", total=n) as task:
        for name, c_cfg, champ in loaded:
            for coef in m.constants:
                constants.append(_constant_row(name, c_cfg, champ, coef, m))
                task.advance(champion=name, coef=coef)
            for s in m.schedules:
                row, traj, model, r_cfg = _schedule_row(name, c_cfg, champ, s, m)
                schedules.append(row)
                _record(rundir, name, s.name, model, traj, r_cfg, row)
                if s.name == m.strip:
                    draw_transition(rundir, name, r_cfg, model, traj, s.coef, row)
                task.advance(champion=name, schedule=s.name)
    with progress.phase("tables and figures"):
        write_tables(rundir, cfg, constants, schedules)
        draw_vs_coef(rundir, constants)
    summary = _summary(constants, schedules)
    for line in summary["lines"]:
        progress.log(line)
    return {"constants": constants, "schedules": schedules, "summary": summary}


def _episode(c_cfg, champ, coef, seconds: float, target_speed=()):
    """(config, trajectory, evaluator, gait) of one replay under ``coef`` (scored for
    ``target_speed`` when given)."""
    kind = "speed_tracking" if target_speed else "distance"
    r_cfg = dataclasses.replace(
        c_cfg,
        ctrnn=dataclasses.replace(c_cfg.ctrnn, coef=coef),
        fitness=dataclasses.replace(
            c_cfg.fitness, episode=seconds, kind=kind, target_speed=tuple(target_speed)
        ),
    )
    evaluator = champions.make_evaluator(r_cfg)
    traj = frames.frames(r_cfg, champ, evaluator)
    return r_cfg, traj, evaluator, frames.gait_of(r_cfg, champ, evaluator, traj=traj)


def _constant_row(name, c_cfg, champ, coef: float, m) -> dict:
    r_cfg, traj, evaluator, g = _episode(c_cfg, champ, constant(coef), m.episode)
    dt = r_cfg.physics.dt
    steps = _steps(traj, evaluator.model, r_cfg)
    window = window_gait(traj, evaluator.model, r_cfg, steps, m.transient / dt, len(traj.com) - 1)
    return {
        "champion": name,
        "strategy": champ.strategy,
        "coef": float(coef),
        "gait_class": g["gait_class"],
        "duration_s": g["duration_s"],
        "distance_m": g["distance_m"],
        **window,
    }


def _schedule_row(name, c_cfg, champ, s, m):
    r_cfg, traj, evaluator, g = _episode(c_cfg, champ, s.coef, m.episode, s.target_speed)
    model, dt = evaluator.model, r_cfg.physics.dt
    result = evaluator.result()
    walked = segment_walked(result, r_cfg)[0]
    steps = _steps(traj, model, r_cfg)
    last = len(traj.com) - 1
    bounds = [steps_of(t, dt) for t in segments_of(r_cfg)]  # the fitness's segments
    segments = []
    for k in range(len(bounds) - 1):
        start, end = bounds[k], min(bounds[k + 1], last)
        seg = {
            "segment": k,
            "from_s": bounds[k] * dt,
            "coef": s.coef.at(bounds[k] * dt),
            "coef_end": s.coef.at(bounds[k + 1] * dt - 1e-9),
            **window_gait(traj, model, r_cfg, steps, start + m.transient / dt, end),
            "settle_steps": None,
            "walked_m": float(walked[k]),
            "target_speed_m_s": s.target_speed[k] if s.target_speed else None,
        }
        if k:
            seg["settle_steps"] = settle_steps(steps, start, end, m.settle_tolerance)
        segments.append(seg)
    row = {
        "champion": name,
        "strategy": champ.strategy,
        "schedule": s.name,
        "label": s.coef.label(),
        "gait_class": g["gait_class"],
        "duration_s": g["duration_s"],
        "distance_m": g["distance_m"],
        "tracking_score_m": float(score(result, r_cfg)[0][0]) if s.target_speed else None,
        "tracking_best_m": float(np.dot(s.target_speed, np.diff(segments_of(r_cfg))))
        if s.target_speed
        else None,
        "segments": segments,
    }
    return row, traj, model, r_cfg


def _steps(traj, model, cfg) -> list[tuple[int, int]]:
    contact = gait.foot_contacts(traj, model)
    if contact is None:
        return []
    forward = gait.forward_axis(cfg.physics.slope_deg)
    return gait.step_events(contact, gait.foot_forward(traj, model, forward))


def window_gait(traj, model, cfg, steps, start: float, end: float) -> dict:
    """Cadence (steps a minute), forward COM speed (m/s) and the left hip node's period
    (physics steps) over frames [start, end); None for a window under ``MIN_WINDOW_S``."""
    dt = cfg.physics.dt
    start, end = int(round(start)), int(end)
    out = {"cadence_per_min": None, "speed_m_s": None, "hip_period_steps": None}
    if (end - start) * dt < MIN_WINDOW_S:
        return out
    span = (end - start) * dt
    com = traj.com @ gait.forward_axis(cfg.physics.slope_deg)
    out["cadence_per_min"] = sum(1 for t, _ in steps if start <= t < end) / span * 60.0
    out["speed_m_s"] = float((com[end] - com[start]) / span)
    hip = gait.left_hip(model)
    if hip is not None:
        period, _ = analysis.dominant_period(traj.activation[start + 1 : end + 1, hip], 1.0)
        out["hip_period_steps"] = None if np.isnan(period) else float(period)
    return out


def step_periods(steps: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """(frame, frames since the same foot's previous step) for every step after a foot's
    first."""
    last: dict[int, int] = {}
    out = []
    for t, foot in steps:
        if foot in last:
            out.append((t, t - last[foot]))
        last[foot] = t
    return out


def settle_steps(steps, start: int, end: int, tolerance: float) -> int | None:
    """Steps taken from the change at frame ``start`` until every later step period of the
    segment [start, end) stays within ``tolerance`` (relative) of its steady period (the
    median over the segment's second half): 0 when the first already does; None with
    fewer than 4 periods."""
    periods = [p for t, p in step_periods(steps) if start <= t < end]
    if len(periods) < 4:
        return None
    steady = float(np.median(periods[len(periods) // 2 :]))
    off = [i for i, p in enumerate(periods) if abs(p - steady) > tolerance * steady]
    return off[-1] + 1 if off else 0


def _record(rundir, name, schedule, model, traj, cfg, row) -> None:
    rrd = rundir.file(f"replays/{name}__{schedule}.rrd")
    text = (
        f"# {name} under coef {row['label']}\n\ngait: {row['gait_class']}, "
        f"{row['distance_m']:.2f} m in {row['duration_s']:.2f} s"
    )
    recording.write_replay(rrd, model, traj, cfg.physics.ground_profile, name, info=text)


def _summary(constants: list[dict], schedules: list[dict]) -> dict:
    """Per champion: the slope of cadence and speed against coef (least squares over the
    constants it walks at), and the lines the log shows."""
    out = {"per_champion": {}, "lines": []}
    for name in dict.fromkeys(r["champion"] for r in constants):
        rows = [r for r in constants if r["champion"] == name and r["cadence_per_min"] is not None]
        walk = [r for r in rows if r["gait_class"] == "walker"]
        entry = {
            "walker_coefs": [r["coef"] for r in walk],
            "cadence_slope_per_min_per_coef": _slope(walk, "cadence_per_min"),
            "speed_slope_m_s_per_coef": _slope(walk, "speed_m_s"),
        }
        out["per_champion"][name] = entry
        cad, spd = entry["cadence_slope_per_min_per_coef"], entry["speed_slope_m_s_per_coef"]
        out["lines"].append(
            f"{name}: walks at coef {', '.join(f'{c:g}' for c in entry['walker_coefs']) or 'none'}"
            + (
                ""
                if cad is None
                else f"; cadence {cad:+.0f} /min and speed {spd:+.2f} m/s per unit coef"
            )
        )
    for r in schedules:
        segs = r["segments"]
        parts = [
            f"{s['coef']:g}: {_fmt(s['cadence_per_min'], '.0f')} /min, "
            f"{_fmt(s['speed_m_s'], '.2f')} m/s"
            for s in segs
        ]
        out["lines"].append(
            f"{r['champion']} {r['schedule']} ({r['gait_class']}): " + "; ".join(parts)
        )
    return out


def _slope(rows: list[dict], key: str) -> float | None:
    pts = [(r["coef"], r[key]) for r in rows if r[key] is not None]
    if len(pts) < 2 or len({c for c, _ in pts}) < 2:
        return None
    x, y = np.array(pts).T
    slope = float(np.polyfit(x, y, 1)[0])
    return 0.0 if abs(slope) < 1e-9 else slope  # a coef-blind gait: exactly flat


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def write_tables(rundir, cfg, constants: list[dict], schedules: list[dict]) -> None:
    m = cfg.modulation
    rundir.write_csv("tables/constants.csv", constants)
    lines = [
        f"# {cfg.experiment.name}: gait against a constant coef",
        "",
        f"Each champion replayed for {m.episode:g} s at each coef; cadence, speed and hip "
        f"period measured after the first {m.transient:g} s.",
        "",
        "| champion | strategy | coef | gait class | time in band (s) | distance (m) "
        "| cadence (/min) | speed (m/s) | hip period (steps) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in constants:
        lines.append(
            f"| {r['champion']} | {r['strategy']} | {r['coef']:g} | {r['gait_class']} | "
            f"{r['duration_s']:.2f} | {r['distance_m']:.2f} | "
            f"{_fmt(r['cadence_per_min'], '.0f')} | "
            f"{_fmt(r['speed_m_s'], '.2f')} | {_fmt(r['hip_period_steps'], '.1f')} |"
        )
    rundir.write_text("tables/constants.md", "\n".join(lines) + "\n")
    flat = [
        {k: v for k, v in {**r, **s}.items() if k != "segments"}
        for r in schedules
        for s in r["segments"]
    ]
    rundir.write_csv("tables/schedules.csv", flat)
    lines = [
        f"# {cfg.experiment.name}: gait under coef schedules",
        "",
        f"Per segment of each schedule: cadence, speed and hip period from {m.transient:g} s "
        "after its start; settle = steps after the change until every step period stays "
        f"within {m.settle_tolerance:.0%} of the segment's steady period.",
        "",
        "| champion | schedule | gait class | segment from (s) | coef | walked (m) "
        "| cadence (/min) | speed (m/s) | hip period (steps) | settle (steps) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in schedules:
        for s in r["segments"]:
            coef = (
                f"{s['coef']:g}"
                if s["coef"] == s["coef_end"]
                else f"{s['coef']:g} ~> {s['coef_end']:.3g}"
            )
            lines.append(
                f"| {r['champion']} | {r['schedule']} | {r['gait_class']} | {s['from_s']:g} | "
                f"{coef} | {s['walked_m']:.2f} | "
                f"{_fmt(s['cadence_per_min'], '.0f')} | {_fmt(s['speed_m_s'], '.2f')} | "
                f"{_fmt(s['hip_period_steps'], '.1f')} | {_fmt(s['settle_steps'], 'd')} |"
            )
    scored = [r for r in schedules if r["tracking_score_m"] is not None]
    if scored:
        lines += [
            "",
            "## Commanded speed",
            "",
            'Scored as `fitness.kind = "speed_tracking"` scores: the sum over segments of '
            "v T - |d - v T| (d walked, v T commanded); the best is the commanded distance.",
            "",
            "| champion | strategy | schedule | targets (m/s) | walked per segment (m) "
            "| score (m) | best (m) | gait class |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in scored:
            targets = ", ".join(f"{x['target_speed_m_s']:g}" for x in r["segments"])
            walked = ", ".join(f"{x['walked_m']:.2f}" for x in r["segments"])
            lines.append(
                f"| {r['champion']} | {r['strategy']} | {r['schedule']} | {targets} | {walked} | "
                f"{r['tracking_score_m']:.2f} | {r['tracking_best_m']:.2f} | {r['gait_class']} |"
            )
    rundir.write_text("tables/schedules.md", "\n".join(lines) + "\n")


def draw_vs_coef(rundir, constants: list[dict]) -> None:
    """Cadence, speed and hip period against a constant coef, one line per champion
    (filled markers: walker at that coef)."""
    keys = (
        ("cadence_per_min", "cadence (steps/min)"),
        ("speed_m_s", "forward speed (m/s)"),
        ("hip_period_steps", "hip node period (physics steps)"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for i, name in enumerate(dict.fromkeys(r["champion"] for r in constants)):
        rows = [r for r in constants if r["champion"] == name]
        color = f"C{i}"
        for ax, (key, label) in zip(axes, keys, strict=True):
            pts = [
                (r["coef"], r[key], r["gait_class"] == "walker") for r in rows if r[key] is not None
            ]
            if not pts:
                continue
            x, y, walk = (np.array(v) for v in zip(*pts, strict=True))
            ax.plot(x, y, "-", color=color, lw=1, label=f"{name} ({rows[0]['strategy']})")
            ax.plot(x[walk], y[walk], "o", color=color)
            ax.plot(x[~walk], y[~walk], "o", mfc="none", color=color)
            ax.set_xlabel("coef (constant)")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("gait against coef (filled: a walker at that coef; hollow: not)")
    fig.tight_layout()
    save(rundir, fig, "cadence_vs_coef")


def draw_transition(rundir, name, cfg, model, traj, schedule: CoefSchedule, row) -> None:
    """Node outputs, steps per foot, and COM speed with coef, around the schedule's first
    change (from 3 s before it to 5 s after)."""
    dt = cfg.physics.dt
    change = schedule.times[1] if len(schedule.times) > 1 else 0.0
    last = len(traj.com) - 1
    lo, hi = max(0, round((change - 3.0) / dt)), min(last, round((change + 5.0) / dt))
    t = np.arange(lo, hi + 1) * dt
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, height_ratios=(3, 1, 2))
    names = list(model.joint_name)
    for j in range(traj.activation.shape[1]):
        axes[0].plot(
            t,
            traj.activation[lo : hi + 1, j],
            lw=0.8,
            label=names[j] if j < len(names) else f"n{j}",
        )
    axes[0].set_ylabel("node output")
    axes[0].legend(fontsize=6, ncol=3, loc="upper left")
    for frame, foot in _steps(traj, model, cfg):
        if lo <= frame <= hi:
            axes[1].plot([frame * dt] * 2, [foot - 0.4, foot + 0.4], color=f"C{foot}", lw=1.5)
    axes[1].set_yticks([0, 1], ["left", "right"])
    axes[1].set_ylabel("steps")
    com = traj.com @ gait.forward_axis(cfg.physics.slope_deg)
    k = max(1, round(0.5 / dt))  # speed over a 0.5 s window
    speed = (com[k:] - com[:-k]) / (k * dt)
    ts = (np.arange(len(speed)) + k / 2) * dt
    sel = (ts >= t[0]) & (ts <= t[-1])
    axes[2].plot(ts[sel], speed[sel], color="k", lw=1)
    axes[2].set_ylabel("COM speed (m/s, 0.5 s)")
    twin = axes[2].twinx()
    twin.plot(t, [schedule.at(x) for x in t], color="tab:red", lw=1.2)
    twin.set_ylabel("coef", color="tab:red")
    for ax in axes:
        ax.axvline(change, color="tab:red", ls="--", lw=0.8)
    axes[2].set_xlabel("episode time (s)")
    fig.suptitle(f"{name}: coef {row['label']} ({row['gait_class']})")
    fig.tight_layout()
    save(rundir, fig, f"transition_{name}")
