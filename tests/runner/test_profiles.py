"""runner.config.profiles: a named reading laid over an experiment file, under --set."""

from __future__ import annotations

import pytest

from runner import cli
from runner.config.loader import ConfigError
from runner.config.schema import dump_config, load_config, sweep_points

EXP = """
[experiment]
kind = "paper_evolution"
{profile}
[ctrnn]
coef = {coef}
[physics]
foot_segment_length = 0.005
"""


def _files(tmp_path, profile='profile = "p"', coef="0.01"):
    (tmp_path / "profiles").mkdir(exist_ok=True)
    (tmp_path / "profiles" / "p.toml").write_text(
        "[ctrnn]\ncoef = 0.3\n[physics]\nfoot_segment_length = 0.1\n"
    )
    path = tmp_path / "e.toml"
    path.write_text(EXP.format(profile=profile, coef=coef))
    return path


def test_profile_lies_over_the_file_and_under_set(tmp_path):
    cfg = load_config(_files(tmp_path))
    assert cfg.ctrnn.coef == 0.3 and cfg.physics.foot_segment_length == 0.1
    assert cfg.experiment.profile == "p"
    cfg = load_config(_files(tmp_path), ["ctrnn.coef=0.2"])
    assert cfg.ctrnn.coef == 0.2 and cfg.physics.foot_segment_length == 0.1
    plain = _files(tmp_path, profile="")
    assert load_config(plain).ctrnn.coef == 0.01
    assert load_config(plain, ["experiment.profile=p"]).ctrnn.coef == 0.3


def test_profile_keeps_the_files_sweep(tmp_path):
    cfg = load_config(_files(tmp_path, coef="[0.01, 0.1]"))
    assert dict(cfg.sweep)["ctrnn.coef"] == (0.01, 0.1)
    assert cfg.physics.foot_segment_length == 0.1


def test_profile_keeps_the_files_schedule(tmp_path):
    cfg = load_config(_files(tmp_path, coef="{times = [0, 4], values = [0.3, 0.6]}"))
    assert cfg.ctrnn.coef.values == (0.3, 0.6)
    assert cfg.physics.foot_segment_length == 0.1


def test_a_resolved_config_keeps_its_values_over_its_profile(tmp_path):
    """A run's config.toml names its profile but is not laid under it again: a --set or a
    sweep point that changed a key the profile sets keeps its value on reload."""
    cfg = load_config(_files(tmp_path), ["ctrnn.coef=0.2"])
    (tmp_path / "config.toml").write_text(dump_config(cfg))
    again = load_config(tmp_path / "config.toml")
    assert again.ctrnn.coef == 0.2 and again.physics.foot_segment_length == 0.1
    assert again.experiment.profile == "p" and again.experiment.resolved
    assert dump_config(again) == dump_config(cfg)
    (point,) = [c for _, c in sweep_points(load_config(_files(tmp_path, coef="[0.01, 0.1]")))][:1]
    (tmp_path / "point.toml").write_text(dump_config(point))
    assert load_config(tmp_path / "point.toml").ctrnn.coef == 0.01


def test_unknown_profile_is_one_line_and_exit_2(tmp_path, capsys):
    path = _files(tmp_path, profile='profile = "nope"')
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert e.value.messages[0].startswith(f"{path}: experiment.profile: no profile 'nope'")
    assert cli.main(["validate", str(path)]) == 2
    assert "no profile 'nope'" in capsys.readouterr().err
    assert cli.main(["validate", str(_files(tmp_path, profile="")), "--profile", "p"]) == 0


def test_profile_may_not_set_experiment(tmp_path):
    path = _files(tmp_path)
    (tmp_path / "profiles" / "p.toml").write_text("[experiment]\nseed = 3\n")
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert e.value.messages == [
        f"{tmp_path / 'profiles' / 'p.toml'}: experiment: a profile cannot set [experiment]"
    ]
