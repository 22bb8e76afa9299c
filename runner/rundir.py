"""Run directories: atomic file writes and the run manifest.

A run directory holds everything needed to trace a result back to what made
it: ``config.toml`` (resolved), ``manifest.json`` (versions, seed, git commit,
command line, host, timings, status) and ``results.json``, plus whatever the
experiment writes. Every write goes to a temp file in the same directory,
is fsynced and then renamed over the target (``os.replace``), so a crash never
leaves a half-written file under the real name.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as _dt
import io
import json
import math
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from runner.config.loader import parse_override

MANIFEST = "manifest.json"
CONFIG = "config.toml"
RESULTS = "results.json"

_SOURCE_ROOT = Path(__file__).resolve().parent.parent
_PACKAGES = ("taichi", "numpy", "rerun-sdk", "matplotlib")


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# mkstemp creates 0600 files; results should get the usual permissions.
_FILE_MODE = 0o666 & ~_current_umask()


class RunDirError(Exception):
    """A run directory that cannot be used (one-line message)."""


def default_path(name: str, now: _dt.datetime | None = None, root: str | Path = "runs") -> Path:
    """``runs/<name>-YYYYMMDD-HHMMSS`` (local time)."""
    now = now or _dt.datetime.now()
    return Path(root) / f"{name}-{now:%Y%m%d-%H%M%S}"


class RunDir:
    """A run directory. Paths given to the write methods are relative to it
    (sub-directories such as ``figures/`` are created as needed).

    Attributes:
        path: the directory.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @classmethod
    def create(cls, path: str | Path, force: bool = False) -> RunDir:
        """Create (or, with ``force``, empty and reuse) a run directory.

        Raises RunDirError if it exists and is not empty and ``force`` is off,
        or if it is not a directory.
        """
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise RunDirError(f"{path}: exists and is not a directory")
        if path.is_dir() and any(path.iterdir()):
            if not force:
                raise RunDirError(
                    f"{path}: run directory exists and is not empty (use --force to replace it)"
                )
            here = Path.cwd().resolve()
            target = path.resolve()
            if target == here or target in here.parents or target == _SOURCE_ROOT:
                raise RunDirError(f"{path}: refusing to --force the current or source directory")
            for child in path.iterdir():
                if child.is_dir() and not child.is_symlink():
                    shutil.rmtree(child)
                else:
                    child.unlink()
        path.mkdir(parents=True, exist_ok=True)
        return cls(path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    def file(self, name: str | Path) -> Path:
        """The path of ``name`` inside the run directory (parents created)."""
        target = self.path / name
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    @contextlib.contextmanager
    def atomic_path(self, name: str | Path) -> Iterator[Path]:
        """A temp path to write ``name`` through; renamed into place on success.

        For writers that want a filename (``fig.savefig(tmp)``): the temp name
        keeps the suffix, so format detection by extension still works.
        """
        target = self.file(name)
        fd, tmp = tempfile.mkstemp(
            dir=target.parent, prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}"
        )
        os.close(fd)
        tmp_path = Path(tmp)
        os.chmod(tmp_path, _FILE_MODE)
        try:
            yield tmp_path
            with open(tmp_path, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp_path, target)
        except BaseException:
            tmp_path.unlink(missing_ok=True)
            raise
        _fsync_dir(target.parent)

    def write_bytes(self, name: str | Path, data: bytes) -> Path:
        """Write ``data`` atomically; returns the final path."""
        with self.atomic_path(name) as tmp:
            tmp.write_bytes(data)
        return self.path / name

    def write_text(self, name: str | Path, text: str) -> Path:
        """Write UTF-8 ``text`` atomically."""
        return self.write_bytes(name, text.encode("utf-8"))

    def write_json(self, name: str | Path, obj: Any) -> Path:
        """Write ``obj`` as JSON (sorted keys, indent 2). NaN/inf become null;
        NumPy scalars and arrays, tuples and paths are converted."""
        text = json.dumps(to_jsonable(obj), sort_keys=True, indent=2, allow_nan=False)
        return self.write_text(name, text + "\n")

    def write_npz(self, name: str | Path, **arrays: Any) -> Path:
        """Write arrays to ``.npz`` (uncompressed). Object arrays are refused,
        so the file never needs ``allow_pickle`` to be read."""
        converted = {}
        for key, value in arrays.items():
            a = np.asarray(value)
            if a.dtype.hasobject:
                raise TypeError(f"write_npz {name}: array {key!r} has dtype object (no pickles)")
            converted[key] = a
        buf = io.BytesIO()
        np.savez(buf, allow_pickle=False, **converted)
        return self.write_bytes(name, buf.getvalue())

    def write_csv(
        self, name: str | Path, data: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]]
    ) -> Path:
        """Write a CSV with a header row, from a dict of equal-length columns
        or a list of dicts (columns in first-seen key order)."""
        if isinstance(data, Mapping):
            header = list(data)
            lengths = {k: len(v) for k, v in data.items()}
            if len(set(lengths.values())) > 1:
                raise ValueError(f"write_csv {name}: columns differ in length: {lengths}")
            n = next(iter(lengths.values()), 0)
            rows = [[_csv_cell(data[k][i]) for k in header] for i in range(n)]
        else:
            header = []
            for row in data:
                header.extend(k for k in row if k not in header)
            rows = [[_csv_cell(row.get(k, "")) for k in header] for row in data]
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)
        return self.write_text(name, buf.getvalue())

    # -- manifest ---------------------------------------------------------

    def update_manifest(self, **fields: Any) -> dict:
        """Merge ``fields`` into ``manifest.json`` and rewrite it atomically."""
        path = self.path / MANIFEST
        manifest = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
        manifest.update(fields)
        self.write_json(MANIFEST, manifest)
        return manifest


def _csv_cell(v: Any) -> Any:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, np.generic):
        return v.item()
    return v


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def to_jsonable(obj: Any) -> Any:
    """``obj`` with NaN/inf -> None, NumPy -> Python, tuples -> lists."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__} {obj!r}")


# ---------------------------------------------------------------------------
# Provenance.


def package_versions() -> dict[str, str | None]:
    """Versions of the packages that shape results, plus Python's."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def git_info(root: Path = _SOURCE_ROOT) -> dict[str, Any]:
    """``{"commit": sha or None, "dirty": bool or None}`` of the source tree.

    ``dirty`` looks at tracked files only. Never raises (no git, not a repo).
    """

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(
                ["git", "-C", str(root), *args],
                capture_output=True,
                text=True,
                timeout=10,
                check=True,
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip()

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None}
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).astimezone().isoformat(timespec="seconds")


def new_manifest(
    seed: int,
    kind: str,
    name: str,
    argv: Sequence[str] | None = None,
    overrides: Sequence[dict] = (),
) -> dict:
    """The manifest written before any work (status ``running``); ``overrides``: the
    run's ``--set`` as data, ``[{"key": dotted, "value": value}]`` (``set_data``)."""
    return {
        "status": "running",
        "experiment": {"kind": kind, "name": name, "seed": seed},
        "versions": package_versions(),
        "git": git_info(),
        "argv": list(sys.argv if argv is None else argv),
        "overrides": [dict(o) for o in overrides],
        "cwd": os.getcwd(),
        "hostname": socket.gethostname(),
        "platform": platform.platform(),
        "started": now_iso(),
    }


def set_data(sets: Sequence[str]) -> list[dict]:
    """``--set key=value`` strings as ``[{"key": dotted, "value": value}]`` (TOML values
    parsed; the loader has already refused malformed ones)."""
    out = []
    for text in sets:
        _, dotted, value = parse_override(text)
        out.append({"key": dotted, "value": value})
    return out
