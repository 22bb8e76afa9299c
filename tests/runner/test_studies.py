"""The CTRNN studies (Fig. 1, Fig. 2, census) through the real CLI at toy sizes,
plus the study-level claims that must hold on the shipped settings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from runner import cli
from runner.config.schema import load_config

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"

TOY = {
    "fig1_initial_conditions.toml": [
        "fig1.n_initial_states=12",
        "fig1.search_seeds=300",
        "fig1.transient=200",
        "fig1.window=60",
    ],
    "fig2_noise.toml": [
        "fig1.search_seeds=300",
        "fig1.transient=200",
        "fig1.window=60",
        "fig2.runs_per_variance=2",
        "fig2.transient=200",
        "fig2.window=100",
    ],
    "oscillation_census.toml": [
        "census.n_networks=40",
        "census.n_initial_states=2",
        "census.transient=100",
        "census.window=20",
    ],
}


def _run(name: str, out: Path, sets: list[str]) -> dict:
    argv = ["run", str(EXPERIMENTS / name), "--out", str(out), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    assert cli.main(argv) == 0
    return json.loads((out / "results.json").read_text())


@pytest.mark.parametrize("name", sorted(TOY))
def test_experiment_file_validates_and_runs_at_toy_size(name, tmp_path):
    load_config(EXPERIMENTS / name)  # the shipped file itself is valid
    results = _run(name, tmp_path / "run", TOY[name])
    assert (tmp_path / "run" / "manifest.json").exists()
    assert list((tmp_path / "run" / "figures").glob("*.png"))
    assert results


def test_fig1_reproduces_the_papers_claim(tmp_path):
    """Shipped settings: the center-crossing network has several attractors,
    mostly fixed points; the adaptive one one limit cycle from every start."""
    r = _run("fig1_initial_conditions.toml", tmp_path / "run", [])
    cc, ad = r["center_crossing"], r["adaptive"]
    assert r["network"]["criteria_met"]
    assert cc["n_initial_states"] == ad["n_initial_states"] == 50
    assert cc["n_attractors"] >= 3 and cc["fraction_limit_cycle"] <= 0.5
    assert ad["n_attractors"] == 1 and ad["fraction_limit_cycle"] == 1.0


def test_fig2_limit_cycle_survives_noise(tmp_path):
    r = _run("fig2_noise.toml", tmp_path / "run", [])
    by_var = {n["variance"]: n for n in r["noise"]}
    assert set(by_var) == {0.0, 0.05, 0.1}
    assert by_var[0.0]["fraction_limit_cycle"] == 1.0
    assert by_var[0.0]["period_std"] < 1e-3 * by_var[0.0]["period_mean"]
    for v in (0.05, 0.1):
        assert by_var[v]["fraction_limit_cycle"] >= 0.8
