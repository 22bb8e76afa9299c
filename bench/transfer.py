"""Transfer: committed champion files replayed in MuJoCo and ODE, each under its own config.

Usage::

    .venv/bin/python bench/transfer.py FILE.toml [FILE.toml ...] [--out bench/results_parity.md]

The transfer mode of the engine parity (bench/parity.py is the fixture mode, whose docstring
describes the engines; what both share is in bench/engines.py). Each champion file is
replayed in MuJoCo and in ODE (bench/ode_engine.py: ODE 0.16.2 as the fixture's header
sets it up, the body without armature, which ODE has not) under its own config (body,
slope or flat-to-slope ground, mapping, band, episode): the outputs come from the
champion's own network, the ``activation`` series of our replay's .npz (``cpg replay
FILE -o DIR -q``; a second replay with the band opened when ours leaves it early, to get
the whole series); valid for open-loop networks only, so a file with sensors (``[sensors]
inputs``, a slope-driven coef) is skipped. Per champion and engine: the time in band,
the distance (along the walking direction), how it ended and how closely the joints
follow the command, beside our replay's ``gait.json`` (``gait_class``, ``duration_s``,
``distance_m``). The replay is the config's own episode: a champion evolved under node
noise replays under that noise, keyed by its network (``runner.evolution.evaluator``),
so the series is one draw of it.

Robustness in ODE: ``NOISE_TRIALS`` replays in ODE, each driven by the network's outputs
under node noise of ``NOISE_VARIANCE`` (``noisy_outputs``: the float64 reference network,
fixed draws, not ``cpg robustness``'s), counted when they stay in the band for the whole
episode (a weaker test than our gait classifier's "walker"; their median time in band
beside it). A champion with a coef schedule gets none (the reference has no schedule).
``--fixture DIR`` adds the ODE fixture's network, in fig6_flat_walker.toml's config, as
the first row.

It writes the transfer section of ``--out`` (the other sections are kept). Costs: each
``cpg replay`` starts a process with one biped (a new body or ``contact_points`` compiles
the kernel once, about 2 minutes; cached afterwards); an episode takes well under a
second in MuJoCo and about 0.7 s in ODE.
"""

from __future__ import annotations

import argparse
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
    OUT,
    TEMPLATE,
    command_line,
    cpg_replay,
    fixture_champion,
    follow,
    in_band,
    mujoco_run,
    write_section,
)
from bench.ode_engine import ode_run  # noqa: E402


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


NOISE_VARIANCE, NOISE_TRIALS, NOISE_SEED = 1e-4, 16, 2012


def noisy_outputs(cfg, champ, n_steps: int, variance=NOISE_VARIANCE, trials=NOISE_TRIALS):
    """[trials, n_steps, N] the champion's open-loop outputs under node noise of
    ``variance``, float64 (``ctrnn.simulate_reference`` from y = 0 through the warm-up, as
    ``runner.experiments.paper.open_loop_outputs``): trial k keyed by net_id k and the
    seed ``NOISE_SEED``, so the draws are fixed, and independent of ``cpg robustness``'s."""
    import ctrnn
    from runner.evolution import genome

    spec = genome.get_strategy(champ.strategy)
    settings = genome.settings_for(cfg, spec.ctrnn_variant, variance, NOISE_SEED)
    weight = champ.weight if champ.weight.ndim == 2 else champ.weight[0]
    params = ctrnn.Params(
        np.repeat(weight[None], trials, 0),
        np.repeat(champ.tau.reshape(1, -1), trials, 0),
        np.repeat(champ.bias0.reshape(1, -1), trials, 0),
        net_id=np.arange(trials),
    )
    warm = cfg.fitness.warmup_steps
    res = ctrnn.simulate_reference(params, np.zeros(params.tau.shape), warm + n_steps, settings)
    return res.output[:, warm + 1 :]


def episode_of(cfg) -> tuple[dict, dict]:
    """(the episode's keywords of ``mujoco_run`` / ``ode_run`` under ``cfg``: steps,
    ground, friction, band and the height it is measured by; the mapping's keywords)."""
    p, fit = cfg.physics, cfg.fitness
    ground = p.ground_profile
    transition = p.transition_x if ground.n_planes > 1 else None

    def height(points):
        return ground.separation(points)[0]

    common = dict(
        n_steps=int(round(fit.episode / p.dt)),
        slope_deg=p.slope_deg if transition else ground.slope_at(0.0),
        transition_x=transition,
        friction=p.friction,
        band=(fit.height_lo, fit.height_hi),
        height=height,
        height_of=fit.height_of,
    )
    c = cfg.coupling
    return common, dict(mapping=c.mapping, gain=c.gain, vmax=c.max_velocity)


def transfer_one(path: Path, work: Path) -> dict:
    """One champion file: our replay's gait and MuJoCo's episode on its outputs."""
    from runner.config.schema_modulation import CoefSchedule
    from runner.evolution.champions import load_champion_file
    from runner.evolution.evaluator import build_biped
    from runner.experiments.paper import open_loop_outputs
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
    common, mapping = episode_of(cfg)
    slope0 = p.ground_profile.slope_at(0.0)
    transition = common["transition_x"]
    fwd = forward_axis(slope0)
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    # ODE has no armature (bench/ode_engine.py); MuJoCo gets the model's, as ours does.
    ode_model = build_biped(replace(p, armature=0.0))
    for engine, run, mdl in (("mujoco", mujoco_run, model), ("ode", ode_run, ode_model)):
        tr = run(mdl, o, **common, **mapping)
        row[engine] = {
            "duration_s": tr.n_run * p.dt,
            "distance_m": tr.distance(fwd),
            "ended": tr.ended,
            "follow": float(follow(tr, lo, hi, **mapping).mean()) if tr.n_band else 0.0,
        }
    # ODE under node noise: the whole episode in the band, of NOISE_TRIALS replays
    row["ode"]["noisy"] = None
    if not isinstance(cfg.ctrnn.coef, CoefSchedule):  # the reference knows no schedule
        if cfg.ctrnn.noise_variance == 0.0:  # the reference is our network: a check
            ref = open_loop_outputs(cfg, champ, len(o))
            assert np.allclose(ref, o, atol=1e-5), "the reference network is not ours"
        noisy = [
            ode_run(ode_model, x, **common, **mapping) for x in noisy_outputs(cfg, champ, n_steps)
        ]
        row["ode"]["noisy"], row["ode"]["noisy_median_s"] = in_band(noisy, n_steps, p.dt)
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
    rows, files = [], list(args.files)
    if args.fixture:  # the ODE-evolved fixture as the first row, in the template's config
        fixture = Path(args.fixture)
        files.insert(0, fixture_champion(fixture, TEMPLATE, work / f"{fixture.name}.toml"))
    for f in files:
        try:
            rows.append(transfer_one(Path(f), work))
        except (subprocess.CalledProcessError, ValueError, KeyError, AssertionError) as e:
            rows.append({"file": Path(f).name, "champion": "?", "skipped": f"failed: {e}"})
    engines = (("mujoco", "MuJoCo"), ("ode", "ODE"))
    head = " | ".join(
        f"{e}: in band (s) | {e}: distance (m) | {e}: ended | {e}: follow (%)" for _, e in engines
    )
    lines = [
        "## Transfer: committed champions in MuJoCo and ODE",
        "",
        f"Command: `{command_line('bench/transfer.py')}`",
        "",
        "Each engine is driven by the champion's own outputs (our replay's `activation`, open "
        "loop) under the champion's own config: MuJoCo (implicitfast, the velocity servos of "
        "bench/mjcf.py) and ODE 0.16.2 (bench/ode_engine.py: dWorldStep, velocity AMotors, "
        "six box geoms per foot, no armature). Ours: the replay's gait.json. 'ended': time "
        "(the whole episode in the band), low or high (left the band). 'follow': the "
        "engine's joints within 0.1 rad/s of the commanded rate, % of its in-band steps.",
        "",
        f"| champion | setting | ours: class | ours: in band (s) | ours: distance (m) | {head} "
        f"| ODE, node noise {NOISE_VARIANCE:g}: whole episode (of {NOISE_TRIALS}) | ODE, noise: "
        "median in band (s) |",
        "|---|---|---|---:|---:|" + "---:|---:|---|---:|" * len(engines) + "---:|---:|",
    ]
    for r in rows:
        name = f"{r['file']} ({r['champion']})"
        if "skipped" in r:
            lines.append(f"| {name} | {r['skipped']} |" + " |" * (5 + 4 * len(engines)))
            continue
        o = r["ours"]
        cut = "" if r["o_steps"] >= r["n_steps"] else f" (o for {r['o_steps']} steps only)"
        cells = [
            f"{m['duration_s']:.2f} | {m['distance_m']:.3f} | {m['ended']} | "
            f"{100 * m['follow']:.1f}"
            for m in (r[e] for e, _ in engines)
        ]
        lines.append(
            f"| {name} | {r['setting']}{cut} | {o['gait_class']} | {o['duration_s']:.2f} | "
            f"{o['distance_m']:.3f} | {' | '.join(cells)} | "
            + (
                f"{r['ode']['noisy']} | {r['ode']['noisy_median_s']:.2f} |"
                if r["ode"]["noisy"] is not None
                else "- (a coef schedule) | - |"
            )
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", metavar="FILE.toml", help="champion files to replay")
    ap.add_argument("--out", default=str(OUT.relative_to(ROOT)))
    ap.add_argument(
        "--fixture",
        metavar="DIR",
        help="also replay an ODE fixture's network (network.toml) in "
        f"{TEMPLATE.relative_to(ROOT)}'s config, as the first row",
    )
    args = ap.parse_args(argv)
    text = run_transfer(args)
    print(text)
    write_section(args.out, "transfer", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
