"""``cpg robustness`` and ``runner.measure.robustness`` (issue 21): held-out replays of a
champion under one perturbation at a time, their table, figure and ``robustness.json``.

The champion is the committed flat walker (the simple biped's kernel, which the session
compiles for ``test_champions`` too); the command runs in process (``runner.cli.main``)
under the session's fast-math setting (``--fast-math this``: the other setting is a child
process that compiles the kernel again, checked under ``slow``).
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from runner import cli
from runner.evolution import champions
from runner.measure import robustness

ROOT = Path(__file__).resolve().parents[2]
WALKER = ROOT / "experiments" / "champions" / "fig6_flat_walker.toml"
ROW_KEYS = {"champion", "perturbation", "size", "trials", "walkers", "fast_math"}


def _cpg(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(["robustness", *argv])
    return status, out.getvalue(), err.getvalue()


def test_robustness_rows_table_and_figure(tmp_path):
    out = tmp_path / "rob"
    status, text, err = _cpg(str(WALKER), "--noise", "1e-12,1e-2", "--push", "20", "--trials",
                             "4", "--fast-math", "this", "--out", str(out))  # fmt: skip
    assert status == 0, err
    rows = json.loads((out / "robustness.json").read_text())
    assert [(r["perturbation"], r["size"]) for r in rows] == [
        ("noise", 1e-12), ("noise", 1e-2), ("push", 20.0)
    ]  # fmt: skip
    for r in rows:
        assert ROW_KEYS <= set(r) and r["champion"] == "fig6_flat_walker"
        assert r["trials"] == 4 and 0 <= r["walkers"] <= 4
        assert sum(r["classes"].values()) == 4
    # variance 0.01 is far beyond what the fragile committed walkers survive (issue 21)
    assert rows[1]["walkers"] == 0 and rows[1]["median_duration_s"] < 8.0
    for name in ("tables/robustness.md", "tables/robustness.csv", "figures/robustness.png"):
        assert (out / name).is_file(), name
    assert "| fig6_flat_walker | noise | 0.01 | off | 0 / 4 |" in text  # IEEE: fast math off
    status, _, err = _cpg(str(WALKER), "--trials", "2", "--fast-math", "this", "--out", str(out))
    assert status == 2 and "exists (--force replaces it)" in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--noise", "abc"], "cpg robustness: --noise: 'abc' is not a number"),
        (["--noise", "-1"], "cpg robustness: --noise: sizes must be >= 0, got -1"),
        (["--noise", ""], "cpg robustness: no perturbation sizes given (--noise, --push, ...)"),
        (["--trials", "0"], "cpg robustness: --trials: must be >= 1, got 0"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(tmp_path, argv, message):
    out = tmp_path / "rob"
    status, _, err = _cpg(str(WALKER), *argv, "--out", str(out))
    assert status == 2 and err.strip() == message
    assert not out.exists()


def test_set_changes_the_replays_config(tmp_path):
    """--set reaches every replay (here a 0.5 s episode) and is recorded; a bad key is one
    line naming it, exit 2, nothing written."""
    out = tmp_path / "rob"
    status, text, err = _cpg(str(WALKER), "--noise", "1e-4", "--trials", "2", "--fast-math",
                             "this", "--out", str(out), "--set", "fitness.episode=0.5")  # fmt: skip
    assert status == 0, err
    (row,) = json.loads((out / "robustness.json").read_text())
    assert row["median_duration_s"] <= 0.5 and row["overrides"] == ["fitness.episode=0.5"]
    assert "Config changed by: fitness.episode=0.5" in text
    bad = tmp_path / "bad"
    status, _, err = _cpg(str(WALKER), "--out", str(bad), "--set", "physics.nope=1")
    assert status == 2 and len(err.strip().splitlines()) == 1 and "physics.nope" in err
    assert not bad.exists()


def test_a_target_without_champions_is_refused(tmp_path):
    status, _, err = _cpg(str(tmp_path), "--out", str(tmp_path / "rob"))
    assert status == 2
    assert err.strip() == f"cpg robustness: {tmp_path}: holds no champions.npz and no champion file"
    status, _, err = _cpg(str(tmp_path / "nope.toml"))
    assert status == 2 and "no such file or directory" in err


def test_each_perturbation_acts_on_the_biped():
    """Every kind changes the replays (the push, the jitter and the initial state act on
    the floating-base biped), and the held-out replays differ from one another."""
    cfg, champ, _ = champions.load_champion_file(WALKER)
    ev = champions.make_evaluator(cfg)
    calm = robustness.replay_gaits(robustness.at(cfg, "noise", 0.0), champ, ev, 2, 0)
    assert calm[0]["distance_m"] == calm[1]["distance_m"]  # nothing drawn: one episode
    sizes = {"noise": 1e-3, "push": 40.0, "joint": 0.05, "rate": 0.5, "motor": 0.3, "mass": 0.3}
    for kind, size in sizes.items():
        gaits = robustness.replay_gaits(robustness.at(cfg, kind, size), champ, ev, 3, 0)
        distances = [g["distance_m"] for g in gaits]
        assert len(set(distances)) == 3, (kind, distances)
        assert calm[0]["distance_m"] not in distances, kind
    ev.configure(cfg)


@pytest.mark.slow
def test_the_other_fast_math_setting_runs_in_a_child(tmp_path):
    out = tmp_path / "rob"
    r = subprocess.run(
        [sys.executable, "-m", "runner", "robustness", str(WALKER), "--noise", "1e-6",
         "--trials", "2", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    rows = json.loads((out / "robustness.json").read_text())
    assert sorted(r["fast_math"] for r in rows) == [False, True]
    assert np.all([r["trials"] == 2 for r in rows])
