"""Every documented key acts, is refused, or warns that it has no effect (#13, #24).

For each experiment kind, each key of each table that kind reads (``TABLES``, and
``[experiment]``) is changed, one at a time, in a small run of that kind through ``cpg
run``. The change must change the run's results, or the loader must refuse it (exit status
2, naming the key), or it must warn that the key has no effect (the ``no_effect``
declarations of the schema, ``runner.config.no_effect``) and then leave the results as they
were. A few keys, by design, change how or where a run is computed and never what: they
are listed in ``NO_RESULT`` with the test that proves each of them.

The results are what a run computed, never what it was told (``same_results``): every
array of every ``.npz`` but the config text a checkpoint keeps (a trajectory's unused
contact rows blanked), every entry of ``results.json`` and every column of the CSV tables,
but the echoes of the config: an entry or a column under a key's name that holds a value
that key has in the run's config, in both runs compared, and the ``protocol`` record of
the paper kinds.

The evolution kinds run the simple biped (6 joints, feet on the ground), so that contact,
friction, the sole and the coupling act; each of the four kinds runs under other settings
(``EVOLUTION_BASES``: servo, spring and velocity coupling, gene and vector mutation, one
trial or several, a push), so that a key inert under one kind's settings acts under
another's.

The whole matrix is long (minutes per kind: a run per key), so it is marked slow::

    pytest -m slow tests/runner/test_keys_act.py

The default suite runs a handful of keys of one kind (``QUICK``) and checks that the matrix
covers every key of the schema, so that a new key cannot be added without a row here.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import json
import typing
from pathlib import Path

import numpy as np
import pytest

from runner import cli
from runner.config.loader import toml_value, tomllib
from runner.config.schema import Config
from runner.experiments import TABLES

# The simple biped at toy sizes: 0.5-s episodes (contacts from the first step), 2
# generations of 6. Its kernel is the committed champions' (default capacity and
# contacts: tests/runner/test_champions.py shares it).
EVOLUTION_BODY = """
[ctrnn]
n_neurons = 6
[evolution]
strategies = ["adaptive", "center_crossing"]
runs = 1
population = 6
generations = 2
mutation_probability = 0.5
[fitness]
episode = 0.5
warmup_steps = 10
"""
ROBUSTNESS = "[robustness]\ntrials = 2\nrobust_walkers = 1\n"  # 2 held-out replays
# Each evolution kind's own settings on top: where a key is inert under one (it warns),
# another makes it act.
EVOLUTION_BASES = {
    "table2_strategies": ROBUSTNESS,  # servo coupling, gene mutation, flat plane, one trial
    "paper_evolution": ROBUSTNESS
    + """
[coupling]
mapping = "spring"
[evolution]
mutation = "vector"
[physics]
slope_deg = 3.0
[fitness]
trials = 2
aggregate = "quantile"
[perturbation]
push_impulse = 2.0
push_window = [0.1, 0.4]
""",
    "walkers_screen": """
[ctrnn]
noise_variance = 0.0001
[coupling]
mapping = "velocity"
[fitness]
trials = 2
[robustness]
trials = 2
robust_walkers = 1
noise_variance = 0.01
champion = "validated"
validation_trials = 2
""",  # node noise in training: the trials and the validation draws differ
    "feedback": """
[sensors]
inputs = ["pitch"]
[feedback]
controllers = ["open_loop", "sensory"]
tests = ["flat", "slope"]
[physics]
slope_deg = 2.0
""",  # trained on the file's ground (a 2-degree plane): feedback.train = transition differs
}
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
episode = 4.0
transient = 0.5
strip = "up"
[[modulation.schedules]]
name = "up"
coef = {{times = [0.0, 1.0], values = [0.3, 0.3]}}
"""  # the champion's own coef throughout: it walks the 4 s, its steps after the knot settle


def _merged(*texts: str) -> dict:
    """The TOML texts as one raw config, a later text's keys over an earlier's."""
    out: dict = {}
    for text in texts:
        for table, keys in tomllib.loads(text).items():
            out.setdefault(table, {}).update(keys)
    return out


BASES = {
    "fig1_initial_conditions": _merged(NETWORK_TOY),
    "fig2_noise": _merged(NETWORK_TOY),
    "oscillation_census": _merged(NETWORK_TOY),
    **{kind: _merged(EVOLUTION_BODY, extra) for kind, extra in EVOLUTION_BASES.items()},
    "modulation": _merged(MODULATION_TOY),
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
    "physics.biped": "complete",  # 9 joints: refused, naming it, for 6 neurons
    "sensors.inputs": '["pitch", "pitch_rate"]',
    "sensors.neurons": "[0]",
    "sensors.scales": "[2.0]",
    "feedback.controllers": '["open_loop", "surface"]',
    "feedback.tests": '["flat", "mass2"]',
    "feedback.train": '"transition"',
    "modulation.champions": f'["{CHAMPIONS / "fig7_slope_walker.toml"}"]',
    "modulation.constants": "[0.3, 0.4]",
    "evolution.seed_champions": f'["{CHAMPIONS / "fig6_flat_walker.toml"}"]',
    "modulation.settle_tolerance": "0.01",
    "modulation.schedules": '[{name = "up", coef = {times = [0.0, 1.0], values = [0.3, 0.4]}}]',
    "fitness.target_speed": "0.5",
    "fitness.height_lo": "0.7",
    "fig2.period_tolerance": "0.001",
    "perturbation.push_window": "[0.0, 0.2]",
    "robustness.trials": "0",  # not measured (more replays may end as the first did)
    "census.activity_threshold": "1000.0",  # no neuron active: no network oscillates
    "physics.friction": "0.3",  # the default, 1e6, is as good as infinite already
    "physics.max_contacts": "2",  # a capacity: it acts when the contacts overflow it
    "analysis.lunge_distance": "0.05",  # a toy champion that fell is a lunger then
    "fitness.noise_generations": "[0, 1]",  # refused without noise_variances
    "fitness.noise_variances": "[0.01]",  # refused without noise_generations
    "morphology.evolve": '["thigh_length"]',  # warns under mode = "fixed"
    "morphology.foot_segment_length": "[0.01, 0.1]",
    "morphology.foot_arc_deg": "[3.0, 9.0]",
    "morphology.thigh_length": "[0.4, 0.6]",
    "morphology.shank_length": "[0.4, 0.6]",
    "morphology.leg_radius": "[0.04, 0.06]",
    "morphology.leg_spacing": "[0.15, 0.3]",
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
    "feedback.replay": "the best champions' recordings, replays/*.rrd (test_sensors::"
    "test_feedback_experiment_writes_its_tables_and_replays)",
}


# Keys that class walkers: no toy champion takes a step in a 0.5-s episode, so none is near
# the criteria. runner.measure.gait.classify reads them (test_gait: a walk short of
# walker_distance is a shuffler).
_NO_WALKER = {
    "analysis.walker_distance": "the walker criterion's distance; no toy champion steps",
    "analysis.walker_steps": "the walker criterion's steps; no toy champion steps",
    "robustness.robust_walkers": "robust walkers among the replays; no toy replay walks",
}
# Keys that act on a kind only through a search whose first candidate the toy accepts, only
# on walkers, or only on what reads the run afterwards.
NO_RESULT_IN = {
    "table2_strategies": _NO_WALKER,
    "walkers_screen": {
        **_NO_WALKER,
        "ctrnn.clip_bias": "acts in the table2_strategies, paper_evolution and feedback rows; "
        "under this row's velocity coupling the bipeds leave the height band before an adapted "
        "bias leaves +-ctrnn.bias_range",
    },
    "paper_evolution": {
        **_NO_WALKER,
        "analysis.claim": "the claim cpg report tests the run against, read from its "
        "results.json (test_paper_experiments); the run computes the same",
    },
    "feedback": {k: v for k, v in _NO_WALKER.items() if not k.startswith("robustness.")},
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


# Records of the config in results.json under names that are not its keys' (the paper
# kinds' protocol: runs, population, episode_s, ...).
ECHOES = ("protocol",)
# The config text a checkpoint keeps (to check a resume against): an echo too.
CONFIG_ARRAYS = ("config",)


def _config_values(out: Path) -> dict[str, list]:
    """Each key name of the run's resolved configs (its own and its points', tables in
    tables and arrays of tables too) -> the values it has there."""
    values: dict[str, list] = {}

    def walk(table: dict) -> None:
        for name, value in table.items():
            if isinstance(value, dict):
                walk(value)
            elif isinstance(value, list) and value and isinstance(value[0], dict):
                for item in value:
                    walk(item)
            values.setdefault(name, []).append(value)

    for path in out.rglob("config.toml"):
        walk(tomllib.loads(path.read_text()))
    return values


def _same(cell, value) -> bool:
    """Whether a value read back (JSON, or a CSV cell as text) is the config's ``value``."""
    if isinstance(cell, str) and isinstance(value, int | float) and not isinstance(value, bool):
        try:
            return float(cell) == value
        except ValueError:
            return False
    return cell == value


Results = dict[str, tuple[str, bool]]  # where -> (the value as text, whether a config echo)


def _json_items(x, where: str, config: dict[str, list], out: Results) -> None:
    """The entries of the JSON value ``x`` into ``out``: an entry under a config key's
    name that holds one of that name's values, or named in ``ECHOES``, is an echo."""
    items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, list) else ()
    for k, v in items:
        sub = f"{where}/{k}"
        echo = isinstance(k, str) and (k in ECHOES or any(_same(v, c) for c in config.get(k, ())))
        if echo or not isinstance(v, dict | list):
            out[sub] = (json.dumps(v, sort_keys=True), echo)
        else:
            _json_items(v, sub, config, out)


def _csv_items(text: str, where: str, config: dict[str, list], out: Results) -> None:
    """The columns of the CSV ``text`` into ``out``: a column named like a config key that
    holds one of its values in every row is an echo."""
    rows = list(csv.reader(io.StringIO(text)))
    for j, name in enumerate(rows[0] if rows else ()):
        column = [r[j] for r in rows[1:]]
        echo = any(all(_same(cell, c) for cell in column) for c in config.get(name, ()))
        out[f"{where}/{j}:{name}"] = (json.dumps(column), echo)


def _arrays(data) -> dict[str, np.ndarray]:
    """The arrays of an open ``.npz`` but the config text, the contact rows of a
    trajectory past its ``contact_count`` blanked (unused: ``BipedTrajectory``)."""
    arrays = {name: data[name] for name in data.files if name not in CONFIG_ARRAYS}
    if "contact_pos" in arrays and "contact_count" in arrays:
        pos = arrays["contact_pos"].copy()
        pos[np.arange(pos.shape[1]) >= arrays["contact_count"][:, None]] = 0.0
        arrays["contact_pos"] = pos
    return arrays


def _results(out: Path) -> Results:
    """What the run in ``out`` wrote: every entry of ``results.json``, every column of the
    CSV tables, every array of the ``.npz`` files (``_arrays``), each marked as an echo
    of the config or not."""
    config = _config_values(out)
    found: Results = {}
    for path in sorted(out.rglob("*")):
        rel = path.relative_to(out).as_posix()
        if path.name == "results.json":
            _json_items(json.loads(path.read_text()), rel, config, found)
        elif path.suffix == ".csv":
            _csv_items(path.read_text(), rel, config, found)
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                for name, array in _arrays(data).items():
                    digest = hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()
                    found[f"{rel}:{name}"] = (f"{array.dtype}{array.shape}{digest}", False)
    return found


def same_results(a: Results, b: Results) -> bool:
    """Whether two runs computed the same: the same entries, equal wherever one of them
    is not an echo of its config (an echo in both may differ: it records what the run
    was told)."""
    return a.keys() == b.keys() and all(a[k][0] == b[k][0] or (a[k][1] and b[k][1]) for k in a)


def _toml(raw: dict) -> str:
    return "".join(
        f"[{table}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in keys.items())
        for table, keys in raw.items()
    )


def _run(tmp: Path, kind: str, sets: list[str], name: str) -> tuple[int, Results, str]:
    """(exit status, results, stderr) of ``cpg run`` of ``kind``'s base with ``sets``, in
    ``tmp/name``."""
    path = tmp / f"{kind}.toml"
    if not path.exists():
        path.write_text(f'[experiment]\nkind = "{kind}"\nseed = 5\n' + _toml(BASES[kind]))
    out = tmp / name
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(["run", str(path), "--out", str(out), "-q", *sets])
    return status, (_results(out) if status == 0 else {}), err.getvalue()


def _verdict(key: str, value: str, base: Results, status: int, got: Results, err: str):
    """None when changing ``key`` to ``value`` passed (the results changed; or refused,
    naming the key; or a warning that it has no effect, the results unchanged), else why
    not."""
    if status == 2 and key in err:
        return None
    if status != 0:
        return f"{key}={value}: exit {status}: {err.strip()[-200:]}"
    same = same_results(base, got)
    if f"warning: {key} has no effect" in err:
        return None if same else f"{key}={value}: warned of no effect, changed the results"
    return f"{key}={value}: changed nothing" if same else None


def test_the_matrix_covers_every_documented_key():
    """Each key of each kind has a change (by rule or in CHANGES) or a NO_RESULT reason,
    and the two lists name only keys that exist."""
    every = set()
    for kind in SLOW_KINDS:
        raw = BASES[kind]
        for key in documented_keys(kind):
            every.add(key)
            if key in NO_RESULT or CHANGES.get(key, "") is None:
                continue
            assert change_for(key, raw) is not None, f"{kind}: {key} has no change"
    assert set(SLOW_KINDS) == set(TABLES)
    assert set(NO_RESULT) <= every and set(CHANGES) <= every
    for kind, keys in NO_RESULT_IN.items():
        assert set(keys) <= set(documented_keys(kind)), kind
    assert set(QUICK) <= set(documented_keys("table2_strategies"))


def _matrix(kind: str, tmp: Path, keys) -> list[str]:
    """What failed of changing each of ``keys`` in ``kind``'s base run (``_verdict``)."""
    status, base, err = _run(tmp, kind, [], "base")
    assert status == 0, err
    again = _run(tmp, kind, [], "again")[1]
    assert same_results(base, again), "the toy run is not deterministic"
    failed = []
    for i, key in enumerate(keys):
        value = change_for(key, BASES[kind])
        status, got, err = _run(tmp, kind, ["--set", f"{key}={value}"], f"k{i}")
        failed += [v for v in [_verdict(key, value, base, status, got, err)] if v]
    return failed


# The default suite's form of the matrix: keys that act only through contact (friction,
# the sole), through the coupling, through the GA, and keys that warn (their results
# unchanged), in the table2_strategies base (servo coupling, gene mutation, a plane).
QUICK = (
    "physics.friction",
    "physics.foot_segment_length",
    "coupling.gain",
    "coupling.stiffness",
    "evolution.mutation_probability",
    "physics.transition_x",
    "census.n_networks",
)


def test_representative_keys_act_or_warn(tmp_path):
    failed = _matrix("table2_strategies", tmp_path, QUICK)
    assert not failed, failed


@pytest.mark.slow
@pytest.mark.parametrize("kind", SLOW_KINDS)
def test_each_key_changes_the_results_or_is_refused(kind, tmp_path):
    keys = [
        key
        for key in documented_keys(kind)
        if key not in NO_RESULT
        and key not in NO_RESULT_IN.get(kind, {})
        and change_for(key, BASES[kind]) is not None
    ]
    failed = _matrix(kind, tmp_path, keys)
    assert not failed, f"{kind}: {failed}"
