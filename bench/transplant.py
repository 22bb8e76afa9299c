"""One-step transplant: ODE's state at every step of a walk, stepped once in our solver.

Usage::

    .venv/bin/python bench/transplant.py [--fixture DIR] [--readings today,margin0,...]
                                         [--out bench/results_parity.md]

A trajectory comparison (bench/parity.py) shows where two engines part, not why: once the
states differ, every later difference is inherited. This bench removes the inheritance.
ODE (bench/ode_engine.py, the fixture's set-up) walks the fixture's network (its
``trajectory.csv`` outputs through the servo mapping) for the whole episode; before each
of its steps k its state is read (the bodies' maximal coordinates and the hinges' angles
and rates), turned into our reduced coordinates (the trunk's frame and twist, the hinge
angles and rates: exact where ODE's hinges are closed, off by their anchor separation,
at most 2.7 mm here, where they are not), loaded into one biped of ``physics.api.BipedSim``
per step (all 800 steps in one batch), given the same motor rates, and stepped once. The
one-step error of each quantity is ours after the step minus ODE's after its step k.

Errors are reported per class of step, by the contacts ODE made in it (none, one foot,
both feet), for each reading of our solver (``READINGS``: one ``[physics]`` key
changed at a time from the template's, at armature 0 as in ODE, then ODE's contact
reading and its whole reading combined; the solver built as the evaluator builds it).
The reading that removes the error in the class where it is large names the mechanism.
The airborne class is the check on the transplant itself: with no contact, both engines
integrate the same rigid-body equations and the error must be small.

It writes the transplant section of ``--out`` (the other sections are kept).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

from bench.engines import (  # noqa: E402
    FIXTURE,
    ODE_CONTACTS,
    OUT,
    TEMPLATE,
    _feet,
    command_line,
    ode_reading,
    read_ode,
    servo_rate,
    write_section,
)
from bench.ode_engine import OdeBiped  # noqa: E402
from physics.model import quat_to_mat  # noqa: E402

# name: [physics] keys changed from the template's, at armature 0 (as ODE) unless named
READINGS = {
    "today": {},
    "armature 0.01": {"armature": 0.01},
    "margin 0": {"contact_margin": 0.0},
    "no look-ahead": {"speculative_contacts": False},
    "slop 0": {"slop": 0.0},
    "box friction": {"friction_model": "box"},
    "no limit look-ahead": {"speculative_limits": False},
    "cfm 1e-5": {"cfm": 1e-5},
    "all points": {"contact_points": "all"},
    "ode contacts": ODE_CONTACTS,
    "friction cfm 1e-5": {"friction_cfm": 1e-5},
    "pgs 200 sweeps": {"iterations": 200},
    "pgs 2000 sweeps": {"iterations": 2000},
    "ode": ode_reading(),  # experiments/profiles/robust_ode.toml's [physics]: all three
    "ode contacts + friction cfm 1e-5": {**ODE_CONTACTS, "friction_cfm": 1e-5},
    "ode contacts + limits": {**ODE_CONTACTS, "speculative_limits": False, "cfm": 1e-5},
}
CLASSES = ("airborne", "one foot", "both feet")


def ode_walk(model, o, *, lo, hi) -> dict:
    """ODE through len(o) steps (or until it falls: 10 cm below the start), the state
    before and after each step: {"before": [body_state], "after": [...], "rates": (T, nj),
    "feet": (T, 2) contact points per foot, "depth": (T,) m, the deepest point}."""
    sim = OdeBiped(model)
    feet = list(_feet(model))
    out = {"before": [], "after": [], "rates": [], "feet": [], "depth": []}
    z0 = sim.com()[2]
    try:
        for k in range(len(o)):
            st = sim.body_state()
            rates = servo_rate(o[k], st["q"], lo, hi)
            got = sim.step(rates)
            out["before"].append(st)
            out["after"].append(sim.body_state())
            out["rates"].append(rates)
            out["feet"].append([(got["body"] == f).sum() for f in feet])
            out["depth"].append(float(got["depth"].max(initial=0.0)))
            if sim.com()[2] < z0 - 0.1:
                break
    finally:
        sim.close()
    out["rates"], out["feet"] = np.array(out["rates"]), np.array(out["feet"])
    out["depth"] = np.array(out["depth"])
    return out


def reduced(model, st) -> tuple:
    """(base_pos, base_quat, joint_q, qvel) of ODE's maximal state ``st`` in our reduced
    coordinates (physics/kinematics.py: qvel = the base frame origin's velocity, the
    trunk's angular velocity, both world, then the hinge rates)."""
    quat = st["quat"][0]
    origin = st["com"][0] - quat_to_mat(quat) @ model.body_com[0]
    omega = st["omega"][0]
    v = st["vel"][0] + np.cross(omega, origin - st["com"][0])
    return origin, quat, st["q"], np.concatenate([v, omega, st["qd"]])


def transplant(physics_cfg, walk) -> dict:
    """Our solver under the ``[physics]`` table ``physics_cfg`` stepped once from each of
    ODE's pre-step states: one-step errors {"qd": (T, nj) rad/s, "vel": (T, 3) m/s of the
    trunk COM} and the error codes."""
    from physics.api import BipedSim
    from runner.evolution.evaluator import Evaluator, build_biped

    model = build_biped(physics_cfg)
    states = [reduced(model, st) for st in walk["before"]]
    n = len(states)
    sim = BipedSim(model, n, **Evaluator._sim_values(physics_cfg))
    pos, quat, q, qvel = (np.array([s[i] for s in states]) for i in range(4))
    sim.reset(base_pos=pos, base_quat=quat, joint_q=q, qvel=qvel)
    sim.set_motors(walk["rates"], max_torque=np.broadcast_to(model.joint_max_torque, q.shape))
    sim.step(1)
    after = walk["after"]
    ode_qd = np.array([a["qd"] for a in after])
    ode_vel = np.array([a["vel"][0] for a in after])
    bp, bq = sim.base_pose()
    trunk_com = bp + np.einsum("nij,j->ni", np.array([quat_to_mat(x) for x in bq]),
                               model.body_com[0])  # fmt: skip
    qv = sim.qvel()
    trunk_vel = qv[:, :3] + np.cross(qv[:, 3:6], trunk_com - bp)
    return {"qd": sim.joint_vel() - ode_qd, "vel": trunk_vel - ode_vel, "errno": sim.errno()}


def table(results: dict, walk) -> str:
    cls = (walk["feet"] > 0).sum(1)  # 0 airborne, 1 one foot, 2 both feet
    counts = [int((cls == c).sum()) for c in range(3)]
    head = " | ".join(f"{name} ({counts[c]} steps)" for c, name in enumerate(CLASSES))
    lines = [
        "Median (95th percentile) over the steps of each class of the one-step error of the "
        "joint rates (rad/s, all six joints pooled) and of the trunk's COM velocity (mm/s, "
        "its norm).",
        "",
        f"| reading | joint rate: {head} | trunk velocity: {head} | error codes |",
        "|---|" + "---:|" * 6 + "---:|",
    ]
    for name, r in results.items():
        cells = []
        for e in (np.abs(r["qd"]), 1e3 * np.linalg.norm(r["vel"], axis=1)):
            for c in range(3):
                x = e[cls == c].ravel()
                cells.append(f"{np.median(x):.3g} ({np.percentile(x, 95):.3g})" if len(x) else "-")
        lines.append(f"| {name} | {' | '.join(cells)} | {int((r['errno'] != 0).sum())} |")
    return "\n".join(lines)


def run(args) -> str:
    from dataclasses import replace

    from runner.evolution.champions import load_champion_file
    from runner.evolution.evaluator import build_biped
    from runner.taichi_env import init_taichi

    init_taichi(threads=args.threads, quiet=True)
    names = [r for r in args.readings.split(",") if r]
    for r in names:
        if r not in READINGS:
            raise SystemExit(f"unknown reading {r!r}; valid: {', '.join(READINGS)}")
    cfg, _, _ = load_champion_file(Path(args.template))
    p = replace(cfg.physics, armature=0.0)
    model = build_biped(p)
    ode = read_ode(Path(args.fixture), model)
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    walk = ode_walk(model, ode.o, lo=lo, hi=hi)
    results = {}
    for name in names:
        print(f"transplant: {name} ...", file=sys.stderr, flush=True)
        results[name] = transplant(replace(p, **READINGS[name]), walk)
    n = len(walk["before"])
    text = [
        "## Transplant: ODE's state, one step of ours",
        "",
        f"Command: `{command_line('bench/transplant.py')}`",
        "",
        f"ODE (bench/ode_engine.py) walks the fixture `{args.fixture}` ({n} steps, driven by "
        "the CSV's outputs through the servo mapping); before each step its state is loaded "
        "into our solver (reduced coordinates, armature 0 unless the reading says otherwise, "
        "the body of `" + Path(args.template).name + "`), which takes one step with ODE's "
        "motor rates; the error is ours after the step minus ODE's (bench/transplant.py's "
        "docstring). Classes: the feet ODE's contacts touched in the step.",
        "",
        table(results, walk),
    ]
    return "\n".join(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fixture", default=str(FIXTURE))
    ap.add_argument("--template", default=str(TEMPLATE.relative_to(ROOT)))
    ap.add_argument("--readings", default=",".join(READINGS), help=f"of {', '.join(READINGS)}")
    ap.add_argument("--out", default=str(OUT.relative_to(ROOT)))
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    text = run(args)
    print(text)
    write_section(args.out, "transplant", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
