"""The experiment kinds: the valid ``experiment.kind`` values and what the config knows of
each (whether it takes a sweep, evolves controllers, runs episodes; the tables it reads).

Declared here, in the config package, because the loader checks ``experiment.kind`` and
the cross-table checks of ``runner.config.schema`` depend on the kind, and the config must
not import the experiments it configures. ``runner.experiments`` imports this registry and
resolves an entry (``"module:function"``, imported only when that kind runs) into its run
function; a callable entry is accepted too (tests register one with
``monkeypatch.setitem``, which then is a valid ``experiment.kind``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

EXPERIMENTS: dict[str, str | Callable[[Any, Any, Any], dict]] = {
    "fig1_initial_conditions": "runner.experiments.fig1:run",
    "fig2_noise": "runner.experiments.fig2:run",
    "oscillation_census": "runner.experiments.census:run",
    "table2_strategies": "runner.experiments.table2:run",
    "paper_evolution": "runner.experiments.paper:run",
    "walkers_screen": "runner.experiments.screen:run",
    "modulation": "runner.experiments.modulation:run",
    "feedback": "runner.experiments.feedback:run",
}

# Kinds that take a sweep (a list of values where one is expected; runner.config.sweep):
# they run every point (runner.evolution.sweep). The others run one configuration.
SWEEP_KINDS: tuple[str, ...] = ("paper_evolution", "walkers_screen")
# Kinds that evolve controllers for a body: one CTRNN neuron per actuated joint.
EVOLUTION_KINDS: tuple[str, ...] = (
    "table2_strategies", "paper_evolution", "walkers_screen", "feedback",
)  # fmt: skip
# The config tables each kind reads (besides [experiment]); a file's other tables have no
# effect on it, and loading says so (runner.config.schema.table_warnings).
# [execution] says where the GA runs are computed (runner/cluster/client.py).
EVOLUTION_TABLES = (
    "ctrnn", "census", "physics", "evolution", "fitness", "coupling", "analysis", "sensors",
    "morphology", "perturbation", "robustness", "execution",
)  # fmt: skip
TABLES: dict[str, tuple[str, ...]] = {
    "fig1_initial_conditions": ("ctrnn", "fig1"),
    "fig2_noise": ("ctrnn", "fig1", "fig2"),
    "oscillation_census": ("ctrnn", "census"),
    "table2_strategies": EVOLUTION_TABLES,
    "paper_evolution": EVOLUTION_TABLES,
    "walkers_screen": EVOLUTION_TABLES,
    "modulation": ("modulation",),  # the champions bring their own configs
    "feedback": EVOLUTION_TABLES + ("feedback",),
}
# A key of a table a kind reads that has no effect on some kinds, or under some values of
# other keys, says so where it is declared (``no_effect`` in its field's metadata,
# runner.config.no_effect); a file or --set that gives it then gets a warning line.

# Kinds that run episodes of a body (where a coef schedule acts).
EPISODE_KINDS: tuple[str, ...] = EVOLUTION_KINDS + ("modulation",)
