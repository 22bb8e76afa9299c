"""Engine parity: one controller replayed in ODE, our solver and MuJoCo, step by step.

Usage::

    .venv/bin/python bench/parity.py [--fixture DIR] [--out bench/results_parity.md]
                                     [--readings today,ode_contacts,ode] [--no-noise]

The fixture mode (bench/transfer.py is the transfer mode, champion files in MuJoCo and
ODE; what both share is in bench/engines.py). ``--fixture``
(``bench/fixtures/ode-robust-walker``) holds a controller evolved in ODE 0.16.2
(``network.toml``, whose header states the protocol) and ODE's per-step state
(``trajectory.csv``: row k is the state after physics step k + 1). The network has no
sensory input, so its outputs o are a fixed time series, independent of the body; every
engine is driven by the CSV's o columns (our own replay's outputs are checked against
them, column "o vs ODE"). At physics step k (1-based) the servo mapping reads o of CSV
row k - 1 and the joint angle q before the step:

    target = lo + o (hi - lo)   (the joint's range, physics.model HIP/KNEE/ANKLE_RANGE)
    rate   = clamp(10 (target - q), -6, +6) rad/s,   motor torque bound 50 N m.

The engines:

- **ODE**: the CSV. Its frame 0 (not in the CSV) is our standing pose
  (``BipedModel.standing_pose``): ODE's first row is that pose after one free fall step
  (ODE makes no contact at zero depth), so the two start alike.
- **ODE[here]**: ODE 0.16.2 run here (bench/ode_engine.py, the fixture's set-up), driven
  by the CSV's outputs: how closely our ODE build is the fixture's.
- **ours[READING]**: ``cpg replay`` of a champion file written from
  ``experiments/champions/fig6_flat_walker.toml`` (the walkable reading: 60 cm sole,
  servo mapping, coef 0.3, ...) with the fixture's weight, tau, bias0 and no node noise,
  under a named reading (``READINGS``: "today", the defaults; "ode_contacts", ODE's
  contact reading; "ode", ODE's whole reading, the ``[physics]`` table of
  experiments/profiles/robust_ode.toml). Its own network drives it (the kernel knows no
  other input); the "o vs ODE" column shows that this is the CSV's series.
- **MuJoCo**: ``bench/mjcf.py``'s MJCF of the same ``BipedModel``
  (``runner.evolution.evaluator.build_biped`` of the champion's ``[physics]`` table, so
  the same armature, 0.01 kg m^2), ``implicitfast``, dt 0.01, friction 1e6 with the
  elliptic cone, started in the standing pose; each step its velocity servos
  (torque = kv (u - qdot) within +-50 N m) get u = the mapping's rate, with
  kv = fmax / V_SAT = 100 N m s/rad, the implicitfast rule of bench/mjcf.py's docstring.
  **MuJoCo[arm 0]**: the same without armature (ODE has none). **MuJoCo[servo_gains
  kv]** (in the engine table only): ``bench.mjcf.servo_gains``' kv for the explicit
  Euler integrator, capped for its stability (0.5-2 N m s/rad here).

Per engine: the time in the COM band [0.9, 1.1] x the initial COM height, counted as our
episodes count it (through the step whose pose leaves the band: gait.json's duration_s;
our replay stops there, MuJoCo's loop too, and an engine is compared only on its in-band
steps), the distance walked (the COM's x there minus its initial x: gait.json's
distance_m), the largest joint rate, and how closely its joints follow the command:
the fraction of in-band steps at which (q_k - q_{k-1}) / dt is within ``FOLLOW_TOL``
(0.1 rad/s) of the commanded rate of step k (misses: a motor at its torque bound, a
joint at its stop, or, in MuJoCo, the servo's lag). A "mapping check" line gives ODE's
fraction under the reading above and under o of row k instead, which it should lose.

Per pair of engines and quantity: the first step (1-based, its time k dt) at which the
two differ beyond ``TOLERANCES``, over the steps at which both are in the band ("-" if
never). Quantities: COM x (2 cm), COM z (1 cm), each joint angle (0.02 rad), each foot's
height (1 cm) and contact count (any difference) and contact state (touching or not).
The foot height is the foot body's centre of mass in every engine (ODE's body position;
ours: the frame's ``body_pos`` (the ankle) plus ``body_quat`` applied to the model's
``body_com``; MuJoCo: ``xipos``), compared as its change from the initial value (equal
to the height itself here: all engines start at 0.0351 m). Contacts per foot are the
points that touch that foot in the step: ODE's printed counts, ours the frame's
contact rows inside the foot's bounding region, MuJoCo's ``d.contact`` of ``mj_step``
(found at the state before the step, as ODE's and ours).

Unless ``--no-noise``: a table of the fixture under node noise 1e-4, 16 replays in ODE
(here) and under each reading (``cpg robustness``, seed 0).

It writes the fixture section of ``--out`` (the other sections are kept). Costs: each
``cpg replay`` starts a process with one biped (a new body or ``contact_points`` compiles
the kernel once, about 2 minutes; cached afterwards); MuJoCo's episodes take well under a
second each.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

from bench.engines import (  # noqa: E402
    DT,
    FIXTURE,
    FIXTURE_KEY,
    ODE_CONTACTS,
    OUT,
    TEMPLATE,
    Trace,
    command_line,
    cpg_replay,
    fixture_champion,
    follow,
    in_band,
    mujoco_run,
    ode_reading,
    ours_trace,
    physics_sets,
    rate_error,
    read_ode,
    write_section,
)
from bench.mjcf import V_SAT  # noqa: E402
from bench.ode_engine import ode_run  # noqa: E402
from bench.transfer import NOISE_TRIALS, NOISE_VARIANCE, noisy_outputs  # noqa: E402

JOINTS = ("L hip", "L knee", "L ankle", "R hip", "R knee", "R ankle")
# (label, tolerance, unit) per compared quantity; see the module docstring.
TOLERANCES = (
    [("COM x", 0.02, "m"), ("COM z", 0.01, "m")]
    + [(f"q {j}", 0.02, "rad") for j in JOINTS]
    + [("foot z L", 0.01, "m"), ("foot z R", 0.01, "m")]
    + [("contacts L", 0, "count"), ("contacts R", 0, "count")]
    + [("touch L", 0, "bool"), ("touch R", 0, "bool")]
)
# Named readings of our solver: ``--set`` overrides of the champion file (docs/physics.md,
# "ODE's reading"; "ode": the [physics] table of experiments/profiles/robust_ode.toml).
READINGS = {
    "today": [],
    "ode_contacts": physics_sets(ODE_CONTACTS),
    "ode": physics_sets(ode_reading()),
}
PAIRS = [
    ("ODE", "ODE[here]"),
    ("ODE", "ours[today]"),
    ("ODE", "ours[ode_contacts]"),
    ("ODE", "ours[ode]"),
    ("ODE", "MuJoCo"),
    ("ours[ode]", "MuJoCo"),
    ("ODE", "MuJoCo[arm 0]"),
]

# ---------------------------------------------------------------------------
# Comparison.


def _quantity(trace: Trace, i: int) -> np.ndarray:
    """(T+1,) the i-th quantity of TOLERANCES."""
    label = TOLERANCES[i][0]
    if label == "COM x":
        return trace.com[:, 0]
    if label == "COM z":
        return trace.com[:, 2]
    if label.startswith("q "):
        return trace.q[:, JOINTS.index(label[2:])]
    side = 0 if label.endswith("L") else 1
    if label.startswith("foot z"):
        return trace.foot_z[:, side] - trace.foot_z[0, side]
    if label.startswith("contacts"):
        return trace.contacts[:, side].astype(float)
    return (trace.contacts[:, side] > 0).astype(float)


def first_divergence(a: Trace, b: Trace) -> tuple[int, list]:
    """(steps compared, per quantity the first step beyond its tolerance or None)."""
    n = min(a.n_band, b.n_band)
    out = []
    for i, (_, tol, _) in enumerate(TOLERANCES):
        diff = np.abs(_quantity(a, i)[1 : n + 1] - _quantity(b, i)[1 : n + 1])
        over = np.nonzero(diff > tol)[0]
        out.append(int(over[0]) + 1 if len(over) else None)
    return n, out


def _step(k) -> str:
    return "-" if k is None else f"{k} ({k * DT:.2f} s)"


def _tol(tol, unit) -> str:
    if unit == "count":
        return "any"
    if unit == "bool":
        return "differs"
    return f"{tol * 100:g} cm" if unit == "m" else f"{tol:g} rad"


def fixture_tables(traces: dict[str, Trace], lo, hi, ours_o: dict) -> tuple[str, str]:
    """The fixture mode's markdown tables: (the engines, the pairs' divergence)."""
    lines = [
        "| engine | in band (s) | ended | distance (m) | joints follow the command "
        "(% of in-band steps within 0.1 rad/s: all; L hip, knee, ankle, R hip, knee, "
        "ankle) | median abs rate error (rad/s) | largest abs joint rate (rad/s) | "
        "o vs ODE (max abs) |",
        "|---|---:|---|---:|---|---:|---:|---:|",
    ]
    for name, tr in traces.items():
        f = follow(tr, lo, hi)
        err = np.median(np.abs(rate_error(tr, lo, hi)))
        fastest = np.abs(np.diff(tr.q[: tr.n_band + 1], axis=0)).max() / DT
        dist = tr.distance()
        o_cell = f"{ours_o[name]:.1e}" if name in ours_o else ("-" if name == "ODE" else "CSV's")
        per = ", ".join(f"{100 * x:.0f}" for x in f)
        lines.append(
            f"| {name} | {tr.n_run * DT:.2f} | {tr.ended} | {dist:.3f} | "
            f"{100 * f.mean():.1f}; {per} | {err:.3f} | {fastest:.1f} | {o_cell} |"
        )
    pairs = [(a, b) for a, b in PAIRS if a in traces and b in traces]
    compared, cells = [], []
    for a, b in pairs:
        n, first = first_divergence(traces[a], traces[b])
        compared.append(n)
        cells.append(first)
    head = "| quantity (tolerance) | " + " | ".join(f"{a} vs {b}" for a, b in pairs) + " |"
    div = [
        "First step at which each pair differs beyond the tolerance (step, its time); "
        "'-': not within the compared steps.",
        "",
        head,
        "|---|" + "---:|" * len(pairs),
        "| steps compared (both in band) | " + " | ".join(str(n) for n in compared) + " |",
    ]
    for i, (label, tol, unit) in enumerate(TOLERANCES):
        div.append(
            f"| {label} ({_tol(tol, unit)}) | " + " | ".join(_step(c[i]) for c in cells) + " |"
        )
    firsts = [min((k for k in c if k is not None), default=None) for c in cells]
    div.append("| **any quantity** | " + " | ".join(_step(k) for k in firsts) + " |")
    agree = []
    for (a, b), n in zip(pairs, compared, strict=True):
        same = traces[a].contacts[1 : n + 1] == traces[b].contacts[1 : n + 1]
        agree.append(", ".join(f"{100 * x:.0f}%" for x in same.mean(0)) if n else "-")
    div.append("| contact counts equal (L, R; % of steps compared) | " + " | ".join(agree) + " |")
    return "\n".join(lines), "\n".join(div)


def run_fixture(args) -> str:
    from runner.evolution.champions import load_champion_file
    from runner.evolution.evaluator import build_biped

    fixture = Path(args.fixture)
    readings = [r for r in args.readings.split(",") if r]
    for r in readings:
        if r not in READINGS:
            raise SystemExit(f"unknown reading {r!r}; valid: {', '.join(READINGS)}")
    work = Path(tempfile.mkdtemp(prefix="parity-"))
    toml = fixture_champion(fixture, Path(args.template), work / f"{FIXTURE_KEY}.toml")
    cfg, _, _ = load_champion_file(toml)
    model = build_biped(cfg.physics)
    ode = read_ode(fixture, model)
    traces = {"ODE": ode}
    ours_o, gaits = {}, {}
    for r in readings:
        arrays, gait = cpg_replay(toml, work / r, READINGS[r])
        tr = ours_trace(f"ours[{r}]", arrays, model)
        n = min(tr.n_band, len(ode.o))
        ours_o[tr.name] = float(np.abs(tr.o[:n] - ode.o[:n]).max())
        traces[tr.name], gaits[tr.name] = tr, gait
    p = cfg.physics
    arm0 = build_biped(replace(p, armature=0.0))
    traces["ODE[here]"] = ode_run(arm0, ode.o, name="ODE[here]")
    for name, mdl, rule in (
        ("MuJoCo", model, "implicit"),
        ("MuJoCo[arm 0]", arm0, "implicit"),
        ("MuJoCo[servo_gains kv]", model, "servo_gains"),
    ):
        traces[name] = mujoco_run(mdl, ode.o, name=name, friction=p.friction, kv_rule=rule)
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    engines, div = fixture_tables(traces, lo, hi, ours_o)
    f_right, f_shift = follow(ode, lo, hi), follow(ode, lo, hi, o_shift=1)
    kv = traces["MuJoCo"].notes["kv"]
    kv_sg = traces["MuJoCo[servo_gains kv]"].notes["kv"]
    notes = [
        f"- Mapping check (ODE): joints follow the servo of o row k - 1 on "
        f"{100 * f_right.mean():.1f}% of steps (per joint "
        f"{', '.join(f'{100 * x:.0f}' for x in f_right)}); with o of row k instead, "
        f"{100 * f_shift.mean():.1f}%. Ranges: hip [{lo[0]:.4f}, {hi[0]:.4f}], knee "
        f"[{lo[1]:.4f}, {hi[1]:.4f}], ankle [{lo[2]:.4f}, {hi[2]:.4f}] rad "
        "(physics/model.py HIP/KNEE/ANKLE_RANGE; the ankle's axis is +y, the others' -y).",
        f"- MuJoCo's servos: kv = fmax / V_SAT = {kv[0]:g} N m s/rad on every joint "
        f"(bench/mjcf.py's implicitfast rule; the torque bound {model.joint_max_torque[0]:g} "
        f"N m is reached at {V_SAT:g} rad/s of velocity error). MuJoCo[servo_gains kv]: "
        f"bench/mjcf.servo_gains, which caps kv for explicit Euler whatever the integrator: "
        f"{', '.join(f'{x:.2f}' for x in kv_sg)} N m s/rad.",
        "- Our replays' own gaits (gait.json): "
        + "; ".join(
            f"{k}: {g['gait_class']}, {g['duration_s']:.2f} s, {g['distance_m']:.3f} m"
            for k, g in gaits.items()
        )
        + ".",
        "- Contact points on neither foot (over the steps run): "
        + ", ".join(f"{k} {t.other_contacts}" for k, t in traces.items())
        + f". ODE's deepest contact: {ode.notes['max_depth_mm']:.1f} mm.",
    ]
    noise = noise_table(toml, readings, arm0, work) if args.noise else []
    out = [
        "## Fixture: the ODE robust walker in three engines",
        "",
        f"Command: `{command_line('bench/parity.py')}`",
        "",
        f"Fixture `{fixture}`; ours: `{args.template}` with the fixture's network, node noise 0, "
        "replayed by `cpg replay`; the readings: "
        + "; ".join(f"{r}: {' '.join(READINGS[r]) or 'the defaults'}" for r in readings)
        + ". Every engine is driven by the CSV's outputs through the servo mapping (ours by "
        "its own network, whose outputs are the CSV's: last column). Band [0.9, 1.1] x the "
        "initial COM height; foot z: the foot body's COM, as its change from the initial "
        "value.",
        "",
        engines,
        "",
        div,
        "",
        *notes,
        *noise,
    ]
    return "\n".join(out)


def noise_table(toml: Path, readings: list[str], model, work: Path) -> list[str]:
    """The fixture under node noise: ODE (here) on ``NOISE_TRIALS`` noisy output series
    (bench/transfer.py's draws), ours under each reading by ``cpg robustness`` (its
    held-out draws, seed 0, IEEE arithmetic): markdown lines."""
    from runner.evolution import champions

    cfg, champ, _ = champions.load_champion_file(toml)
    n = int(round(cfg.fitness.episode / cfg.physics.dt))
    ode_whole, ode_med = in_band([ode_run(model, x) for x in noisy_outputs(cfg, champ, n)], n, DT)
    rows = [f"| ODE (here) | {ode_whole} (in the band throughout) | {ode_med:.2f} | |"]
    cpg = Path(sys.executable).parent / "cpg"
    for r in readings:
        out = work / f"robust-{r}"
        sets = [a for s in READINGS[r] for a in ("--set", s)]
        subprocess.run(
            [str(cpg), "robustness", str(toml), "--noise", f"{NOISE_VARIANCE:g}", "--trials",
             str(NOISE_TRIALS), "--seed", "0", "--fast-math", "this", "--threads", "1",
             "--out", str(out), "--force", *sets],
            check=True, capture_output=True,
        )  # fmt: skip
        (row,) = json.loads((out / "robustness.json").read_text())
        cls = ", ".join(f"{k} {v}" for k, v in row["classes"].items() if v)
        rows.append(
            f"| ours[{r}] | {row['walkers']} walkers ({cls}) | {row['median_duration_s']:.2f} "
            f"| {row['mean_distance_m']:.2f} |"
        )
    return [
        "",
        f"Under node noise of variance {NOISE_VARIANCE:g}, {NOISE_TRIALS} replays each (ODE: "
        "the float64 reference network's outputs under bench/transfer.py's fixed draws, in "
        "bench/ode_engine.py; ours: `cpg robustness` of the fixture's champion file under the "
        "reading, seed 0, IEEE arithmetic, classified by our gait classifier):",
        "",
        "| engine | whole 8 s | median time in band (s) | mean distance (m) |",
        "|---|---|---:|---:|",
        *rows,
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fixture", default=str(FIXTURE))
    ap.add_argument(
        "--template",
        default=str(TEMPLATE.relative_to(ROOT)),
        help="the champion file whose config the fixture's network gets",
    )
    ap.add_argument("--out", default=str(OUT.relative_to(ROOT)))
    ap.add_argument(
        "--readings", default="today,ode_contacts,ode", help=f"of {', '.join(READINGS)}"
    )
    ap.add_argument(
        "--no-noise", dest="noise", action="store_false",
        help="skip the node-noise table (16 replays per reading and in ODE)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    text = run_fixture(args)
    print(text)
    write_section(args.out, "fixture", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
