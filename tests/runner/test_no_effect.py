"""Keys that have no effect warn, with file and key (``runner.config.no_effect``; #24).

Each declaration of the schema has a case here, through ``cpg validate``, asserting the
exact line; tests/runner/test_keys_act.py checks that a key that warns leaves a run's
results as they were.
"""

from __future__ import annotations

import dataclasses
import typing

import pytest

from runner import cli
from runner.config import no_effect
from runner.config.kinds import TABLES
from runner.config.schema import Config

_FEEDBACK = '[feedback]\ncontrollers = ["open_loop"]\n'  # needs no [sensors]
_SPRING = "a setting of the spring mapping"
_CENSUS = "a setting of the census study; an evolution reads activity_threshold"
_ROBUSTNESS = "the feedback study classes its champions' gaits without robustness replays"

# (experiment.kind, the rest of the file, the warning after "walk.toml: warning: ").
CASES = [
    ("table2_strategies", "[coupling]\nstiffness = 50.0\n",
     f"coupling.stiffness has no effect with coupling.mapping = 'servo' ({_SPRING})"),
    ("table2_strategies", '[coupling]\nmapping = "velocity"\ndamping = 2.0\n',
     f"coupling.damping has no effect with coupling.mapping = 'velocity' ({_SPRING})"),
    ("table2_strategies", '[coupling]\nmapping = "velocity"\ngain = 5.0\n',
     "coupling.gain has no effect with coupling.mapping = 'velocity' "
     "(the gain of the servo mappings)"),
    ("paper_evolution", '[coupling]\nmapping = "spring"\ngain = 5.0\n',
     "coupling.gain has no effect with coupling.mapping = 'spring' "
     "(the gain of the servo mappings)"),
    ("walkers_screen", '[coupling]\nmapping = "spring"\nmax_velocity = 3.0\n',
     "coupling.max_velocity has no effect with coupling.mapping = 'spring' "
     "(the spring drives the joints by torque, with no commanded rate)"),
    ("table2_strategies", "[physics]\ntransition_x = 3.0\n",
     "physics.transition_x has no effect on experiment.kind 'table2_strategies' with "
     "physics.ground = 'plane' (one plane, no transition)"),
    ("paper_evolution", '[physics]\nground = "transition"\ntransition_x = 3.0\n',
     "physics.transition_x has no effect on experiment.kind 'paper_evolution' with "
     "physics.slope_deg = 0.0 (the ground beyond it is flat too: both planes are z = 0)"),
    ("feedback", _FEEDBACK + 'tests = ["flat", "slope"]\n[physics]\ntransition_x = 3.0\n',
     "physics.transition_x has no effect on experiment.kind 'feedback' with physics.ground = "
     "'plane' and feedback.train = 'flat' and feedback.tests = ['flat', 'slope'] "
     "(no ground of the study has a transition)"),
    ("feedback", _FEEDBACK + 'train = "transition"\n[physics]\nslope_deg = 2.0\n',
     "physics.slope_deg has no effect on experiment.kind 'feedback' with feedback.train = "
     "'transition' (the transition training and every test set their own ground)"),
    ("feedback", _FEEDBACK + 'train = "transition"\n[physics]\nground = "transition"\n',
     "physics.ground has no effect on experiment.kind 'feedback' with feedback.train = "
     "'transition' (the transition training and every test set their own ground)"),
    ("feedback", _FEEDBACK + 'tests = ["flat", "mass2"]\nslope_deg = 5.0\n',
     "feedback.slope_deg has no effect with feedback.train = 'flat' and feedback.tests = "
     "['flat', 'mass2'] (no slope or transition ground to train or test on)"),
    ("table2_strategies", '[evolution]\nmutation = "vector"\nmutation_probability = 0.5\n',
     "evolution.mutation_probability has no effect with evolution.mutation = 'vector' "
     "(vector mutation displaces every gene at once)"),
    *[
        (kind, (_FEEDBACK if kind == "feedback" else "") + f"[census]\n{key} = {value}\n",
         f"census.{key} has no effect on experiment.kind {kind!r} ({_CENSUS})")
        for kind, key, value in [
            ("table2_strategies", "n_networks", "5"),
            ("paper_evolution", "n_initial_states", "5"),
            ("walkers_screen", "transient", "5.0"),
            ("feedback", "window", "5.0"),
            ("table2_strategies", "initial_state_range", "5.0"),
            ("table2_strategies", "adaptive_initial_bias", '"center_crossing"'),
            ("table2_strategies", "settings", "[{ n_neurons = 3, tau_range = [0.5, 5.0] }]"),
        ]
    ],
    *[
        (kind, (_FEEDBACK if kind == "feedback" else "") + '[analysis]\nclaim = "fig6"\n',
         f"analysis.claim has no effect on experiment.kind {kind!r} "
         "(cpg report reads the claim of paper_evolution runs only)")
        for kind in ("table2_strategies", "walkers_screen", "feedback")
    ],
    ("table2_strategies", '[fitness]\naggregate = "min"\n',
     "fitness.aggregate has no effect with fitness.trials = 1 "
     "(one score per genome, nothing to aggregate)"),
    ("table2_strategies", "[fitness]\ntrials = 2\nquantile = 0.5\n",
     "fitness.quantile has no effect with fitness.aggregate = 'mean' "
     "(the trials' scores are aggregated by another rule)"),
    ("table2_strategies", "[perturbation]\npush_window = [0.5, 1.0]\n",
     "perturbation.push_window has no effect with perturbation.push_impulse = 0.0 (no push)"),
    *[
        ("feedback", _FEEDBACK + f"[robustness]\n{key} = {value}\n",
         f"robustness.{key} has no effect on experiment.kind 'feedback' ({_ROBUSTNESS})")
        for key, value in (("trials", 20), ("robust_walkers", 3), ("seed", 3))
    ],
    ("table2_strategies", "[robustness]\ntrials = 0\nseed = 3\n",
     "robustness.seed has no effect with robustness.trials = 0 (no robustness replays)"),
    ("table2_strategies", "[robustness]\ntrials = 0\nnoise_variance = 0.001\n",
     "robustness.noise_variance has no effect with robustness.trials = 0 "
     "(no robustness replays)"),
    ("table2_strategies", "[robustness]\nvalidation_trials = 4\n",
     "robustness.validation_trials has no effect with robustness.champion = 'best' "
     "(the best champion is chosen by its training fitness)"),
    ("table2_strategies", "[sensors]\nweight_range = 4.0\n",
     "sensors.weight_range has no effect with sensors.inputs = [] "
     "(no sensor inputs, no sensor weights)"),
    ("table2_strategies", "[sensors]\ncoef_gain_range = 2.0\n",
     "sensors.coef_gain_range has no effect with sensors.evolve_coef_gain = false "
     "(no gain is evolved)"),
    ("feedback", _FEEDBACK + '[sensors]\ninputs = ["pitch"]\n',
     "sensors.inputs has no effect on experiment.kind 'feedback' with feedback.controllers = "
     "['open_loop'] (only its 'sensory' controller has sensor inputs)"),
    ("feedback", _FEEDBACK + "[sensors]\ncoef_slope_gain = 1.0\n",
     "sensors.coef_slope_gain has no effect on experiment.kind 'feedback' with "
     "feedback.controllers = ['open_loop'] (only its 'surface' controller has a "
     "surface-driven coef)"),
    ("fig1_initial_conditions", "[ctrnn]\nnet_steps = 2\n",
     "ctrnn.net_steps has no effect on experiment.kind 'fig1_initial_conditions' "
     "(CTRNN steps per physics step: an episode setting)"),
    ("fig2_noise", "[ctrnn]\nbias_range = 4.0\n",
     "ctrnn.bias_range has no effect on experiment.kind 'fig2_noise' with ctrnn.clip_bias = "
     "false (the biases come from Eq. 2; the range clips them only with ctrnn.clip_bias)"),
    ("fig1_initial_conditions", "[ctrnn]\nnoise_variance = 0.1\n",
     "ctrnn.noise_variance has no effect on experiment.kind 'fig1_initial_conditions' "
     "(Fig. 1 is noise-free; fig2_noise adds the noise)"),
    ("oscillation_census", "[ctrnn]\ntau_range = [1.0, 2.0]\n",
     "ctrnn.tau_range has no effect on experiment.kind 'oscillation_census' "
     "(each census.settings entry gives its tau_range)"),
    ("fig2_noise", "[fig1]\nn_initial_states = 5\n",
     "fig1.n_initial_states has no effect on experiment.kind 'fig2_noise' "
     "(Fig. 2 runs the first fig2.runs_per_variance of Fig. 1's initial states)"),
    ("modulation", "seed = 3\n",
     "experiment.seed has no effect on experiment.kind 'modulation' "
     "(replays of committed champions: nothing is drawn)"),
]  # fmt: skip


def _validate(kind: str, rest: str, capsys, *args: str) -> tuple[int, str]:
    """(exit status, stderr) of ``cpg validate walk.toml args`` of ``kind`` and ``rest``."""
    with open("walk.toml", "w") as f:
        f.write(f'[experiment]\nkind = "{kind}"\n' + rest)
    status = cli.main(["validate", "walk.toml", *args])
    return status, capsys.readouterr().err


@pytest.mark.parametrize("kind, rest, warning", CASES, ids=[c[2].split()[0] for c in CASES])
def test_a_key_with_no_effect_warns_naming_file_and_key(kind, rest, warning, capsys, write):
    assert _validate(kind, rest, capsys) == (0, f"walk.toml: warning: {warning}\n")


def test_each_key_warns_on_its_own_line(capsys, write):
    rest = '[fitness]\naggregate = "quantile"\nquantile = 0.5\n'
    assert _validate("table2_strategies", rest, capsys) == (
        0,
        "walk.toml: warning: fitness.aggregate has no effect with fitness.trials = 1 "
        "(one score per genome, nothing to aggregate)\n"
        "walk.toml: warning: fitness.quantile has no effect with fitness.trials = 1 "
        "(one score per genome, nothing to aggregate)\n",
    )


def test_a_set_key_warns_too(capsys, write):
    sets = ["--set", "coupling.gain=3", "--set", "coupling.mapping=spring"]
    status, err = _validate("table2_strategies", "", capsys, *sets)
    assert (status, err) == (
        0,
        "walk.toml: warning: coupling.gain has no effect with coupling.mapping = 'spring' "
        "(the gain of the servo mappings)\n",
    )


def test_a_key_acting_where_its_condition_fails_does_not_warn(capsys, write):
    for kind, rest in [
        ("table2_strategies", '[coupling]\nmapping = "spring"\nstiffness = 50.0\n'),
        ("table2_strategies", '[coupling]\nmapping = "servo_stand"\ngain = 5.0\n'),
        ("table2_strategies",
         '[physics]\nground = "transition"\nslope_deg = 3.0\ntransition_x = 3.0\n'),
        ("feedback", _FEEDBACK + 'tests = ["transition"]\n[physics]\ntransition_x = 3.0\n'),
        ("paper_evolution", "[analysis]\nclaim = \"fig6\"\n"),
        ("oscillation_census", "[census]\nn_networks = 5\n"),
    ]:  # fmt: skip
        assert _validate(kind, rest, capsys) == (0, ""), (kind, rest)


def test_a_sweep_warns_when_no_point_uses_the_key(capsys, write):
    swept = '[coupling]\nmapping = ["velocity", "servo"]\nstiffness = 50.0\n'
    assert _validate("paper_evolution", swept, capsys) == (
        0,
        "walk.toml: warning: coupling.stiffness has no effect with coupling.mapping = "
        f"'velocity' or 'servo' ({_SPRING})\n",
    )
    swept = '[coupling]\nmapping = ["velocity", "spring"]\nstiffness = 50.0\n'
    assert _validate("paper_evolution", swept, capsys) == (0, "")


def test_every_declaration_names_keys_and_kinds_that_exist():
    hints = typing.get_type_hints(Config)
    tables = {t for reads in TABLES.values() for t in reads}
    for key, entries in no_effect.declarations(Config, ("experiment", *tables)).items():
        for entry in entries:
            assert set(entry.kinds) <= set(TABLES), key
            for other, _ in entry.when:
                table, _, name = other.partition(".")
                assert name in {f.name for f in dataclasses.fields(hints[table])}, (key, other)
