"""The config loader: exact error lines, --set overrides, dump/load round trip."""

from __future__ import annotations

import dataclasses
import textwrap
import typing
from pathlib import Path

import pytest

from runner.config import loader as cfgmod
from runner.config import sweep as config_sweep
from runner.config.loader import ConfigError, meta
from runner.config.schema import CTRNN, Config, Experiment, drop_retired, dump_config, load_config
from runner.experiments import EXPERIMENTS
from tests.runner.config_files import errors

HEAD = '[experiment]\nkind = "fig1_initial_conditions"\n'


def test_minimal_file_gets_defaults_and_name_from_stem(write):
    cfg = load_config(write(HEAD, "fig1_quick.toml"))
    assert cfg.experiment == Experiment("fig1_initial_conditions", "fig1_quick", 0, 0)
    assert cfg.ctrnn == CTRNN()
    assert cfg.ctrnn.tau_range == (0.5, 5.0)
    assert [s.n_neurons for s in cfg.census.settings] == [5, 6]


def test_int_accepted_for_float(write):
    cfg = load_config(write(HEAD + "[ctrnn]\ndt = 1\ntau_range = [1, 2]\n"))
    assert cfg.ctrnn.dt == 1.0 and isinstance(cfg.ctrnn.dt, float)
    assert cfg.ctrnn.tau_range == (1.0, 2.0)


def test_all_errors_at_once_with_lines(write):
    path = write(
        HEAD
        + """\
        [ctrnn]
        dtt = 0.1
        dt = -0.1
        weight_range = "abc"
        coef = true
        n_neurons = 2.0
        tau_range = [5.0, 0.5]
        adaptation = "relx"
        bias_range = [1, 2]

        [fig3]
        x = 1
        """
    )
    assert errors(path) == [
        "walk.toml:4: ctrnn.dtt: unknown key (did you mean 'dt'?)",
        "walk.toml:5: ctrnn.dt: must be > 0, got -0.1",
        "walk.toml:6: ctrnn.weight_range: expected a number, got string 'abc'",
        "walk.toml:7: ctrnn.coef: expected a number, got boolean true",
        "walk.toml:8: ctrnn.n_neurons: expected an integer, got float 2.0",
        "walk.toml:9: ctrnn.tau_range: must be increasing, got [5.0, 0.5]",
        "walk.toml:10: ctrnn.adaptation: unknown adaptation 'relx' (valid: literal, relax)",
        "walk.toml:11: ctrnn.bias_range: expected a number, got array [1, 2] (a list of "
        "values is a sweep: experiment.kind 'fig1_initial_conditions' runs one "
        "configuration; sweeps: paper_evolution, walkers_screen)",
        "walk.toml:13: fig3: unknown table (did you mean 'fig2'?)",
    ]


@pytest.mark.parametrize(
    "body, expected",
    [
        ("[ctrnn]\nn_neurons = 17\n", "walk.toml:4: ctrnn.n_neurons: must be <= 16, got 17"),
        ("[ctrnn]\nn_neurons = 0\n", "walk.toml:4: ctrnn.n_neurons: must be >= 1, got 0"),
        (
            "[ctrnn]\nclip_bias = 1\n",
            "walk.toml:4: ctrnn.clip_bias: expected a boolean, got integer 1",
        ),
        (
            "[ctrnn]\nadaptation = 3\n",
            "walk.toml:4: ctrnn.adaptation: expected a string, got integer 3",
        ),
        (
            "[ctrnn]\ntau_range = [1.0, 2.0, 3.0]\n",
            "walk.toml:4: ctrnn.tau_range: expected an array of 2 numbers, "
            "got array [1.0, 2.0, 3.0]",
        ),
        (
            "[ctrnn]\ntau_range = [-1.0, 2.0]\n",
            "walk.toml:4: ctrnn.tau_range[0]: must be > 0, got -1.0",
        ),
        (
            "[fig2]\nvariances = [0.1, -0.05]\n",
            "walk.toml:4: fig2.variances[1]: must be >= 0, got -0.05",
        ),
        ("[fig2]\nvariances = []\n", "walk.toml:4: fig2.variances: must not be empty"),
        (
            "[ctrnn]\nxyz = 1\n",
            "walk.toml:4: ctrnn.xyz: unknown key (valid: n_neurons, dt, weight_range, bias_range, "
            "tau_range, adaptation, coef, clip_bias, noise_variance, net_steps)",
        ),
        (
            "[fig1]\nwindow = 0.01\n",
            "walk.toml:4: fig1.window: must be at least ctrnn.dt = 0.1, got 0.01",
        ),
        (
            "[physics]\nthigh_length = -0.4\n",
            "walk.toml:4: physics.thigh_length: must be > 0, got -0.4",
        ),
        (
            "[physics]\nleg_spacing = 1.5\n",
            "walk.toml:4: physics.leg_spacing: must be <= 1, got 1.5",
        ),
        (
            "[physics]\nshank_length = 0.3\nleg_radius = 0.3\n",
            "walk.toml:5: physics.leg_radius: must be smaller than the shortest leg segment "
            "(0.3 m), got 0.3",
        ),
    ],
)
def test_single_errors(write, body, expected):
    assert errors(write(HEAD + body)) == [expected]


def test_cross_section_check_on_defaults(write):
    # Keys absent from the file are reported at their table's header, or without a line.
    path = write(HEAD + "[ctrnn]\ndt = 150\n[census]\n")
    assert errors(path) == [
        "walk.toml:5: census.window: must be at least ctrnn.dt = 150.0, got 50.0",
        "walk.toml: fig1.window: must be at least ctrnn.dt = 150.0, got 100.0",
        "walk.toml: fig2.window: must be at least ctrnn.dt = 150.0, got 100.0",
    ]


@pytest.mark.parametrize(
    "text, expected",
    [
        ("ctrnn = 3\n", "walk.toml:1: ctrnn: expected a table, got integer 3"),
        ("ctrnn = { dt = 0 }\n", "walk.toml:1: ctrnn.dt: must be > 0, got 0"),
        (
            "zzz = 3\n",
            "walk.toml:1: zzz: unknown key (valid: experiment, ctrnn, fig1, fig2, census, "
            "physics, evolution, fitness, coupling, analysis, modulation, sensors, morphology, "
            "perturbation, "
            "robustness, feedback, execution)",
        ),
        ("seed = 1\n", "walk.toml:1: seed: unknown key (did you mean 'experiment.seed'?)"),
        ("dt = 1\n", "walk.toml:1: dt: unknown key (did you mean 'ctrnn.dt'?)"),
        ("[cnesus]\n", "walk.toml:1: cnesus: unknown table (did you mean 'census'?)"),
    ],
)
def test_top_level_errors(write, text, expected):
    assert errors(write(text + HEAD)) == [expected]


def test_experiment_section_errors(write):
    path = write('[experiment]\nkind = "fig9"\nname = "a b"\nseed = -1\n')
    assert errors(path) == [
        "walk.toml:2: experiment.kind: unknown kind 'fig9' "
        "(valid: fig1_initial_conditions, fig2_noise, oscillation_census, "
        "table2_strategies, paper_evolution, walkers_screen, modulation, feedback)",
        "walk.toml:4: experiment.seed: must be >= 0, got -1",
    ]
    assert errors(write("")) == ["walk.toml: experiment.kind: missing required key"]
    bad_name = write(HEAD + 'name = "a b"\n')
    assert errors(bad_name) == [
        "walk.toml:3: experiment.name: must be letters, digits, '.', '_' or '-', got 'a b'"
    ]


def test_kind_choices_follow_the_registry(write, monkeypatch):
    monkeypatch.setitem(EXPERIMENTS, "tiny", lambda c, r, p: {})
    assert load_config(write('[experiment]\nkind = "tiny"\n')).experiment.kind == "tiny"


def test_array_of_tables(write):
    path = write(
        HEAD
        + """\
        [census]
        n_networks = 7

        [[census.settings]]
        n_neurons = 3
        tau_range = [1, 2]

        [[census.settings]]
        n_neurons = 40
        tau_range = [0.5, "a"]
        wrong = 1

        [[census.settings]]
        tau_range = [2.0, 1.0]
        """
    )
    assert errors(path) == [
        "walk.toml:11: census.settings[1].n_neurons: must be <= 16, got 40",
        "walk.toml:12: census.settings[1].tau_range[1]: expected a number, got string 'a'",
        "walk.toml:13: census.settings[1].wrong: unknown key (valid: n_neurons, tau_range)",
        "walk.toml:15: census.settings[2].n_neurons: missing required key",
        "walk.toml:16: census.settings[2].tau_range: must be increasing, got [2.0, 1.0]",
    ]


def test_syntax_error_has_line_and_column(write):
    path = write(HEAD + "[ctrnn]\ndt = = 1\n")
    assert errors(path) == ["walk.toml:4:6: Invalid value"]


def test_duplicate_key_is_a_syntax_error(write):
    path = write(HEAD + "[ctrnn]\ndt = 1\ndt = 2\n")
    assert errors(path) == ["walk.toml:5:7: Cannot overwrite a value"]


def test_missing_file(write):
    assert errors("nope.toml") == ["nope.toml: no such file"]


def test_set_overrides(write):
    path = write(HEAD + "[ctrnn]\ndt = 0.2\n")
    cfg = load_config(
        path,
        [
            "ctrnn.dt=0.05",
            "experiment.name=foo",
            "ctrnn.tau_range=[1, 3]",
            "fig2.runs_per_variance=2",
            "ctrnn.adaptation=relax",
            "ctrnn.clip_bias=true",
            "census.settings=[{n_neurons = 3, tau_range = [1, 2]}]",
        ],
    )
    assert cfg.ctrnn.dt == 0.05 and cfg.experiment.name == "foo"
    assert cfg.ctrnn.tau_range == (1.0, 3.0) and cfg.fig2.runs_per_variance == 2
    assert cfg.ctrnn.adaptation == "relax" and cfg.ctrnn.clip_bias is True
    assert [(s.n_neurons, s.tau_range) for s in cfg.census.settings] == [(3, (1.0, 2.0))]


def test_set_errors_say_set(write):
    path = write(HEAD)
    assert errors(
        path,
        [
            "ctrnn.dtt=1",
            "ctrnn.dt=-1",
            "ctrnn.adaptation=relx",
            "ctrnn.tau_range=[1,",
            "nonsense",
            "experiment.kind.x=1",
            "census.settings[5].n_neurons=1",
        ],
    ) == [
        "--set: ctrnn.dtt: unknown key (did you mean 'dt'?)",
        "--set: ctrnn.dt: must be > 0, got -1",
        "--set: ctrnn.adaptation: unknown adaptation 'relx' (valid: literal, relax)",
        "--set: ctrnn.tau_range: invalid TOML value '[1,' (Invalid value)",
        "--set: 'nonsense': expected key.path=value",
        "--set: experiment.kind: cannot set a key inside string 'fig1_initial_conditions'",
        "--set: census.settings[5]: no such element in the file",
    ]


def test_parse_override_values():
    assert cfgmod.parse_override("a.b=1")[1:] == ("a.b", 1)
    assert cfgmod.parse_override("a.b = 1.5")[1:] == ("a.b", 1.5)
    assert cfgmod.parse_override("a.b=foo")[1:] == ("a.b", "foo")
    assert cfgmod.parse_override("a.b=run-1")[1:] == ("a.b", "run-1")
    assert cfgmod.parse_override('a.b="x y"')[1:] == ("a.b", "x y")
    assert cfgmod.parse_override("a.b=[1, 2]")[1:] == ("a.b", [1, 2])
    with pytest.raises(ValueError, match=r"^--set: a.b: invalid TOML value 'x=y'"):
        cfgmod.parse_override("a.b=x=y")
    assert cfgmod.parse_override("a[2].b=true")[0] == ["a", 2, "b"]


def test_set_and_sweeps_parse_key_paths_alike():
    # One parser (runner.config.sweep.path_parts) for --set keys and swept keys.
    for key, parts in (("a. b[1][2] .c", ["a", "b", 1, 2, "c"]), ("x-y_z", ["x-y_z"])):
        assert config_sweep.path_parts(key) == parts
        assert cfgmod.parse_override(f"{key}=1")[0] == parts
    for key in ("a..b", "a.b[x]", "a.b[1]c", "[0]"):
        with pytest.raises(ValueError) as e:
            config_sweep.path_parts(key)
        assert str(e.value) == "not a dotted key path (a.b.c or a.b[0].c)"
        with pytest.raises(ValueError) as e:
            cfgmod.parse_override(f"{key}=1")
        assert str(e.value) == f"--set: {key}: not a dotted key path (a.b.c or a.b[0].c)"


def test_dump_load_round_trip(write, tmp_path):
    path = write(
        HEAD
        + 'seed = 7\n[ctrnn]\nadaptation = "relax"\ntau_range = [0.25, 8]\n'
        + "[fig2]\nvariances = [0.0, 1e-05]\n"
        + "[[census.settings]]\nn_neurons = 2\ntau_range = [1, 2]\n"
    )
    cfg = load_config(path, ["experiment.name=trip"])
    text = dump_config(cfg)
    (tmp_path / "config.toml").write_text(text)
    again = load_config("config.toml")
    assert again == cfg and again.experiment.resolved
    assert dump_config(again) == text
    assert 'name = "trip"' in text and "noise_variance = 0.0" in text


@dataclasses.dataclass(frozen=True)
class _Note:
    """A table with a free string."""

    note: str = dataclasses.field(default="", metadata=meta(doc="any text"))
    notes: tuple[str, ...] = dataclasses.field(default=(), metadata=meta(doc="more text"))


def test_dump_escapes_control_characters_and_delete(tmp_path):
    # TOML forbids U+0000-U+001F (but tab) and U+007F unescaped in a basic string.
    text = 'a\x7fb\x01c\td"e\\f\u00e9'
    obj = _Note(note=text, notes=(text, "\x7f"))
    dumped = cfgmod.dump_toml(obj, header="A header.")
    assert dumped.splitlines() == [
        "# A header.",
        "# any text",
        'note = "a\\u007fb\\u0001c\td\\"e\\\\f\u00e9"',
        "# more text",
        'notes = ["a\\u007fb\\u0001c\td\\"e\\\\f\u00e9", "\\u007f"]',
    ]
    (tmp_path / "n.toml").write_text(dumped)
    assert cfgmod.load(tmp_path / "n.toml", _Note) == obj


_CHAMPIONS = sorted((Path(__file__).parents[2] / "experiments" / "champions").glob("*.toml"))


@pytest.mark.parametrize("path", _CHAMPIONS, ids=lambda p: p.stem)
def test_committed_configs_load_and_dump_again(path, tmp_path):
    # The committed champion files were written by the hand-made writer before tomli_w.
    raw, text = cfgmod.read_toml(path)
    raw.pop("champion")
    drop_retired(raw)
    cfg = cfgmod.build(Config, raw, cfgmod.Source(str(path), text, ()))
    (tmp_path / "c.toml").write_text(dump_config(cfg))
    resolved = dataclasses.replace(cfg.experiment, resolved=True)
    assert load_config(tmp_path / "c.toml") == dataclasses.replace(cfg, experiment=resolved)


def test_defaults_dump_is_valid(write, tmp_path):
    cfg = Config(experiment=Experiment(kind="oscillation_census", name="d"))
    (tmp_path / "d.toml").write_text(dump_config(cfg))
    assert load_config("d.toml") == cfg


def test_every_field_is_documented():
    seen = []

    def walk(cls):
        seen.append(cls.__name__)
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            assert cfgmod.field_meta(f).doc, f"{cls.__name__}.{f.name} has no doc"
            tp = hints[f.name]
            for sub in (tp, *typing.get_args(tp)):
                if dataclasses.is_dataclass(sub):
                    walk(sub)

    walk(Config)
    assert "CensusSetting" in seen and "CTRNN" in seen


@dataclasses.dataclass(frozen=True)
class _Inner:
    """A nested table."""

    k: int = dataclasses.field(default=1, metadata=meta(doc="k", lt=10))


@dataclasses.dataclass(frozen=True)
class _Root:
    """A schema of its own: the walker is generic."""

    inner: _Inner = dataclasses.field(default_factory=_Inner, metadata=meta(doc="inner"))
    mode: str = dataclasses.field(default="a", metadata=meta(doc="mode", choices=("a", "b")))
    xs: tuple[int, ...] = dataclasses.field(default=(), metadata=meta(doc="xs", increasing=True))


def test_generic_walker_on_another_schema(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text('mode = "c"\nxs = [3, 1]\n[inner]\nk = 10\n')
    with pytest.raises(ConfigError) as e:
        cfgmod.load(p, _Root)
    assert e.value.messages == [
        f"{p}:1: mode: unknown mode 'c' (valid: a, b)",
        f"{p}:2: xs: must be increasing, got [3, 1]",
        f"{p}:4: inner.k: must be < 10, got 10",
    ]
    p.write_text("xs = []\n")
    assert cfgmod.load(p, _Root) == _Root()
    assert cfgmod.load(p, _Root, ["inner.k=3"]).inner.k == 3


def test_locator_paths():
    loc = cfgmod.Locator(
        textwrap.dedent(
            """\
            # comment
            [a]
            x = 1
            s = '''
            y = 2
            '''
            z.w = 3
            [[a.arr]]
            q = 1
            [[a.arr]]
            q = 2
            "quoted key" = 1
            """
        )
    )
    assert loc.line("a") == 2 and loc.line("a.x") == 3 and loc.line("a.y") == 2
    assert loc.line("b.c") is None
    assert loc.line("a.z.w") == 7 and loc.line("a.arr[1].q") == 11
    assert loc.line("a.arr[0]") == 8 and loc.line("a.arr[1].quoted key") == 12
    assert loc.line("a.x[0]") == 3
