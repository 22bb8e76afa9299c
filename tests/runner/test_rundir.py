"""Run directories: refusal, --force, atomic writes, file formats, provenance."""

from __future__ import annotations

import datetime as dt
import json
import os
import stat

import numpy as np
import pytest

from runner.rundir import RunDir, RunDirError, default_path, git_info, new_manifest


def _temp_files(path):
    return [p.name for p in path.rglob("*") if ".tmp" in p.name]


def test_create_new_and_empty_existing(tmp_path):
    rd = RunDir.create(tmp_path / "a" / "b")
    assert rd.path.is_dir()
    (tmp_path / "empty").mkdir()
    assert RunDir.create(tmp_path / "empty").path == tmp_path / "empty"


def test_existing_non_empty_is_refused(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    (d / "results.json").write_text("{}")
    with pytest.raises(RunDirError) as e:
        RunDir.create(d)
    assert str(e.value) == f"{d}: run directory exists and is not empty (use --force to replace it)"
    assert (d / "results.json").read_text() == "{}"


def test_force_replaces_contents(tmp_path):
    d = tmp_path / "run"
    (d / "figures").mkdir(parents=True)
    (d / "figures" / "old.png").write_text("x")
    (d / "old.json").write_text("{}")
    rd = RunDir.create(d, force=True)
    assert list(rd.path.iterdir()) == []


def test_force_refuses_cwd(tmp_path, monkeypatch):
    (tmp_path / "keep.txt").write_text("x")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(RunDirError, match="refusing to --force"):
        RunDir.create(".", force=True)
    assert (tmp_path / "keep.txt").exists()


def test_a_file_is_not_a_run_directory(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(RunDirError, match="exists and is not a directory"):
        RunDir.create(tmp_path / "f", force=True)


def test_default_path():
    when = dt.datetime(2026, 12, 13, 9, 5, 7)
    assert str(default_path("fig1", when)) == os.path.join("runs", "fig1-20261213-090507")


def test_write_json_sorted_and_nan_safe(tmp_path):
    rd = RunDir.create(tmp_path / "r")
    rd.write_json(
        "results.json",
        {"b": float("nan"), "a": np.float32(1.5), "c": (1, np.int64(2)), "d": np.array([np.inf])},
    )
    text = (rd.path / "results.json").read_text()
    assert text.startswith('{\n  "a": 1.5,\n  "b": null,\n  "c": [\n    1,')
    assert json.loads(text) == {"a": 1.5, "b": None, "c": [1, 2], "d": [None]}
    with pytest.raises(TypeError, match="not JSON-serialisable"):
        rd.write_json("x.json", {"f": object()})
    assert not (rd.path / "x.json").exists() and _temp_files(rd.path) == []


def test_write_npz_without_pickles(tmp_path):
    rd = RunDir.create(tmp_path / "r")
    rd.write_npz("sub/data.npz", weight=np.eye(3, dtype=np.float32), seed=np.int64(4))
    with np.load(rd.path / "sub" / "data.npz", allow_pickle=False) as z:
        assert z["weight"].dtype == np.float32 and int(z["seed"]) == 4
    with pytest.raises(TypeError, match="dtype object"):
        rd.write_npz("bad.npz", x=np.array([{}, 1], dtype=object))
    assert _temp_files(rd.path) == []


def test_write_csv_columns_and_rows(tmp_path):
    rd = RunDir.create(tmp_path / "r")
    rd.write_csv("cols.csv", {"gen": [0, 1], "best": [0.5, np.float32(0.25)]})
    assert (rd.path / "cols.csv").read_text() == "gen,best\n0,0.5\n1,0.25\n"
    rd.write_csv("rows.csv", [{"a": 1, "b": "x"}, {"a": 2, "c": float("nan")}])
    assert (rd.path / "rows.csv").read_text() == "a,b,c\n1,x,\n2,,nan\n"
    with pytest.raises(ValueError, match="columns differ in length"):
        rd.write_csv("bad.csv", {"a": [1], "b": [1, 2]})


def test_atomic_write_leaves_no_temp_files(tmp_path):
    rd = RunDir.create(tmp_path / "r")
    rd.write_text("notes.txt", "old")
    with pytest.raises(RuntimeError), rd.atomic_path("notes.txt") as tmp:
        tmp.write_text("half-written")
        raise RuntimeError("crash mid-write")
    assert (rd.path / "notes.txt").read_text() == "old"
    for i in range(3):
        rd.write_text("notes.txt", f"v{i}")
    with rd.atomic_path("figures/plot.png") as tmp:
        assert tmp.suffix == ".png" and tmp.parent == rd.path / "figures"
        tmp.write_bytes(b"png")
    assert (rd.path / "notes.txt").read_text() == "v2"
    assert _temp_files(rd.path) == []
    assert sorted(p.name for p in rd.path.rglob("*")) == ["figures", "notes.txt", "plot.png"]


def test_written_files_are_not_private(tmp_path):
    rd = RunDir.create(tmp_path / "r")
    mode = stat.S_IMODE(os.stat(rd.write_text("a.txt", "x")).st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # like open(), not mkstemp's 0600


def test_update_manifest(tmp_path):
    rd = RunDir.create(tmp_path / "r")
    rd.write_json("manifest.json", new_manifest(3, "tiny", "t", ["cpg", "run"]))
    rd.update_manifest(status="complete")
    m = json.loads((rd.path / "manifest.json").read_text())
    assert m["status"] == "complete" and m["experiment"] == {"kind": "tiny", "name": "t", "seed": 3}
    assert m["argv"] == ["cpg", "run"] and set(m["versions"]) >= {"python", "numpy", "taichi"}
    assert {"hostname", "started", "git"} <= set(m)


def test_git_info_outside_git(tmp_path):
    assert git_info(tmp_path) == {"commit": None, "dirty": None}


def test_git_info_of_the_source_tree():
    info = git_info()
    assert info["commit"] is None or len(info["commit"]) == 40
