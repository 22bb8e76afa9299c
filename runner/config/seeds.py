"""The networks of champion files, read without Taichi: a champion file's ``[champion]``
table (``network_of``), and the seed champions of an evolution (``evolution.seed_champions``,
``seeds``) checked against the run's gene ranges (``seed_errors``).

A seed is incremental evolution (Harvey 1993; Gomez & Miikkulainen 1997): a run's
generation 0 starts from evolved networks instead of uniform random genes. A seed's
network is encoded into the run's genes by the inverse of their linear decoding
(``runner.evolution.genome.encode``, ``Sensors.encode``, ``Morphology.encode``), so every
value that becomes a gene must lie in the run's range for it: a weight within
``ctrnn.weight_range``, a time constant within ``ctrnn.tau_range``, a sensor weight within
``sensors.weight_range`` and on a wired (neuron, sensor) pair, an evolved body dimension
within its ``[morphology]`` range. What is not a gene is the run's own: the adaptive
strategy's initial biases (drawn from the run's seed, not genes; Sect. 7.1), a fixed coef
gain, a fixed body.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from runner.config.loader import ConfigError, read_toml
from runner.config.schema_modulation import resolve_path
from runner.config.schema_sensors import MAX_SENSORS, SENSORS

CHAMPION_TABLE = "champion"  # a champion file's table of the network (runner.evolution.champions)
_TOLERANCE = 1e-9  # relative: a champion decoded from a gene of +-1 encodes back to +-1


def network_of(path: Path, table) -> dict:
    """The ``[champion]`` table of the file ``path`` as plain values and float64 arrays
    (``runner.evolution.champions.Champion``'s fields); ``ConfigError`` naming the file and
    the key when it is missing or malformed."""
    if not isinstance(table, dict):
        raise ConfigError([f"{path}: {CHAMPION_TABLE}: missing (not a champion file)"])
    try:
        return {
            "key": str(table["key"]),
            "strategy": str(table["strategy"]),
            "replicate": int(table["replicate"]),
            "seed": int(table["seed"]),
            "fitness": float(table["fitness"]),
            "weight": np.asarray(table["weight"], dtype=np.float64),
            "tau": np.asarray(table["tau"], dtype=np.float64),
            "bias0": np.asarray(table["bias0"], dtype=np.float64),
            "sensor_weight": (
                np.asarray(table["sensor_weight"], dtype=np.float64)
                if "sensor_weight" in table
                else None
            ),
            "coef_gain": float(table.get("coef_gain", 0.0)),
        }
    except KeyError as e:
        raise ConfigError([f"{path}: {CHAMPION_TABLE}.{e.args[0]}: missing"]) from None
    except (TypeError, ValueError) as e:
        raise ConfigError([f"{path}: {CHAMPION_TABLE}: {e}"]) from None


def _read(path: Path) -> dict:
    """One seed file's network (``network_of``) with its ``[physics]`` table as ``physics``."""
    raw, _ = read_toml(path)
    return {**network_of(path, raw.get(CHAMPION_TABLE)), "physics": dict(raw.get("physics", {}))}


def seeds(cfg) -> list[dict]:
    """The seed champions' networks (``_read``), in ``evolution.seed_champions`` order."""
    return [_read(resolve_path(name)) for name in cfg.evolution.seed_champions]


def body_of(cfg, net: dict) -> list:
    """A seed's values of the evolved body dimensions (``morphology.genes``): its file's
    ``[physics]``, else the run's own."""
    return [net["physics"].get(k, getattr(cfg.physics, k)) for k in cfg.morphology.genes]


def _outside(values: np.ndarray, lo: float, hi: float) -> float | None:
    """The first of ``values`` outside [lo, hi] (beyond rounding), else None."""
    slack = _TOLERANCE * max(abs(lo), abs(hi), 1.0)
    bad = np.asarray(values)[(values < lo - slack) | (values > hi + slack)]
    return float(bad.flat[0]) if bad.size else None


def _network_errors(cfg, net: dict) -> list[str]:
    """What keeps one seed's network from being genes of ``cfg``'s runs."""
    c, n, out = cfg.ctrnn, cfg.ctrnn.n_neurons, []
    if net["weight"].shape != (n, n) or net["tau"].shape != (n,) or net["bias0"].shape != (n,):
        return [f"{CHAMPION_TABLE}: weight, tau and bias0 must fit ctrnn.n_neurons = {n}"]
    ranges = [("weight", -c.weight_range, c.weight_range, "ctrnn.weight_range"),
              ("tau", c.tau_range[0], c.tau_range[1], "ctrnn.tau_range")]  # fmt: skip
    if "random" in cfg.evolution.strategies:  # the one strategy whose biases are genes
        ranges.append(("bias0", -c.bias_range, c.bias_range, "ctrnn.bias_range"))
    for key, lo, hi, name in ranges:
        bad = _outside(net[key], lo, hi)
        if bad is not None:
            out.append(f"{CHAMPION_TABLE}.{key}: {bad:g} is outside {name} [{lo:g}, {hi:g}]")
    s = cfg.sensors
    weight = net["sensor_weight"]
    if weight is not None and weight.shape != (n, MAX_SENSORS):
        return out + [f"{CHAMPION_TABLE}.sensor_weight: must be {n} x {MAX_SENSORS}"]
    if weight is not None:
        wired = np.zeros((n, MAX_SENSORS), dtype=bool)
        for i, k in s.wiring(n):
            wired[i, k] = True
        loose = np.argwhere((weight != 0.0) & ~wired)
        if len(loose):
            i, k = loose[0]
            out.append(
                f"{CHAMPION_TABLE}.sensor_weight: neuron {i} reads {SENSORS[k]!r}, which "
                "sensors.inputs does not wire to it"
            )
        bad = _outside(weight[wired], -s.weight_range, s.weight_range)
        if bad is not None:
            out.append(f"{CHAMPION_TABLE}.sensor_weight: {bad:g} is outside sensors.weight_range")
    if s.evolve_coef_gain:
        bad = _outside(np.array([net["coef_gain"]]), -s.coef_gain_range, s.coef_gain_range)
        if bad is not None:
            out.append(f"{CHAMPION_TABLE}.coef_gain: {bad:g} is outside sensors.coef_gain_range")
    for key, value in zip(cfg.morphology.genes, body_of(cfg, net), strict=True):
        lo, hi = getattr(cfg.morphology, key)
        if not isinstance(value, int | float) or _outside(np.array([value]), lo, hi) is not None:
            out.append(f"physics.{key}: {value!r} is outside morphology.{key} [{lo:g}, {hi:g}]")
    return out


def seed_errors(cfg) -> list[tuple[str, str]]:
    """(key within ``[evolution]``, message) for every seed champion that cannot start
    ``cfg``'s runs: a missing or malformed file, more seeds than the population, a value
    outside its gene's range (the message names the champion file and its key)."""
    names = cfg.evolution.seed_champions
    errors = []
    if len(names) > cfg.evolution.population:
        errors.append(("seed_champions", f"{len(names)} seeds exceed the population"))
    for i, name in enumerate(names):
        where = f"seed_champions[{i}]"
        path = resolve_path(name)
        if not path.is_file():
            errors.append((where, f"no such file {name!r}"))
            continue
        try:
            net = _read(path)
        except ConfigError as e:
            errors += [(where, line) for line in e.messages]
            continue
        errors += [(where, f"{path}: {m}") for m in _network_errors(cfg, net)]
    return errors
