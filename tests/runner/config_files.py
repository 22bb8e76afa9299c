"""Helpers shared by the config tests: the loader's error lines for a file, and those of a
refused ``cpg run``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from runner.config.loader import ConfigError
from runner.config.schema import load_config


def errors(path: str, overrides=()) -> list[str]:
    """The loader's error lines for ``path`` (it must fail)."""
    with pytest.raises(ConfigError) as e:
        load_config(path, list(overrides))
    return e.value.messages


ROOT = Path(__file__).resolve().parents[2]


def refused_run(out: Path, sets: list[str]) -> list[str]:
    """The error lines of ``cpg run experiments/walker_quick.toml --set ...`` (each of
    ``sets``) into ``out``, which must exit 2 and write nothing."""
    argv = ["run", str(ROOT / "experiments/walker_quick.toml"), "--out", str(out)]
    argv += [a for s in sets for a in ("--set", s)]
    r = subprocess.run([sys.executable, "-m", "runner", *argv], capture_output=True, text=True,
                       cwd=ROOT)  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert not out.exists()
    return [line for line in r.stderr.splitlines() if not line.startswith("[Taichi]")]
