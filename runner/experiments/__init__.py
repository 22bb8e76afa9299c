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

# Keys of a table a kind reads that this kind does not use (always, or when the
# condition holds): a file or --set that gives one gets a warning line saying so
# (runner.config.schema.table_warnings). key -> (condition on the Config, why).
_NETWORK_ONLY = {
    "ctrnn.net_steps": (None, "CTRNN steps per physics step: an episode setting"),
    "ctrnn.bias_range": (
        lambda cfg: not cfg.ctrnn.clip_bias,
        "the biases come from Eq. 2; the range clips them only with ctrnn.clip_bias",
    ),
}
# Every evolution kind: the trials' keys that act only together.
_TRIALS = {
    "fitness.aggregate": (
        lambda cfg: cfg.fitness.trials == 1,
        "fitness.trials = 1: one score per genome, nothing to aggregate",
    ),
    "fitness.quantile": (
        lambda cfg: cfg.fitness.aggregate != "quantile" or cfg.fitness.trials == 1,
        "acts only with fitness.aggregate = 'quantile' and fitness.trials > 1",
    ),
    "perturbation.push_window": (
        lambda cfg: cfg.perturbation.push_impulse == 0,
        "perturbation.push_impulse = 0: no push",
    ),
}
IGNORED: dict[str, dict[str, tuple[Callable[[Any], bool] | None, str]]] = {
    "table2_strategies": dict(_TRIALS),
    "paper_evolution": dict(_TRIALS),
    "walkers_screen": dict(_TRIALS),
    "fig1_initial_conditions": {
        **_NETWORK_ONLY,
        "ctrnn.noise_variance": (None, "Fig. 1 is noise-free; fig2_noise adds the noise"),
    },
    "fig2_noise": {
        **_NETWORK_ONLY,
        "ctrnn.noise_variance": (None, "fig2.variances gives the noise"),
        "fig1.n_initial_states": (
            None,
            "Fig. 2 runs the first fig2.runs_per_variance of Fig. 1's initial states",
        ),
    },
    "feedback": {
        **_TRIALS,
        **{
            f"robustness.{key}": (
                None,
                "the feedback study classes its champions' gaits without robustness replays",
            )
            for key in ("trials", "noise_variance", "robust_walkers", "seed")  # not champion
        },
        **{
            key: (
                lambda cfg: "surface" not in cfg.feedback.controllers,
                "only the 'surface' controller of feedback.controllers has a surface-driven coef",
            )
            for key in ("sensors.coef_slope_gain", "sensors.evolve_coef_gain")
        },
    },
    "modulation": {
        "experiment.seed": (None, "replays of committed champions: nothing is drawn"),
        "experiment.profile": (
            None,
            "the champion files bring their resolved configs; no profile is laid over them",
        ),
    },
    "oscillation_census": {
        "ctrnn.net_steps": _NETWORK_ONLY["ctrnn.net_steps"],
        "ctrnn.noise_variance": (None, "the census is noise-free"),
        "ctrnn.tau_range": (None, "each census.settings entry gives its tau_range"),
        "ctrnn.n_neurons": (None, "each census.settings entry gives its n_neurons"),
    },
}


def ignored_keys(kind: str, cfg) -> dict[str, str]:
    """The keys ``kind`` does not use under ``cfg``, with why (``IGNORED``)."""
    return {
        key: why
        for key, (applies, why) in IGNORED.get(kind, {}).items()
        if applies is None or applies(cfg)
    }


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
