"""Single-factor experiments inside ODE: which of ODE's mechanisms makes a gait walk there.

Usage::

    .venv/bin/python bench/ode_factors.py [FILE.toml ...] [--fixture DIR] [--factors a,b]
                                          [--trials 16] [--out bench/results_parity.md]

bench/transplant.py compares our solver with ODE one step at a time; this bench asks the
converse question inside ODE itself (bench/ode_engine.py, the fixture's set-up): change
one ODE setting at a time (``FACTORS``) towards what our solver does, and see whether the
gait still walks. Each champion (the ODE fixture's network in
experiments/champions/fig6_flat_walker.toml's config, and every champion file given) is
driven open loop by its own network's outputs (``ctrnn.simulate_reference``, float64,
from y = 0 through the warm-up): once without node noise, and ``--trials`` times under
node noise of variance 1e-4 (bench/transfer.py's fixed draws). Per factor and champion:
whether the noise-free episode stays in the band for the whole episode, and how many of
the noisy ones do.

Our solver is rigid where ODE is soft: reduced coordinates (ODE: maximal coordinates,
hinges held by rows with the world ERP and CFM), contact and joint rows at a relative
compliance of 1e-8 (ODE: CFM 1e-5, i.e. 1e-3 in impulse units at dt 0.01). The factors
stiffen ODE's joints, its contacts and its friction one at a time, switch its gyroscopic
term off, and swap its direct LCP solver for quickstep's iterations.

It writes the ode_factors section of ``--out`` (the other sections are kept).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

from bench.engines import (  # noqa: E402
    FIXTURE,
    OUT,
    TEMPLATE,
    command_line,
    fixture_champion,
    in_band,
    write_section,
)
from bench.ode_engine import ode_run  # noqa: E402
from bench.transfer import NOISE_VARIANCE, episode_of, noisy_outputs  # noqa: E402

# key: (what it changes, ode_run keywords: erp and cfm are the world's, engine OdeBiped's)
FACTORS = {
    "ode": ("the fixture's set-up", {}),
    "joint_erp_0.8": (
        "joints stiffer: world ERP 0.8, contacts keep 0.2",
        dict(erp=0.8, engine=dict(contact_erp=0.2)),
    ),
    "joint_erp_0.05": (
        "joints softer: world ERP 0.05, contacts keep 0.2",
        dict(erp=0.05, engine=dict(contact_erp=0.2)),
    ),
    "joint_cfm_1e-10": (
        "joints, stops and friction rows rigid: world CFM 1e-10, normal rows keep 1e-5",
        dict(cfm=1e-10, engine=dict(contact_cfm=1e-5)),
    ),
    "row_cfm_1e-10": (
        "hinge positional and friction rows rigid: CFM 1e-10 (motor, stop, normal rows 1e-5)",
        dict(engine=dict(row_cfm=1e-10, contact_cfm=1e-5)),
    ),
    "hinge_cfm_1e-10": (
        "hinge positional rows rigid: world CFM 1e-10, friction (slip) and normal rows 1e-5",
        dict(engine=dict(row_cfm=1e-10, contact_cfm=1e-5, friction_cfm=1e-5)),
    ),
    "friction_cfm_1e-10": (
        "friction rows rigid: slip 1e-10",
        dict(engine=dict(friction_cfm=1e-10)),
    ),
    "motor_cfm_1e-10": ("motor rows rigid: AMotor CFM 1e-10", dict(engine=dict(motor_cfm=1e-10))),
    "stop_cfm_1e-10": ("stop rows rigid: hinge stop CFM 1e-10", dict(engine=dict(stop_cfm=1e-10))),
    "normal_cfm_1e-10": (
        "normal rows rigid: contact CFM 1e-10",
        dict(engine=dict(contact_cfm=1e-10)),
    ),
    "cfm_1e-10": ("every row rigid: CFM 1e-10", dict(cfm=1e-10)),
    "contact_erp_0.05": ("contact ERP 0.05", dict(engine=dict(contact_erp=0.05))),
    "contact_erp_0.8": ("contact ERP 0.8", dict(engine=dict(contact_erp=0.8))),
    "no_gyroscopic": ("no gyroscopic term", dict(engine=dict(gyroscopic=False))),
    "quickstep_20": ("quickstep (PGS), 20 iterations", dict(engine=dict(quickstep=20))),
}


def champion_runs(path: Path, factors: dict, trials: int) -> dict:
    """{factor: (noise-free whole episode: bool, noisy whole episodes: int, median s)}."""
    from dataclasses import replace

    from runner.evolution.champions import load_champion_file
    from runner.evolution.evaluator import build_biped
    from runner.experiments.paper import open_loop_outputs

    cfg, champ, _ = load_champion_file(path)
    model = build_biped(replace(cfg.physics, armature=0.0))  # ODE has no armature
    common, mapping = episode_of(cfg)
    common.update(mapping)
    n_steps = common["n_steps"]
    clean = open_loop_outputs(cfg, champ, n_steps)
    noisy = noisy_outputs(cfg, champ, n_steps, trials=trials)
    out = {}
    for name, (_, kw) in factors.items():
        print(f"  {path.name}: {name}", file=sys.stderr, flush=True)
        tr = ode_run(model, clean, **common, **kw)
        runs = [ode_run(model, x, **common, **kw) for x in noisy]
        out[name] = (tr.n_band >= n_steps, *in_band(runs, n_steps, cfg.physics.dt))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", metavar="FILE.toml", help="champion files")
    ap.add_argument("--fixture", default=str(FIXTURE), help="'' for none")
    ap.add_argument("--factors", default=",".join(FACTORS), help="comma-separated FACTORS keys")
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--out", default=str(OUT.relative_to(ROOT)))
    args = ap.parse_args(argv)
    names = [f for f in args.factors.split(",") if f]
    bad = [f for f in names if f not in FACTORS]
    if bad:
        raise SystemExit(f"unknown factors {bad}; valid: {list(FACTORS)}")
    factors = {k: FACTORS[k] for k in names}
    files = [Path(f) for f in args.files]
    if args.fixture:
        work = Path(tempfile.mkdtemp(prefix="ode-factors-"))
        fx = Path(args.fixture)
        files.insert(0, fixture_champion(fx, TEMPLATE, work / f"{fx.name}.toml"))
    results = {f.name: champion_runs(f, factors, args.trials) for f in files}
    cols = list(results)
    lines = [
        "## Single factors inside ODE",
        "",
        f"Command: `{command_line('bench/ode_factors.py')}`",
        "",
        "ODE (bench/ode_engine.py) with one setting changed at a time; each champion driven "
        "open loop by its own network's outputs. A cell: noise-free episode in the band "
        f"throughout (yes/no); of {args.trials} replays under node noise {NOISE_VARIANCE:g}, "
        "how many stay in the band throughout (their median time in band, s).",
        "",
        "| factor | " + " | ".join(cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for name in factors:
        cells = []
        for c in cols:
            ok, k, med = results[c][name]
            cells.append(f"{'yes' if ok else 'no'}; {k} ({med:.2f})")
        lines.append(f"| {factors[name][0]} (`{name}`) | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    print(text)
    write_section(args.out, "ode_factors", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
