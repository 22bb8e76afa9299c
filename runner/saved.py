"""Readers of what experiments saved in a run directory.

Figures (``cpg figures``) and recordings (``recording.rrd``) are made from these
files only, never by re-running anything. Each reader returns plain Python and
NumPy values, typed back from CSV text where needed, and raises
``MissingData`` (naming the file) when the run directory lacks the data.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

from runner.rundir import MANIFEST, RESULTS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class MissingData(Exception):
    """A run directory lacks the file a figure or recording needs (one line)."""


def kind(path: str | Path) -> str:
    """The ``experiment.kind`` of a run directory (from manifest.json or config.toml)."""
    path = Path(path)
    manifest = path / MANIFEST
    if manifest.is_file():
        k = json.loads(manifest.read_text(encoding="utf-8")).get("experiment", {}).get("kind")
        if k:
            return str(k)
    config = path / "config.toml"
    if config.is_file():
        with open(config, "rb") as f:
            k = tomllib.load(f).get("experiment", {}).get("kind")
        if k:
            return str(k)
    raise MissingData(f"{path}: neither {MANIFEST} nor config.toml names the experiment kind")


def _need(path: Path) -> Path:
    if not path.is_file():
        raise MissingData(f"{path}: missing")
    return path


def npz(path: Path) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` (no pickles)."""
    with np.load(_need(path), allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def _cell(text: str):
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def rows(path: Path) -> list[dict]:
    """A CSV written by ``RunDir.write_csv`` as dicts, cells typed back
    (bool, int, float, else str)."""
    with open(_need(path), newline="", encoding="utf-8") as f:
        return [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(f)]


def results(path: Path) -> dict:
    return json.loads(_need(path / RESULTS).read_text(encoding="utf-8"))


def fig1(path: str | Path) -> tuple[dict, list[dict]]:
    """Fig. 1's ``trajectories.npz`` arrays and ``starts.csv`` rows."""
    path = Path(path)
    return npz(path / "trajectories.npz"), rows(path / "starts.csv")


def fig2(path: str | Path) -> tuple[dict, list[float]]:
    """Fig. 2's ``trajectories.npz`` arrays and the noise variances."""
    data = npz(Path(path) / "trajectories.npz")
    return data, [float(v) for v in data["variances"]]


def census(path: str | Path) -> list[dict]:
    """The census settings with their fractions (``results.json``)."""
    res = results(Path(path))
    if "settings" not in res:
        raise MissingData(f"{Path(path) / RESULTS}: no 'settings'")
    return res["settings"]
