"""The experiment registry: ``experiment.kind`` -> run function.

An experiment is a function ``run(config, rundir, progress) -> dict``:

- ``config``: the validated ``runner.config.schema.Config``;
- ``rundir``: the ``runner.rundir.RunDir`` to write its data into (atomic
  ``write_npz``/``write_csv``/``write_json``/``write_text``);
- ``progress``: the ``runner.progress.Progress`` reporter; each
  ``progress.task(...)`` / ``progress.phase(...)`` is timed into the manifest;
- returns the content of ``results.json`` (JSON-able: numbers, strings,
  lists, dicts; NumPy scalars/arrays and NaN are accepted).

The CLI writes ``config.toml`` and ``manifest.json`` before calling it, and
``results.json`` and the timings after. Taichi is already initialised.

Entries are ``"module:function"`` strings, imported only when that kind runs,
so a broken or slow-to-import experiment does not affect the others; a
callable is accepted too (tests register one with ``monkeypatch.setitem``).
The registry and the kinds' tables are declared in ``runner.config.kinds`` (the config
checks ``experiment.kind`` against its keys, and must not import the experiments).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from runner.config.kinds import (  # noqa: F401 (re-exported)
    EPISODE_KINDS,
    EVOLUTION_KINDS,
    EVOLUTION_TABLES,
    EXPERIMENTS,
    SWEEP_KINDS,
    TABLES,
)

Experiment = Callable[[Any, Any, Any], dict]


def resolve(kind: str) -> Experiment:
    """The run function registered for ``kind`` (imports it if needed).

    Raises KeyError for an unknown kind (the config loader rejects those first)
    and ImportError/AttributeError when the module or function is missing.
    """
    entry = EXPERIMENTS[kind]
    if callable(entry):
        return entry
    module, _, name = entry.partition(":")
    return getattr(importlib.import_module(module), name or "run")
