"""``cpg replay``: a saved champion re-simulated by the evaluation kernel and recorded.

The champion (``champions.npz``, ``runner.evolution.evolve``) is decoded and evaluated
exactly as during the evolution: ``runner.evolution.evaluator.Evaluator`` (the fused
episode kernel) scored by ``runner.evolution.evolve.score``, under the run
directory's ``config.toml``. With no parameter changed, the replayed fitness
equals the recorded one bit for bit.

The kernel lets nothing out but the episode's result, so frames come from the
same kernel too: frame ``t`` is the state it leaves after an episode of ``t``
physics steps (every episode restarts from the same initial state, and the
kernel is deterministic), so the recorded motion is the evaluated one, not a
re-implementation. That costs ``T^2 / 2`` physics steps for ``T`` frames: a
few seconds for the paper's 8 s episodes. Frame 0 is the initial pose after
the network's warm-up; frames stop where the episode ended (a fall).

Changed parameters (``--mass-scale``, ``--slope``, ``--seconds``) become
``--set`` overrides of ``physics.mass_scale``, ``physics.slope_deg`` and
``fitness.episode``, checked like any config.
"""

import dataclasses
from pathlib import Path

import numpy as np
import taichi as ti

from runner import saved
from runner.config.schema_modulation import coef_label
from runner.config.schema_sensors import MAX_SENSORS

REPLAYS = "replays"


class ReplayError(Exception):
    """A champion that cannot be selected or replayed (one line)."""


@dataclasses.dataclass(frozen=True)
class Champion:
    """One saved champion: its run's key (``<strategy>_<replicate:03d>``), the
    recorded fitness (m) and its decoded parameters (with ``[sensors]``: its sensor
    weights [n, MAX_SENSORS] and coef gain; None and 0 in open loop)."""

    key: str
    strategy: str
    replicate: int
    seed: int
    fitness: float
    weight: np.ndarray
    tau: np.ndarray
    bias0: np.ndarray
    sensor_weight: np.ndarray | None = None
    coef_gain: float = 0.0
    generation: int | None = None  # the generation whose best it is, when not the final one


def _champion(key: str, arrays: dict, generation: int | None = None) -> Champion:
    """The run's final champion, or (``generation``) the best of that generation."""
    strategy, _, replicate = key.rpartition("_")
    f = np.asarray(arrays["generation_fitness"], dtype=np.float64)
    chosen = arrays.get("final_generation")  # which generation's best is the champion
    what = "final"
    if generation is not None:
        if not 0 <= generation < len(f) or np.isnan(f[generation]):
            raise ReplayError(f"--generation {generation}: run {key} has generations 0 to "
                              f"{int(np.sum(~np.isnan(f))) - 1}")  # fmt: skip
        rows = {k.replace("generation_", "final_", 1): v[generation : generation + 1]
                for k, v in arrays.items() if k.startswith("generation_")}  # fmt: skip
        arrays = {**arrays, **rows}
        chosen, what = generation, "generation"
    sensor_weight = arrays.get("final_sensor_weight")
    return Champion(
        key=key,
        strategy=strategy,
        replicate=int(replicate),
        seed=int(arrays["seed"]),
        fitness=float(np.nanmax(f) if chosen is None else f[int(chosen)]),
        generation=None if what == "final" else int(chosen),
        weight=np.asarray(arrays["final_weight"]),
        tau=np.asarray(arrays["final_tau"]),
        bias0=np.asarray(arrays["final_bias0"]),
        sensor_weight=None if sensor_weight is None else np.asarray(sensor_weight)[0],
        coef_gain=float(np.ravel(arrays.get("final_coef_gain", [0.0]))[0]),
    )


def select(
    run_dir: str | Path,
    strategy: str | None = None,
    run: int | None = None,
    rank: int = 0,
    generation: int | None = None,
) -> Champion:
    """The champion of ``strategy`` (default: the best of all strategies) from
    replicate ``run``, or else the ``rank``-th best run of that strategy (0 = best); with
    ``generation``, that generation's best of the run instead of its final champion."""
    champs = [_champion(k, a, generation) for k, a in saved.champions(run_dir).items()]
    if not champs:
        raise ReplayError(f"{run_dir}: champions.npz holds no champion")
    strategies = sorted({c.strategy for c in champs})
    if strategy is None:
        strategy = max(champs, key=lambda c: c.fitness).strategy
    pool = [c for c in champs if c.strategy == strategy]
    if not pool:
        raise ReplayError(f"no champions of strategy {strategy!r}; saved: {', '.join(strategies)}")
    if run is not None:
        hit = [c for c in pool if c.replicate == run]
        if not hit:
            have = ", ".join(str(c.replicate) for c in pool)
            raise ReplayError(f"no run {run} of strategy {strategy!r}; saved runs: {have}")
        return hit[0]
    order = sorted(pool, key=lambda c: (-c.fitness, c.replicate))
    if not 0 <= rank < len(order):
        raise ReplayError(f"--rank {rank}: strategy {strategy!r} has {len(order)} runs")
    return order[rank]


def replay_config(
    run_dir: str | Path,
    mass_scale: float | None = None,
    slope_deg: float | None = None,
    seconds: float | None = None,
):
    """The run's config with the replay's changes (``runner.config.loader.ConfigError`` if bad)."""
    from runner.config.schema import load_config

    path = Path(run_dir) / "config.toml"
    if not path.is_file():
        raise saved.MissingData(f"{path}: missing")
    return load_config(path, replay_overrides(mass_scale, slope_deg, seconds))


def _args(cfg, champ: Champion, evaluator) -> tuple:
    """The champion as ``Evaluator.evaluate`` / ``start`` arguments, ``evaluator`` set to
    ``cfg`` (its rule, coef schedule and bias clip)."""
    evaluator.configure(cfg)
    from runner.evolution import genome

    adapt = np.array([int(genome.get_strategy(champ.strategy).adapts)])
    sensor_weight = None if champ.sensor_weight is None else champ.sensor_weight[None]
    return (
        champ.weight[None] if champ.weight.ndim == 2 else champ.weight,
        champ.tau.reshape(1, -1),
        champ.bias0.reshape(1, -1),
        adapt,
        sensor_weight,
        np.array([champ.coef_gain]),
    )


_EVALUATORS: dict = {}


def make_evaluator(cfg):
    """An evaluator of the evolution's own capacity (``evolution.batch_bipeds``:
    a biped's episode does not depend on its batch). One per body structure and
    capacity is kept for the process (``Evaluator.accepts``: another mass, sole or slope
    is a change of values, not a recompile); it takes this ``cfg``'s settings."""
    from runner.evolution.evaluator import Evaluator

    capacity = cfg.evolution.batch_bipeds
    evaluator = next((e for e in _EVALUATORS.get(capacity, []) if e.accepts(cfg)), None)
    if evaluator is None:
        evaluator = Evaluator(cfg, capacity)
        _EVALUATORS.setdefault(capacity, []).append(evaluator)
    evaluator.configure(cfg)
    return evaluator


def evaluate(cfg, champ: Champion, evaluator=None) -> tuple[float, dict]:
    """(fitness, the evaluator's result) of one champion, as the evolution scores it."""
    from runner.evolution.evolve import score

    evaluator = evaluator or make_evaluator(cfg)
    result = evaluator.evaluate(*_args(cfg, champ, evaluator))
    fitness, _ = score(result, cfg)
    return float(fitness[0]), result


class _FrameBuffers:
    """The first ``n`` bipeds' state after a launch, copied out by a small kernel (reading
    whole fields of the evolution's capacity once per frame would dominate)."""

    def __init__(self, model, evaluator, n: int):
        st = evaluator.state
        nb = model.n_bodies
        self.pos = np.zeros((n, nb, 3))
        self.rot = np.zeros((n, nb, 3, 3))
        self.com = np.zeros((n, nb, 3))
        self.q = np.zeros((n, st.joint_q.shape[1]))
        self.cpos = np.zeros((n, st.contact_pos.shape[1], 3))
        self.count = np.zeros(n, dtype=np.int32)
        self.y = np.zeros((n, model.n_joints))
        self.bias = np.zeros((n, model.n_joints))
        self.ended = np.zeros(n, dtype=np.int32)
        self.steps = np.zeros(n, dtype=np.int32)

    def read(self, evaluator) -> None:
        _kernel_frame(
            evaluator.state, evaluator.net, evaluator.episode, self.pos, self.rot, self.com,
            self.q, self.cpos, self.count, self.y, self.bias, self.ended, self.steps,
        )  # fmt: skip


@ti.kernel
def _kernel_frame(
    state: ti.template(),
    net: ti.template(),
    episode: ti.template(),
    pos: ti.types.ndarray(),
    rot: ti.types.ndarray(),
    com: ti.types.ndarray(),
    q: ti.types.ndarray(),
    cpos: ti.types.ndarray(),
    count: ti.types.ndarray(),
    y: ti.types.ndarray(),
    bias: ti.types.ndarray(),
    ended: ti.types.ndarray(),
    steps: ti.types.ndarray(),
):
    """Copy bipeds 0 .. n-1's body frames, joint angles, contacts, network state and
    episode status."""
    for i_e in range(pos.shape[0]):
        for i_b in range(pos.shape[1]):
            for a in ti.static(range(3)):
                pos[i_e, i_b, a] = state.xpos[i_e, i_b][a]
                com[i_e, i_b, a] = state.xcom[i_e, i_b][a]
                for c in ti.static(range(3)):
                    rot[i_e, i_b, a, c] = state.xrot[i_e, i_b][a, c]
        for i_j in range(q.shape[1]):
            q[i_e, i_j] = state.joint_q[i_e, i_j]
        for i_c in range(cpos.shape[1]):
            for a in ti.static(range(3)):
                cpos[i_e, i_c, a] = state.contact_pos[i_e, i_c][a]
        count[i_e] = state.n_contacts[i_e]
        for i_n in range(y.shape[1]):
            y[i_e, i_n] = net.neuron_y[i_e, i_n]
            bias[i_e, i_n] = net.neuron_bias[i_e, i_n]
        ended[i_e] = episode.ended[i_e]
        steps[i_e] = episode.steps[i_e]


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def frames(cfg, champ: Champion, evaluator):
    """The episode as a ``BipedTrajectory``: frame t is the kernel's state after t physics
    steps (t = 0 .. steps run), read between launches of one step each (O(T))."""
    return batch_frames(cfg, _args(cfg, champ, evaluator), evaluator)[0]


def frames_under(cfg, champ: Champion, evaluator, draws) -> list:
    """The champion's episodes under ``draws`` (``runner.evolution.trials.Draws``, one row
    per replay, at most the evaluator's capacity), side by side: one trajectory each."""
    n = len(draws)
    args = _args(cfg, champ, evaluator)
    batch = [None if a is None else np.repeat(a, n, axis=0) for a in args]
    return batch_frames(cfg, batch, evaluator, draws)


def batch_frames(cfg, args, evaluator, draws=None) -> list:
    """The episodes of a batch (``Evaluator.start`` arguments, at most its capacity) as
    ``BipedTrajectory``s, one per biped, each ending where its episode ended."""
    from runner.evolution.episode import END_TIME
    from runner.see.trajectory import BipedTrajectory, mat_to_quat

    model = evaluator.model
    n = len(args[0])
    mass = model.body_mass[None, :] * (1.0 if draws is None else draws.mass_scale)
    keys = ("pos", "rot", "com", "y", "bias", "q", "cpos", "count")
    rec = {k: [] for k in keys}
    length = np.zeros(n, dtype=int)  # frames of each biped
    buf = _FrameBuffers(model, evaluator, n)
    evaluator.start(*args, draws=draws)
    evaluator.advance(0, 0, begin=True)  # the warm-up: frame 0
    live = np.ones(n, dtype=bool)
    for t in range(evaluator.n_steps + 1):
        if t:
            evaluator.advance(t - 1, t, begin=False)
        buf.read(evaluator)
        if t:  # a biped whose episode ended before step t has no frame t
            live &= (buf.ended == END_TIME) | (buf.steps >= t)
        if not live.any():
            break
        length += live
        for k in keys:
            rec[k].append(getattr(buf, k).copy())
    a = {k: np.stack(v, axis=1) for k, v in rec.items()}  # [n, T, ...]
    a["count"][:, 0] = 0  # frame 0: before the first step's contacts
    com = (a["com"] * mass[:, None, :, None]).sum(2) / mass.sum(1)[:, None, None]
    return [
        BipedTrajectory(
            body_pos=a["pos"][i, :m],
            body_quat=mat_to_quat(a["rot"][i, :m]),
            com=com[i, :m],
            activation=_sigmoid(a["y"][i, :m] + a["bias"][i, :m]),
            joint_q=a["q"][i, :m, : model.n_joints],
            contact_pos=a["cpos"][i, :m],
            contact_count=a["count"][i, :m].astype(int),
            dt=float(cfg.physics.dt),
        )
        for i, m in enumerate(length)
    ]


def gait_of(cfg, champ: Champion, evaluator, ended: int | None = None, traj=None) -> dict:
    """The champion's gait (``runner.measure.gait.measure``) and its class, from its replayed
    frames (``traj``, or re-simulated)."""
    from runner.evolution.episode import END_NAMES, END_TIME
    from runner.measure import gait

    if traj is None:
        traj = frames(cfg, champ, evaluator)
    if ended is None:
        ended = int(evaluator.episode.ended[0])
    a = cfg.analysis
    out = gait.measure(
        traj,
        evaluator.model,
        dt=cfg.physics.dt,
        slope_deg=cfg.physics.ground_profile.slope_at(0.0),
        in_band_whole=ended == END_TIME,
    )
    out["ended"] = END_NAMES[ended]
    out["gait_class"] = gait.classify(
        out,
        walker_distance=a.walker_distance,
        walker_steps=a.walker_steps,
        lunge_distance=a.lunge_distance,
    )
    return out


CHAMPION_TABLE = "champion"


def champion_toml(cfg, champ: Champion, gait: dict | None = None, header: str = "") -> str:
    """A champion file: the resolved config of its run plus a ``[champion]`` table (its
    decoded network and, when given, the gait it was committed with)."""
    from runner.config.loader import _toml_value
    from runner.config.schema import dump_config

    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += [dump_config(cfg).rstrip(), "", f"[{CHAMPION_TABLE}]"]
    weight = champ.weight[0] if champ.weight.ndim == 3 else champ.weight
    values = {
        "key": champ.key,
        "strategy": champ.strategy,
        "replicate": champ.replicate,
        "seed": champ.seed,
        "fitness": float(champ.fitness),
        "weight": [[float(x) for x in row] for row in weight],
        "tau": [float(x) for x in np.ravel(champ.tau)],
        "bias0": [float(x) for x in np.ravel(champ.bias0)],
    }
    if champ.sensor_weight is not None:
        values["sensor_weight"] = [[float(x) for x in row] for row in champ.sensor_weight]
        values["coef_gain"] = float(champ.coef_gain)
    for k, v in values.items():
        lines.append(f"{k} = {_toml_value(v)}")
    if gait:
        lines += ["", f"[{CHAMPION_TABLE}.gait]"]
        for k, v in gait.items():
            if v is not None:
                lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def load_champion_file(path: str | Path, sets=()) -> tuple:
    """(config, Champion, committed gait or {}) of a champion file (``champion_toml``);
    ``ConfigError`` for a bad file, with its name and key."""
    from runner.config import loader as _config
    from runner.config.schema import Config, drop_retired
    from runner.config.toml_locate import Source

    path = Path(path)
    raw, text = _config.read_toml(path)
    table = raw.pop(CHAMPION_TABLE, None)
    if not isinstance(table, dict):
        raise _config.ConfigError([f"{path}: {CHAMPION_TABLE}: missing (not a champion file)"])
    try:
        champ = Champion(
            key=str(table["key"]),
            strategy=str(table["strategy"]),
            replicate=int(table["replicate"]),
            seed=int(table["seed"]),
            fitness=float(table["fitness"]),
            weight=np.asarray(table["weight"], dtype=np.float64),
            tau=np.asarray(table["tau"], dtype=np.float64),
            bias0=np.asarray(table["bias0"], dtype=np.float64),
            sensor_weight=(
                np.asarray(table["sensor_weight"], dtype=np.float64)
                if "sensor_weight" in table
                else None
            ),
            coef_gain=float(table.get("coef_gain", 0.0)),
        )
    except KeyError as e:
        raise _config.ConfigError([f"{path}: {CHAMPION_TABLE}.{e.args[0]}: missing"]) from None
    except (TypeError, ValueError) as e:
        raise _config.ConfigError([f"{path}: {CHAMPION_TABLE}: {e}"]) from None
    raw, overridden, errors = _config.apply_overrides(raw, list(sets))
    drop_retired(raw)
    cfg = _config.build(Config, raw, Source(str(path), text, overridden))
    if errors:
        raise _config.ConfigError(errors)
    n = cfg.ctrnn.n_neurons
    if champ.weight.shape != (n, n) or champ.tau.shape != (n,) or champ.bias0.shape != (n,):
        raise _config.ConfigError(
            [f"{path}: {CHAMPION_TABLE}: weight, tau and bias0 must fit ctrnn.n_neurons = {n}"]
        )
    if champ.sensor_weight is not None and champ.sensor_weight.shape != (n, MAX_SENSORS):
        raise _config.ConfigError(
            [f"{path}: {CHAMPION_TABLE}.sensor_weight: must be {n} x {MAX_SENSORS} (neurons x "
             "runner.config.schema_sensors.SENSORS)"]
        )  # fmt: skip
    return cfg, champ, dict(table.get("gait", {}))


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
    mass_scale: float | None = None,
    slope_deg: float | None = None,
    seconds: float | None = None,
    out: str | Path | None = None,
    record_frames: bool = True,
) -> dict:
    """Re-simulate a champion of a run directory (``select``) or of a champion file
    (``source`` a ``.toml``); write its ``.rrd``, trajectory ``.npz`` and ``gait.json``
    (``_outputs``). Returns what was done (fitness replayed and recorded, the gait)."""
    from runner.rundir import RunDir
    from runner.see import recording, trajectory

    source = Path(source)
    is_file = source.is_file()
    sets = replay_overrides(mass_scale, slope_deg, seconds)
    if is_file:
        cfg, champ, _ = load_champion_file(source, sets)
    else:
        champ = select(source, strategy, run, rank)
        cfg = replay_config(source, mass_scale, slope_deg, seconds)
    changed = bool(sets)
    evaluator = make_evaluator(cfg)
    fitness, result = evaluate(cfg, champ, evaluator)
    info = {
        "champion": champ.key,
        "seed": champ.seed,
        "fitness_recorded": champ.fitness,
        "fitness_replayed": fitness,
        "bit_identical": bool(fitness == champ.fitness),
        "changed": changed,
        "steps": int(result["steps"][0]),
        "mass_scale": cfg.physics.mass_scale,
        "slope_deg": cfg.physics.slope_deg,
        "episode_s": cfg.fitness.episode,
        "biped": cfg.physics.biped,
        "coef": coef_label(cfg.ctrnn.coef),
    }
    if not record_frames:
        return info
    traj = frames(cfg, champ, evaluator)
    gait = gait_of(cfg, champ, evaluator, int(result["ended"][0]), traj)
    name = champ.key + _suffix(mass_scale, slope_deg, seconds)
    rrd, gait_path = _outputs(source, name, out, is_file)
    same = "" if changed else f", bit-identical: {fitness == champ.fitness}"
    text = (
        f"# {champ.key}\n\nfitness {fitness:.4f} m (recorded during evolution: "
        f"{champ.fitness:.4f} m){same}; gait: {gait['gait_class']}, "
        f"{gait['steps_left']} + {gait['steps_right']} steps"
        f"\n\nbiped {cfg.physics.biped}, mass x{cfg.physics.mass_scale:g}, slope "
        f"{cfg.physics.slope_deg:g} deg, {cfg.fitness.episode:g} s, "
        f"coef {coef_label(cfg.ctrnn.coef)}\n"
    )
    recording.write_replay(rrd, evaluator.model, traj, cfg.physics.ground_profile, name, info=text)
    trajectory.save(RunDir(rrd.parent), f"{rrd.stem}.npz", evaluator.model, traj, **info)
    RunDir(gait_path.parent).write_json(gait_path.name, {"champion": champ.key, **gait})
    info.update(
        rrd=str(rrd), npz=str(rrd.with_suffix(".npz")), gait_json=str(gait_path),
        frames=traj.n_steps, gait=gait,
    )  # fmt: skip
    return info


def _suffix(mass_scale, slope_deg, seconds) -> str:
    parts = []
    if mass_scale is not None:
        parts.append(f"mass{mass_scale:g}")
    if slope_deg is not None:
        parts.append(f"slope{slope_deg:g}")
    if seconds is not None:
        parts.append(f"{seconds:g}s")
    return "".join(f"-{p}" for p in parts)
