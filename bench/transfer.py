"""Transfer: committed champion files replayed in MuJoCo, each under its own config.

Usage::

    .venv/bin/python bench/transfer.py FILE.toml [FILE.toml ...] [--out bench/results_parity.md]

The transfer mode of the engine parity (bench/parity.py is the fixture mode, whose docstring
describes the engines; what both share is in bench/engines.py). Each champion file is
replayed in MuJoCo under its own config (body, slope or flat-to-slope ground, mapping, band,
episode): the outputs come from the champion's own network, the ``activation`` series of
our replay's .npz (``cpg replay FILE -o DIR -q``; a second replay with the band opened
when ours leaves it early, to get the whole series); valid for open-loop networks only,
so a file with sensors (``[sensors] inputs``, a slope-driven coef) is skipped. Per
champion: MuJoCo's time in band, distance (along the walking direction) and whether it
stays in the band for the whole episode, beside our replay's ``gait.json``
(``gait_class``, ``duration_s``, ``distance_m``).

It writes the transfer section of ``--out`` (the fixture section is kept). Costs: each
``cpg replay`` starts a process with one biped (a new body or ``contact_points`` compiles
the kernel once, about 2 minutes; cached afterwards); MuJoCo's episodes take well under a
second each.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

from bench.engines import (  # noqa: E402
    OUT,
    command_line,
    cpg_replay,
    follow,
    mujoco_run,
    write_section,
)


def open_loop(cfg) -> str | None:
    """None if the champion's network is open loop, else why it is not."""
    s = cfg.sensors
    if s.inputs:
        return f"sensors {list(s.inputs)} feed the network"
    if s.coef_slope_gain != 0.0 or s.evolve_coef_gain:
        return "coef driven by the sensed slope"
    if getattr(s, "enabled", False):
        return "sensors enabled"
    return None


def transfer_one(path: Path, work: Path) -> dict:
    """One champion file: our replay's gait and MuJoCo's episode on its outputs."""
    from runner.evolution.champions import load_champion_file
    from runner.evolution.evaluator import build_biped
    from runner.measure.gait import forward_axis

    cfg, champ, _ = load_champion_file(path)
    row = {"file": path.name, "champion": champ.key}
    why = open_loop(cfg)
    if why is None and cfg.coupling.mapping not in ("velocity", "servo", "servo_stand"):
        why = f"coupling.mapping = {cfg.coupling.mapping} (no velocity command)"
    if why:
        row["skipped"] = f"closed loop or not replayable open loop: {why}"
        return row
    if cfg.physics.ground == "stairs":
        row["skipped"] = "physics.ground = stairs: bench/mjcf.py has no stairs"
        return row
    p, fit = cfg.physics, cfg.fitness
    n_steps = int(round(fit.episode / p.dt))
    arrays, gait = cpg_replay(path, work / path.stem)
    row["ours"] = {k: gait[k] for k in ("gait_class", "duration_s", "distance_m")}
    o = arrays["activation"][1:]
    if len(o) < n_steps:  # ours left the band: replay again with the band opened
        full, _ = cpg_replay(
            path, work / f"{path.stem}-open", ["fitness.height_lo=0.0", "fitness.height_hi=1000.0"]
        )
        o_full = full["activation"][1:]
        assert np.array_equal(o_full[: len(o)], o), "the outputs depend on the band"
        o = o_full
    model = build_biped(p)
    ground = p.ground_profile
    slope0 = ground.slope_at(0.0)
    transition = p.transition_x if ground.n_planes > 1 else None

    def height(points):
        return ground.separation(points)[0]

    tr = mujoco_run(
        model,
        o,
        n_steps=n_steps,
        slope_deg=p.slope_deg if transition else slope0,
        transition_x=transition,
        friction=p.friction,
        band=(fit.height_lo, fit.height_hi),
        height=height,
        height_of=fit.height_of,
        mapping=cfg.coupling.mapping,
        gain=cfg.coupling.gain,
        vmax=cfg.coupling.max_velocity,
    )
    fwd = forward_axis(slope0)
    row["mujoco"] = {
        "duration_s": tr.n_run * p.dt,
        "distance_m": tr.distance(fwd),
        "whole": tr.n_band >= n_steps,
        "ended": tr.ended,
        "follow": float(
            follow(
                tr,
                model.joint_limit_lo,
                model.joint_limit_hi,
                mapping=cfg.coupling.mapping,
                gain=cfg.coupling.gain,
                vmax=cfg.coupling.max_velocity,
            ).mean()
        )
        if tr.n_band
        else 0.0,
    }
    row["o_steps"], row["n_steps"] = len(o), n_steps
    row["setting"] = (
        f"{p.biped}, {cfg.coupling.mapping}, "
        + (
            f"flat to {p.slope_deg:g} deg at {p.transition_x:g} m"
            if transition
            else f"slope {slope0:g} deg"
        )
        + f", {fit.episode:g} s"
    )
    return row


def run_transfer(args) -> str:
    work = Path(tempfile.mkdtemp(prefix="parity-transfer-"))
    rows = []
    for f in args.files:
        try:
            rows.append(transfer_one(Path(f), work))
        except (subprocess.CalledProcessError, ValueError, KeyError, AssertionError) as e:
            rows.append({"file": Path(f).name, "champion": "?", "skipped": f"failed: {e}"})
    lines = [
        "## Transfer: committed champions in MuJoCo",
        "",
        f"Command: `{command_line('bench/transfer.py')}`",
        "",
        "MuJoCo (implicitfast, the velocity servos of bench/mjcf.py) driven by each "
        "champion's own outputs (our replay's `activation`, open loop) under its own config; "
        "ours: the replay's gait.json. 'follow': MuJoCo's joints within 0.1 rad/s of the "
        "commanded rate, % of its in-band steps.",
        "",
        "| champion | setting | ours: class | ours: in band (s) | ours: distance (m) | "
        "MuJoCo: in band (s) | MuJoCo: distance (m) | MuJoCo: whole episode | MuJoCo: ended "
        "| MuJoCo: follow (%) |",
        "|---|---|---|---:|---:|---:|---:|---|---|---:|",
    ]
    for r in rows:
        name = f"{r['file']} ({r['champion']})"
        if "skipped" in r:
            lines.append(f"| {name} | {r['skipped']} | | | | | | | | |")
            continue
        o, m = r["ours"], r["mujoco"]
        cut = "" if r["o_steps"] >= r["n_steps"] else f" (o for {r['o_steps']} steps only)"
        lines.append(
            f"| {name} | {r['setting']}{cut} | {o['gait_class']} | {o['duration_s']:.2f} | "
            f"{o['distance_m']:.3f} | {m['duration_s']:.2f} | {m['distance_m']:.3f} | "
            f"{'yes' if m['whole'] else 'no'} | {m['ended']} | {100 * m['follow']:.1f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", metavar="FILE.toml", help="champion files to replay")
    ap.add_argument("--out", default=str(OUT.relative_to(ROOT)))
    args = ap.parse_args(argv)
    out = Path(args.out)
    if not out.is_absolute():
        out = ROOT / out
    text = run_transfer(args)
    print(text)
    write_section(out, "transfer", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
