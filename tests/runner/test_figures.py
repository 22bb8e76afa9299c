"""cpg figures: figures redrawn from saved data only, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest

from runner import cli, saved
from runner.see import figures
from tests.runner.saved_runs import census_run, evolution_run, fig1_run, fig2_run


def _bytes(rd, name):
    return {fmt: (rd.path / "figures" / f"{name}.{fmt}").read_bytes() for fmt in figures.FORMATS}


@pytest.mark.parametrize(
    ("make", "name"), [(fig1_run, "fig1"), (fig2_run, "fig2"), (census_run, "census")]
)
def test_regenerate_writes_png_and_svg_with_the_same_bytes(tmp_path, make, name):
    rd = make(tmp_path / name)
    written, skipped = figures.regenerate(rd.path)
    assert skipped == []
    assert written == [rd.path / "figures" / f"{name}.{fmt}" for fmt in ("png", "svg")]
    first = _bytes(rd, name)
    assert first["png"].startswith(b"\x89PNG") and b"<svg" in first["svg"]
    assert b"Matplotlib v" not in first["png"]  # no version stamp
    assert b"<dc:date>" not in first["svg"]
    figures.regenerate(rd.path)
    assert _bytes(rd, name) == first


def test_fig1_uses_the_saved_rows_typed_back(tmp_path):
    rd = fig1_run(tmp_path / "f")
    _, rows = saved.fig1(rd.path)
    assert rows[1] == {
        "variant": "center_crossing",
        "start": 1,
        "oscillating": True,
        "attractor": 1,
        "period": 10.0,
    }
    # One start per distinct attractor first, then the next starts.
    assert figures.example_starts(rows, "center_crossing") == [0, 1, 2]
    assert figures.example_starts(rows, "adaptive") == [0, 1, 2]


def test_missing_data_is_skipped_with_the_file_named(tmp_path):
    rd = fig1_run(tmp_path / "f")
    (rd.path / "starts.csv").unlink()
    written, skipped = figures.regenerate(rd.path)
    assert written == []
    assert skipped == [("fig1", f"{rd.path / 'starts.csv'}: missing")]


def test_cli_figures(tmp_path, capsys):
    rd = census_run(tmp_path / "c")
    assert cli.main(["figures", str(rd.path)]) == 0
    out = capsys.readouterr()
    assert out.out.split() == [str(rd.path / "figures" / f"census.{f}") for f in ("png", "svg")]
    (rd.path / "results.json").unlink()
    assert cli.main(["figures", str(rd.path)]) == 1
    assert "cpg figures: skipped census: " in capsys.readouterr().err
    assert cli.main(["figures", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cpg figures: ") and "names the experiment kind" in err


def test_evolution_figures_from_generations_and_replays(tmp_path):
    rd = evolution_run(tmp_path / "e")
    written, skipped = figures.regenerate(rd.path)
    assert skipped == []
    names = sorted(p.name for p in written)
    assert names == ["fig5.png", "fig5.svg", "gait_adaptive_000.png", "gait_adaptive_000.svg"]
    first = _bytes(rd, "gait_adaptive_000")
    figures.regenerate(rd.path)
    assert _bytes(rd, "gait_adaptive_000") == first


def test_evolution_curves_and_champions_read_back(tmp_path):
    rd = evolution_run(tmp_path / "e", n_runs=2, n_gen=4, replay=False)
    curves = saved.evolution_curves(rd.path)
    assert list(curves) == ["random", "center_crossing", "adaptive"]
    assert curves["adaptive"]["best"].shape == (2, 4)
    assert curves["adaptive"]["best"][1, -1] == pytest.approx(3.01)
    assert curves["random"]["mean"][0, 0] == pytest.approx(0.05)
    champs = saved.champions(rd.path)
    assert sorted(champs) == [
        f"{s}_{r:03d}" for s in ("adaptive", "center_crossing", "random") for r in (0, 1)
    ]
    assert set(champs["center_crossing_001"]) == {"final_genome", "generation_fitness", "seed"}


def test_unfinished_runs_leave_nan_generations(tmp_path):
    rd = evolution_run(tmp_path / "e", n_runs=2, n_gen=4, replay=False)
    rows = saved.rows(rd.path / "generations.csv")
    rows = [r for r in rows if not (r["run"] == 1 and r["generation"] == 3)]
    rd.write_csv("generations.csv", rows)
    best = saved.evolution_curves(rd.path)["random"]["best"]
    assert np.isnan(best[1, 3]) and np.isfinite(best[0, 3])
    assert figures.regenerate(rd.path)[1] == []


def test_fig9_needs_replays_at_two_coefs(tmp_path):
    from physics.model import build_model
    from runner.measure import trajectory
    from tests.runner.biped_synth import synthetic_walk

    rd = evolution_run(tmp_path / "e", n_runs=1, n_gen=2, replay=False)
    model = build_model("simple")
    for coef in (0.005, 0.1):
        traj = synthetic_walk(model, n_steps=50)
        trajectory.save(rd, f"replays/coef_{coef}.npz", model, traj, coef=coef)
    names = {p.stem for p in figures.regenerate(rd.path)[0]}
    assert names == {"fig5", "fig9", "gait_coef_0.005", "gait_coef_0.1"}
