"""Fixtures shared by the runner tests."""

from __future__ import annotations

import textwrap

import pytest


@pytest.fixture
def write(tmp_path, monkeypatch):
    """Write a TOML file in a temp cwd; returns its (relative) name."""
    monkeypatch.chdir(tmp_path)

    def _write(text: str, name: str = "walk.toml") -> str:
        (tmp_path / name).write_text(textwrap.dedent(text))
        return name

    return _write
