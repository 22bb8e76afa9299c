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


# ---------------------------------------------------------------------------
# Evolution studies (runner.evolution.evolve: generations.csv, champions.npz).

GENERATIONS_CSV = "generations.csv"
CHAMPIONS = "champions.npz"


def has_evolution(path: str | Path) -> bool:
    return (Path(path) / GENERATIONS_CSV).is_file()


def evolution_curves(path: str | Path, by: str = "strategy") -> dict:
    """Per value of column ``by`` (``strategy``, or ``coef`` in a sweep), the
    best and population-average fitness ``{"best": [runs, gens], "mean": [runs,
    gens]}`` from ``generations.csv``; generations a run has not reached are NaN.
    Groups keep their first-seen order."""
    table = rows(Path(path) / GENERATIONS_CSV)
    if table and by not in table[0]:
        raise MissingData(f"{Path(path) / GENERATIONS_CSV}: no column {by!r}")
    groups: dict = {}
    for r in table:
        groups.setdefault(r[by], {}).setdefault(r["run"], {})[int(r["generation"])] = r
    out = {}
    for key, runs in groups.items():
        n_gen = 1 + max(g for per_run in runs.values() for g in per_run)
        best = np.full((len(runs), n_gen), np.nan)
        mean = np.full((len(runs), n_gen), np.nan)
        for i, run in enumerate(sorted(runs)):
            for g, r in runs[run].items():
                best[i, g], mean[i, g] = float(r["best"]), float(r["mean"])
        out[key] = {"best": best, "mean": mean, "runs": sorted(runs)}
    return out


def champions(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """``champions.npz`` by run (``<strategy>_<replicate:03d>``): its arrays
    without that prefix (``final_genome``, ``final_weight``, ``final_tau``,
    ``final_bias0``, ``generation_*``, ``generation_fitness``, ``seed``)."""
    arrays = npz(Path(path) / CHAMPIONS)
    out: dict[str, dict[str, np.ndarray]] = {}
    for key, value in arrays.items():
        parts = key.split("_")
        # The run name ends at its 3-digit replicate number (strategy names have '_').
        cut = next((i for i, p in enumerate(parts) if len(p) == 3 and p.isdigit()), None)
        if cut is None:
            continue
        out.setdefault("_".join(parts[: cut + 1]), {})["_".join(parts[cut + 1 :])] = value
    return out
