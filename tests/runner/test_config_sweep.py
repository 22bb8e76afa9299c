"""Sweeps in the config: a list where one value is expected (runner.config.sweep)."""

from __future__ import annotations

import textwrap

from runner.config.schema import dump_config, load_config, sweep_points
from runner.config.sweep import label_value
from tests.runner.config_files import errors

HEAD = '[experiment]\nkind = "paper_evolution"\n'


def test_cross_product_labels_and_concrete_points(write):
    cfg = load_config(
        write(HEAD + "[physics]\nmass_scale = [1, 2, 5]\n[ctrnn]\ncoef = [0.005, 0.01]\n")
    )
    assert cfg.sweep == (("ctrnn.coef", (0.005, 0.01)), ("physics.mass_scale", (1.0, 2.0, 5.0)))
    assert cfg.ctrnn.coef == 0.005 and cfg.physics.mass_scale == 1.0  # the first values
    points = sweep_points(cfg)
    assert [label for label, _ in points] == [
        "coef=0.005,mass_scale=1",
        "coef=0.005,mass_scale=2",
        "coef=0.005,mass_scale=5",
        "coef=0.01,mass_scale=1",
        "coef=0.01,mass_scale=2",
        "coef=0.01,mass_scale=5",
    ]
    _, last = points[-1]
    assert (last.ctrnn.coef, last.physics.mass_scale, last.sweep) == (0.01, 5.0, ())
    scalar = load_config(write(HEAD + "[physics]\nmass_scale = 5\n[ctrnn]\ncoef = 0.01\n"))
    assert last == scalar
    assert sweep_points(scalar) == [("", scalar)]


def test_element_errors_name_the_element(write):
    path = write(HEAD + '[ctrnn]\ncoef = [0.005, -1, true]\n[physics]\nbiped = ["simple", 3]\n')
    assert errors(path) == [
        "walk.toml:4: ctrnn.coef[1]: must be >= 0, got -1",
        "walk.toml:4: ctrnn.coef[2]: expected a number, got boolean true",
        "walk.toml:6: physics.biped[1]: expected a string, got integer 3",
    ]
    assert errors(write(HEAD + "[ctrnn]\ncoef = []\n")) == [
        "walk.toml:4: ctrnn.coef: expected a number, got array []"
    ]
    assert errors(write(HEAD + "[ctrnn]\ncoef = [[0.1]]\n")) == [
        "walk.toml:4: ctrnn.coef[0]: expected a number, got array [0.1]"
    ]


def test_set_sweeps(write):
    path = write(HEAD)
    cfg = load_config(path, ["ctrnn.coef=[0.005,0.01]"])
    assert [label for label, _ in sweep_points(cfg)] == ["coef=0.005", "coef=0.01"]
    assert errors(path, ["ctrnn.coef=[0.1,-1]"]) == ["--set: ctrnn.coef[1]: must be >= 0, got -1"]


def test_tuple_fields_sweep_as_lists_of_lists(write):
    cfg = load_config(write(HEAD + "[ctrnn]\ntau_range = [[0.5, 5], [0.5, 10]]\n"))
    assert cfg.sweep == (("ctrnn.tau_range", ((0.5, 5.0), (0.5, 10.0))),)
    assert [(label, p.ctrnn.tau_range) for label, p in sweep_points(cfg)] == [
        ("tau_range=[0.5,5]", (0.5, 5.0)),
        ("tau_range=[0.5,10]", (0.5, 10.0)),
    ]
    plain = load_config(write(HEAD + "[ctrnn]\ntau_range = [0.5, 10]\n", "p.toml"))
    assert plain.sweep == () and plain.ctrnn.tau_range == (0.5, 10.0)
    assert errors(write(HEAD + "[ctrnn]\ntau_range = [[0.5, 5], [5, 0.5], 3]\n")) == [
        "walk.toml:4: ctrnn.tau_range[1]: must be increasing, got [5.0, 0.5]",
        "walk.toml:4: ctrnn.tau_range[2]: expected an array of 2 numbers, got integer 3",
    ]


def test_zip_takes_values_together(write):
    text = HEAD + textwrap.dedent(
        """\
        sweep_zip = [["physics.biped", "ctrnn.n_neurons"]]
        [ctrnn]
        n_neurons = [6, 9]
        [physics]
        biped = ["simple", "complete"]
        mass_scale = [1, 2]
        """
    )
    cfg = load_config(write(text))
    assert [label for label, _ in sweep_points(cfg)] == [
        "n_neurons=6,biped=simple,mass_scale=1",
        "n_neurons=6,biped=simple,mass_scale=2",
        "n_neurons=9,biped=complete,mass_scale=1",
        "n_neurons=9,biped=complete,mass_scale=2",
    ]
    assert load_config(write(dump_config(cfg))) == cfg
    for _, point in sweep_points(cfg):  # a point's config.toml loads back (cpg replay)
        assert point.experiment.sweep_zip == ()
        assert load_config(write(dump_config(point))) == point


def test_zip_errors(write):
    path = write(
        HEAD
        + 'sweep_zip = [["physics.biped", "ctrnn.n_neurons"], ["ctrnn.coef", "ctrnn.dt"],'
        + ' ["physics.slope_deg"]]\n'
        + '[ctrnn]\nn_neurons = [6, 9, 9]\ncoef = [0.1, 0.1]\n[physics]\nbiped = ["simple"]\n'
    )
    assert errors(path) == [
        "walk.toml:3: experiment.sweep_zip[2]: a group needs two keys or more, "
        "got ('physics.slope_deg',)",
    ]
    path = write(
        HEAD
        + 'sweep_zip = [["physics.biped", "ctrnn.n_neurons"], ["ctrnn.coef", "ctrnn.dt"]]\n'
        + '[ctrnn]\nn_neurons = [6, 9, 9]\ncoef = [0.1, 0.1]\n[physics]\nbiped = ["simple"]\n'
    )
    assert errors(path) == [
        "walk.toml:3: experiment.sweep_zip[0]: lists of unequal length: "
        "physics.biped (1), ctrnn.n_neurons (3)",
        "walk.toml:3: experiment.sweep_zip[1][1]: 'ctrnn.dt' is not swept "
        "(give it a list of values)",
        "walk.toml:3: experiment.sweep_zip[1]: values [0.1] repeat",
    ]
    assert errors(write(HEAD + "[ctrnn]\ncoef = [0.1, 0.2, 0.1]\n")) == [
        "walk.toml:4: ctrnn.coef: swept values must not repeat, got [0.1, 0.2, 0.1]"
    ]


def test_each_point_is_checked_across_fields(write):
    path = write(HEAD + "[evolution]\npopulation = 100\nelite = [1, 200]\n")
    assert errors(path) == [
        "walk.toml:5: evolution.elite: must be < population = 100, got 200 (sweep point elite=200)"
    ]
    path = write(HEAD + '[physics]\nbiped = ["simple", "complete"]\n')
    assert errors(path) == [
        "walk.toml: ctrnn.n_neurons: must equal the joints of physics.biped = 'complete' "
        "(9: one neuron per joint), got 6 (sweep point biped=complete)"
    ]


def test_what_cannot_be_swept(write):
    path = write('[experiment]\nkind = "fig2_noise"\n[ctrnn]\ncoef = [0.1, 0.2]\n')
    assert errors(path) == [
        "walk.toml:4: ctrnn.coef: expected a number, got array [0.1, 0.2] (a list of values "
        "is a sweep: experiment.kind 'fig2_noise' runs one configuration; sweeps: "
        "paper_evolution, walkers_screen)"
    ]
    assert errors(write(HEAD + 'name = ["a", "b"]\n')) == [
        "walk.toml:3: experiment.name: cannot be swept"
    ]


def test_labels_use_dotted_keys_when_names_clash(write):
    cfg = load_config(write(HEAD + "[ctrnn]\ndt = [0.1, 0.05]\n[physics]\ndt = [0.01]\n"))
    assert [label for label, _ in sweep_points(cfg)] == [
        "ctrnn.dt=0.1,physics.dt=0.01",
        "ctrnn.dt=0.05,physics.dt=0.01",
    ]
    assert [label_value(v) for v in (2.0, 0.3, True, "x", (0.5, 10.0), 7)] == [
        "2",
        "0.3",
        "true",
        "x",
        "[0.5,10]",
        "7",
    ]


def test_dump_round_trip_keeps_the_sweep(write):
    cfg = load_config(
        write(HEAD + "[ctrnn]\ncoef = [0.005, 0.01]\ntau_range = [[0.5, 5], [1, 2]]\n"),
        ["physics.mass_scale=[1,10]"],
    )
    text = dump_config(cfg)
    assert "coef = [0.005, 0.01]\n" in text and "mass_scale = [1.0, 10.0]\n" in text
    assert "tau_range = [[0.5, 5.0], [1.0, 2.0]]\n" in text
    again = load_config(write(text))
    assert again == cfg and again.sweep == cfg.sweep
    assert dump_config(again) == text
    one = sweep_points(cfg)[0][1]
    assert load_config(write(dump_config(one))) == one
