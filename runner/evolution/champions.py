"""Saved champions: selected from a run directory or read from a champion file, and scored
again exactly as the evolution scored them.

A champion (``champions.npz``, written by ``runner.evolution.evolve``) is decoded and
evaluated by ``runner.evolution.evaluator.Evaluator`` (the fused episode kernel) and scored
by ``runner.evolution.evolve.score``, under its run's ``config.toml``: with no parameter
changed, the fitness equals the recorded one bit for bit. A champion file
(``champion_toml``) is that config plus a ``[champion]`` table holding the decoded network;
``experiments/champions/`` holds the committed ones.

The evolution (the champions' gaits, ``runner.evolution.runs``), the experiments, the
Dask workers, ``cpg robustness`` and ``cpg replay`` (``runner.see.replay``) all evaluate
champions through this module, with one evaluator per body structure and capacity kept
for the process (``make_evaluator``).
"""

import dataclasses
from pathlib import Path

import numpy as np

from runner import saved
from runner.config import loader as _config
from runner.config import seeds
from runner.config.schema import CHAMPION_TABLE, dump_config, load_config
from runner.config.schema_sensors import MAX_SENSORS
from runner.evolution import genome
from runner.evolution.evaluator import Evaluator
from runner.evolution.evolve import score


class ChampionError(Exception):
    """A champion that cannot be selected (one line)."""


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
    body: tuple[tuple[str, float], ...] = ()  # its evolved [physics] dimensions ([morphology])


def _champion(key: str, arrays: dict, generation: int | None = None) -> Champion:
    """The run's final champion, or (``generation``) the best of that generation."""
    strategy, _, replicate = key.rpartition("_")
    f = np.asarray(arrays["generation_fitness"], dtype=np.float64)
    chosen = arrays.get("final_generation")  # which generation's best is the champion
    what = "final"
    if generation is not None:
        if not 0 <= generation < len(f) or np.isnan(f[generation]):
            raise ChampionError(f"--generation {generation}: run {key} has generations 0 to "
                                f"{int(np.sum(~np.isnan(f))) - 1}")  # fmt: skip
        rows = {k.replace("generation_", "final_", 1): v[generation : generation + 1]
                for k, v in arrays.items() if k.startswith("generation_")}  # fmt: skip
        arrays = {**arrays, **rows}
        chosen, what = generation, "generation"
    sensor_weight = arrays.get("final_sensor_weight")
    body = ()
    if "final_body" in arrays:
        values = np.asarray(arrays["final_body"], dtype=np.float64)[0]
        body = tuple(zip(map(str, arrays["body_keys"]), map(float, values), strict=True))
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
        body=body,
    )


def body_config(cfg, champ: Champion):
    """``cfg`` with the champion's body: its evolved dimensions in ``[physics]`` and
    ``morphology.mode = "fixed"`` (its replays, recordings and champion file show the body
    it evolved); ``cfg`` itself for a champion of a fixed body."""
    if not champ.body:
        return cfg
    return dataclasses.replace(
        cfg,
        physics=dataclasses.replace(cfg.physics, **dict(champ.body)),
        morphology=dataclasses.replace(cfg.morphology, mode="fixed"),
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
        raise ChampionError(f"{run_dir}: champions.npz holds no champion")
    strategies = sorted({c.strategy for c in champs})
    if strategy is None:
        strategy = max(champs, key=lambda c: c.fitness).strategy
    pool = [c for c in champs if c.strategy == strategy]
    if not pool:
        raise ChampionError(
            f"no champions of strategy {strategy!r}; saved: {', '.join(strategies)}"
        )
    if run is not None:
        hit = [c for c in pool if c.replicate == run]
        if not hit:
            have = ", ".join(str(c.replicate) for c in pool)
            raise ChampionError(f"no run {run} of strategy {strategy!r}; saved runs: {have}")
        return hit[0]
    order = sorted(pool, key=lambda c: (-c.fitness, c.replicate))
    if not 0 <= rank < len(order):
        raise ChampionError(f"--rank {rank}: strategy {strategy!r} has {len(order)} runs")
    return order[rank]


def run_config(run_dir: str | Path, sets=()):
    """A run directory's config with ``--set`` overrides ``sets`` (``ConfigError`` if bad;
    ``saved.MissingData`` without a ``config.toml``)."""
    path = Path(run_dir) / "config.toml"
    if not path.is_file():
        raise saved.MissingData(f"{path}: missing")
    return load_config(path, list(sets))


def episode_args(cfg, champ: Champion, evaluator) -> tuple:
    """The champion as ``Evaluator.evaluate`` / ``start`` arguments, ``evaluator`` set to
    ``cfg`` (its rule, coef schedule and bias clip)."""
    evaluator.configure(cfg)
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
    capacity = cfg.evolution.batch_bipeds
    evaluator = next((e for e in _EVALUATORS.get(capacity, []) if e.accepts(cfg)), None)
    if evaluator is None:
        evaluator = Evaluator(cfg, capacity)
        _EVALUATORS.setdefault(capacity, []).append(evaluator)
    evaluator.configure(cfg)
    return evaluator


def evaluate(cfg, champ: Champion, evaluator=None) -> tuple[float, dict]:
    """(fitness, the evaluator's result) of one champion, as the evolution scores it."""
    evaluator = evaluator or make_evaluator(cfg)
    result = evaluator.evaluate(*episode_args(cfg, champ, evaluator))
    fitness, _ = score(result, cfg)
    return float(fitness[0]), result


def champion_toml(cfg, champ: Champion, gait: dict | None = None, header: str = "") -> str:
    """A champion file: the resolved config of its run (with its body, ``body_config``)
    plus a ``[champion]`` table (its decoded network and, when given, the gait it was
    committed with)."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += [dump_config(body_config(cfg, champ)).rstrip(), "", f"[{CHAMPION_TABLE}]"]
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
        lines.append(f"{k} = {_config.toml_value(v)}")
    if gait:
        lines += ["", f"[{CHAMPION_TABLE}.gait]"]
        for k, v in gait.items():
            if v is not None:
                lines.append(f"{k} = {_config.toml_value(v)}")
    return "\n".join(lines) + "\n"


def load_champion_file(path: str | Path, sets=()) -> tuple:
    """(config, Champion, committed gait or {}) of a champion file (``champion_toml``), its
    config loaded as any experiment file is (``load_config``, with the ``--set``
    overrides ``sets``); ``ConfigError`` for a bad file, with its name and key."""
    path = Path(path)
    raw, _ = _config.read_toml(path)
    table = raw.get(CHAMPION_TABLE)
    champ = Champion(**seeds.network_of(path, table))
    cfg = load_config(path, list(sets), champion=True)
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
