"""``cpg replay``: a saved champion re-simulated by the evaluation kernel and recorded.

The champion (from a run directory's ``champions.npz`` or a champion file;
``runner.evolution.champions``) is evaluated exactly as during the evolution, under its
run's ``config.toml``: with no parameter changed, the replayed fitness equals the
recorded one bit for bit. Its frames come from the same kernel
(``runner.evolution.frames``), so the recorded motion is the evaluated one.

Changed parameters (``--set KEY=VALUE`` as for ``cpg run``, and the shorthands
``--mass-scale``, ``--slope``, ``--seconds`` for ``physics.mass_scale``,
``physics.slope_deg`` and ``fitness.episode``) are ``--set`` overrides of the run's config,
checked like any config.
"""

from pathlib import Path

from runner.config.schema_modulation import coef_label
from runner.evolution import champions, frames
from runner.measure import trajectory
from runner.rundir import RunDir
from runner.see import recording

REPLAYS = "replays"


def replay_overrides(mass_scale, slope_deg, seconds) -> list[str]:
    """The ``--set`` overrides of a replay's changed mass scale, slope and episode length."""
    sets = []
    for key, value in (
        ("physics.mass_scale", mass_scale),
        ("physics.slope_deg", slope_deg),
        ("fitness.episode", seconds),
    ):
        if value is not None:
            sets.append(f"{key}={float(value)!r}")
    return sets


def _outputs(source: Path, name: str, out, is_file: bool) -> tuple[Path, Path]:
    """(rrd path, gait.json path): ``out`` ending in .rrd -> it and ``<stem>.gait.json``
    beside it; ``out`` a directory -> ``DIR/<name>.rrd`` and ``DIR/gait.json``; no
    ``out`` -> ``replays/<name>.rrd`` in the run directory (``runs/replay-<stem>/`` for a
    champion file)."""
    if out is not None and str(out).endswith(".rrd"):
        rrd = Path(out)
        return rrd, rrd.with_name(f"{rrd.stem}.gait.json")
    if out is None:
        folder = Path("runs") / f"replay-{source.stem}" if is_file else source / REPLAYS
        return folder / f"{name}.rrd", folder / f"{name}.gait.json"
    return Path(out) / f"{name}.rrd", Path(out) / "gait.json"


def replay(
    source: str | Path,
    strategy: str | None = None,
    run: int | None = None,
    rank: int = 0,
    sets: list[str] | tuple[str, ...] = (),
    out: str | Path | None = None,
    record_frames: bool = True,
) -> dict:
    """Re-simulate a champion of a run directory (``runner.evolution.champions.select``) or
    of a champion file (``source`` a ``.toml``), its config changed by the ``--set``
    overrides ``sets`` (``replay_overrides`` makes the shorthands'); write its ``.rrd``,
    trajectory ``.npz`` and ``gait.json`` (``_outputs``). Returns what was done (fitness
    replayed and recorded, the gait)."""
    source = Path(source)
    is_file = source.is_file()
    if is_file:
        cfg, champ, _ = champions.load_champion_file(source, sets)
    else:
        champ = champions.select(source, strategy, run, rank)
        cfg = champions.body_config(champions.run_config(source, sets), champ)
    changed = bool(sets)
    evaluator = champions.make_evaluator(cfg)
    fitness, result = champions.evaluate(cfg, champ, evaluator)
    # The recorded fitness is this episode's only when the evolution scored one unperturbed
    # episode per genome; with fitness.trials > 1 it is the trials' aggregate.
    comparable = not changed and cfg.fitness.trials == 1
    info = {
        "champion": champ.key,
        "seed": champ.seed,
        "fitness_recorded": champ.fitness,
        "fitness_replayed": fitness,
        "bit_identical": bool(fitness == champ.fitness) if comparable else None,
        "recorded_as": recorded_as(cfg),
        "changed": changed,
        "overrides": list(sets),
        "steps": int(result["steps"][0]),
        "mass_scale": cfg.physics.mass_scale,
        "slope_deg": cfg.physics.slope_deg,
        "episode_s": cfg.fitness.episode,
        "biped": cfg.physics.biped,
        "coef": coef_label(cfg.ctrnn.coef),
    }
    if not record_frames:
        return info
    traj = frames.frames(cfg, champ, evaluator)
    gait = frames.gait_of(cfg, champ, evaluator, int(result["ended"][0]), traj)
    name = champ.key + suffix(sets)
    rrd, gait_path = _outputs(source, name, out, is_file)
    same = f", bit-identical: {info['bit_identical']}" if comparable else ""
    text = (
        f"# {champ.key}\n\nfitness {fitness:.4f} m (recorded during evolution: "
        f"{champ.fitness:.4f} m, {info['recorded_as']}){same}; gait: {gait['gait_class']}, "
        f"{gait['steps_left']} + {gait['steps_right']} steps"
        f"\n\nbiped {cfg.physics.biped}, mass x{cfg.physics.mass_scale:g}, slope "
        f"{cfg.physics.slope_deg:g} deg, {cfg.fitness.episode:g} s, "
        f"coef {coef_label(cfg.ctrnn.coef)}"
        + (f"; changed: {', '.join(sets)}" if sets else "")
        + "\n"
    )
    recording.write_replay(rrd, evaluator.model, traj, cfg.physics.ground_profile, name, info=text)
    trajectory.save(RunDir(rrd.parent), f"{rrd.stem}.npz", evaluator.model, traj, **info)
    RunDir(gait_path.parent).write_json(gait_path.name, {"champion": champ.key, **gait})
    info.update(
        rrd=str(rrd), npz=str(rrd.with_suffix(".npz")), gait_json=str(gait_path),
        frames=traj.n_steps, gait=gait,
    )  # fmt: skip
    return info


def recorded_as(cfg) -> str:
    """What the evolution recorded as a champion's fitness under ``cfg``, in words."""
    f = cfg.fitness
    if f.trials == 1:
        return "one episode"
    how = f"the {f.quantile:g} quantile" if f.aggregate == "quantile" else f"the {f.aggregate}"
    return f"{how} of {f.trials} perturbed trials; this replay is the unperturbed episode"


# The shorthands' names in a replay's file name; any other key by its last part.
_SHORT = {"physics.mass_scale": ("mass", ""), "physics.slope_deg": ("slope", ""),
          "fitness.episode": ("", "s")}  # fmt: skip


def suffix(sets) -> str:
    """The file-name suffix of a replay under the overrides ``sets``: ``-mass2-slope4-0.5s``
    for the shorthands, ``-<last key part><value>`` for any other ``--set``."""
    parts = []
    for item in sets:
        key, _, value = (x.strip() for x in item.partition("="))
        value = "".join(c for c in value if c.isalnum() or c in ".+-_")
        try:
            value = f"{float(value):g}"
        except ValueError:
            pass
        before, after = _SHORT.get(key, (key.rpartition(".")[2], ""))
        parts.append(f"{before}{value}{after}")
    return "".join(f"-{p}" for p in parts)
