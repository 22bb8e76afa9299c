"""cpg figures: figures redrawn from saved data only, byte for byte."""

from __future__ import annotations

import pytest

from runner import cli, figures, saved
from tests.runner.saved_runs import census_run, fig1_run, fig2_run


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
