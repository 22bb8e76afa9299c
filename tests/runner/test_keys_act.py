"""Every documented key acts or is refused (#13).

For each experiment kind, each key of each table that kind reads (``TABLES``, and
``[experiment]``) is changed, one at a time, in a small run of that kind through ``cpg
run``. The change must change the run's results (``results.json``, every CSV table, the
arrays of every ``.npz``), or the loader must refuse it (exit status 2, naming the key), or
warn that it has no effect on this kind (``runner.experiments.IGNORED``).
A few keys, by design, change how or where a run is computed and never what: they are
listed in ``NO_RESULT`` with the test that proves each of them.

The matrix is long (minutes per kind: a run per key), so it is marked slow::

    pytest -m slow tests/runner/test_keys_act.py

The default suite checks that the matrix covers every key of the schema, so that a new
key cannot be added without a row here.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import json
import typing
from pathlib import Path

import numpy as np
import pytest

from runner import cli
from runner.config.loader import tomllib
from runner.config.schema import Config
from runner.experiments import TABLES
from tests.runner.toy import KERNEL_TABLES

EVOLUTION_TOY = (
    """
[ctrnn]
n_neurons = 2
[evolution]
strategies = ["adaptive", "center_crossing"]
runs = 1
population = 6
generations = 2
batch_bipeds = 48
mutation_probability = 0.5
"""
    + KERNEL_TABLES
)  # the toys' body and episode: their compiled kernel
NETWORK_TOY = """
[ctrnn]
n_neurons = 6
tau_range = [0.5, 5.0]
adaptation = "relax"
[fig1]
n_initial_states = 4
transient = 5.0
window = 10.0
search_seeds = 8
search_starts = 2
min_attractors = 1
[fig2]
variances = [0.0, 0.1]
runs_per_variance = 2
transient = 200.0
window = 100.0
[census]
n_networks = 16
n_initial_states = 2
transient = 5.0
window = 10.0
settings = [{ n_neurons = 3, tau_range = [0.5, 5.0] }]
"""
CHAMPIONS = Path(__file__).resolve().parents[2] / "experiments" / "champions"
MODULATION_TOY = f"""
[modulation]
champions = ["{CHAMPIONS / "fig6_flat_walker.toml"}"]
constants = [0.3, 0.35]
episode = 2.0
transient = 0.5
strip = "up"
[[modulation.schedules]]
name = "up"
coef = {{times = [0.0, 1.0], values = [0.3, 0.35]}}
"""
BASES = {
    "fig1_initial_conditions": NETWORK_TOY,
    "fig2_noise": NETWORK_TOY,
    "oscillation_census": NETWORK_TOY,
    "table2_strategies": EVOLUTION_TOY,
    "paper_evolution": EVOLUTION_TOY,
    "walkers_screen": EVOLUTION_TOY,
    "feedback": EVOLUTION_TOY
    + '[sensors]\ninputs = ["pitch"]\n[feedback]\ncontrollers = ["open_loop", "sensory"]\n'
    'tests = ["flat"]\n',
    "modulation": MODULATION_TOY,
}
SLOW_KINDS = tuple(BASES)

# The changed value of keys whose default cannot be changed by rule (lists, tables, and
# keys whose rule-made change is not valid in the toy), as a --set value.
CHANGES = {
    "experiment.sweep_zip": '[["ctrnn.coef", "ctrnn.dt"]]',
    "experiment.profile": "walkable",
    "experiment.kind": None,  # the kind is the row itself
    "fig2.variances": "[0.0, 0.05]",
    "census.settings": "[{ n_neurons = 3, tau_range = [0.5, 2.0] }]",
    "ctrnn.tau_range": "[1.0, 3.0]",
    "evolution.strategies": '["adaptive"]',
    "physics.biped": "chain3",
    "sensors.inputs": '["pitch", "pitch_rate"]',
    "sensors.neurons": "[0]",
    "sensors.scales": "[2.0]",
    "feedback.controllers": '["open_loop", "surface"]',
    "feedback.tests": '["flat", "slope"]',
    "feedback.train": '"transition"',
    "modulation.champions": f'["{CHAMPIONS / "fig7_slope_walker.toml"}"]',
    "modulation.constants": "[0.3, 0.4]",
    "modulation.settle_tolerance": "0.01",
    "modulation.schedules": '[{name = "up", coef = {times = [0.0, 1.0], values = [0.3, 0.4]}}]',
    "fitness.target_speed": "0.5",
    "fitness.height_lo": "0.7",
    "fig2.period_tolerance": "0.001",
    "perturbation.push_window": "[0.0, 0.2]",
}

# Keys that never change what a run computes, by design, and the test that proves it.
NO_RESULT = {
    "experiment.name": "the run directory's name (test_cli)",
    "experiment.threads": "results never depend on the thread count (test_evolution, "
    "test_ctrnn_threads)",
    "experiment.resolved": "how a written config loads (test_config)",
    "evolution.batch_bipeds": "networks per kernel launch; the episode is batch invariant "
    "(test_evolution::test_episode_is_batch_invariant_bit_for_bit)",
    "execution.scheduler": "where the GA runs are computed; byte-identical (test_cluster)",
    "execution.dashboard": "the Dask dashboard (test_cluster)",
    "execution.connect_timeout": "how long to wait for a scheduler (test_cluster)",
    "analysis.replay_frames": "the replay recording's frames (test_recording)",
    "analysis.snapshots": "the filmstrip figure (test_figures)",
}


# Keys that act on a kind only through a search whose first candidate the toy accepts.
NO_RESULT_IN = {
    "fig2_noise": {
        "fig1.search_seeds": "how many candidates the Fig. 1 network search may try; it "
        "stops at the first that qualifies (acts in the fig1_initial_conditions row)",
        "fig1.min_attractors": "the Fig. 1 search's criterion (acts in the "
        "fig1_initial_conditions row); the toy's first candidate meets either count",
        "fig1.search_starts": "initial states per candidate of the Fig. 1 search (acts in "
        "the fig1_initial_conditions row); the toy's search keeps its candidate",
    },
}


def _fields(cls) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if f.init]


def _table_class(name: str):
    return typing.get_type_hints(Config)[name]


def documented_keys(kind: str) -> list[str]:
    """Every key of ``[experiment]`` and of the tables ``kind`` reads."""
    keys = []
    for table in ("experiment", *TABLES[kind]):
        keys += [f"{table}.{f.name}" for f in _fields(_table_class(table))]
    return keys


def _field(table: str, key: str) -> dataclasses.Field:
    return next(f for f in _fields(_table_class(table)) if f.name == key)


def _default(table: str, key: str):
    f = _field(table, key)
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None if f.default is dataclasses.MISSING else f.default


def _changed(table: str, key: str, value) -> str | None:
    """A --set value that differs from ``value`` within the key's bounds, by rule."""
    m = _field(table, key).metadata.get("cfg")
    if isinstance(value, bool):
        return "false" if value else "true"
    choices = m.valid_choices() if m is not None else None
    tp = typing.get_type_hints(_table_class(table))[key]
    if typing.get_origin(tp) is typing.Literal:
        choices = typing.get_args(tp)
    if choices:
        other = [c for c in choices if c != value]
        return json.dumps(other[0]) if other else None
    if isinstance(value, int | float):
        hi = m.le if m and m.le is not None else (m.lt if m else None)
        new = value * 1.5 + (1 if isinstance(value, int) else 0.1)
        if isinstance(value, int):
            new = int(new)
        if hi is not None and new >= hi:
            new = (value + hi) / 2 if isinstance(value, float) else value - 1
        return json.dumps(new)
    if isinstance(value, str):
        return json.dumps(value + "x")
    return None


def change_for(key: str, base_raw: dict) -> str | None:
    if key in CHANGES:
        return CHANGES[key]
    table, name = key.split(".")
    value = base_raw.get(table, {}).get(name, _default(table, name))
    return _changed(table, name, value)


def _fingerprint(out: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(out.rglob("*")):
        rel = path.relative_to(out).as_posix()
        if path.name == "results.json" or path.suffix == ".csv":
            h.update(rel.encode() + path.read_bytes())
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                for name in sorted(data.files):
                    h.update(f"{rel}:{name}".encode() + np.ascontiguousarray(data[name]).tobytes())
    return h.hexdigest()


def _run(tmp: Path, kind: str, sets: list[str], name: str) -> tuple[int, str, str]:
    path = tmp / f"{kind}.toml"
    if not path.exists():
        path.write_text(f'[experiment]\nkind = "{kind}"\nseed = 5\n' + BASES[kind])
    out = tmp / name
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(["run", str(path), "--out", str(out), "-q", *sets])
    return status, (_fingerprint(out) if status == 0 else ""), err.getvalue()


def test_the_matrix_covers_every_documented_key():
    """Each key of each kind has a change (by rule or in CHANGES) or a NO_RESULT reason,
    and the two lists name only keys that exist."""
    every = set()
    for kind in SLOW_KINDS:
        raw = tomllib.loads(BASES[kind])
        for key in documented_keys(kind):
            every.add(key)
            if key in NO_RESULT or CHANGES.get(key, "") is None:
                continue
            assert change_for(key, raw) is not None, f"{kind}: {key} has no change"
    assert set(SLOW_KINDS) == set(TABLES)
    assert set(NO_RESULT) <= every and set(CHANGES) <= every
    for kind, keys in NO_RESULT_IN.items():
        assert set(keys) <= set(documented_keys(kind)), kind


@pytest.mark.slow
@pytest.mark.parametrize("kind", SLOW_KINDS)
def test_each_key_changes_the_results_or_is_refused(kind, tmp_path):
    status, base, err = _run(tmp_path, kind, [], "base")
    assert status == 0, err
    again = _run(tmp_path, kind, [], "again")[1]
    assert again == base, "the toy run is not deterministic"
    raw = tomllib.loads(BASES[kind])
    idle = []
    for i, key in enumerate(documented_keys(kind)):
        value = change_for(key, raw)
        if key in NO_RESULT or key in NO_RESULT_IN.get(kind, {}) or value is None:
            continue
        status, got, err = _run(tmp_path, kind, ["--set", f"{key}={value}"], f"k{i}")
        if status == 2 and key in err:
            continue  # refused, naming the key
        if status == 0 and f"warning: {key} has no effect" in err:
            continue  # accepted with a warning that it does nothing here
        if status != 0 or got == base:
            why = f" (exit {status}: {err.strip()[-200:]})" if status else ""
            idle.append(f"{key}={value}{why}")
    assert not idle, f"{kind}: keys that changed nothing: {idle}"
