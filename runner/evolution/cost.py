"""What an evolution will cost, estimated before anything starts (``cpg run``).

An upper bound on the biped-steps (every biped survives every episode; fallen bipeds
end early, so real runs cost less) and the memory the run holds at once: the GA's
genomes, the champions and history kept per generation, one generation's decoded
networks, and the evaluator's fields (``evolution.batch_bipeds`` bipeds). ``check``
refuses a run whose memory cannot fit this machine, naming the key that drives it.
The numbers are estimates from the array shapes, not measurements; they are meant to
catch a typo (``evolution.population = 100000000``) before it allocates, not to plan.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from types import SimpleNamespace

from runner.config.kinds import EVOLUTION_KINDS
from runner.config.schema import steps as steps_of
from runner.config.schema import sweep_points
from runner.evolution import genome

# Biped-steps per second on one thread (bench/physics.py: 44-47 k for the simple biped
# on the 2-core development machine); only to put the step count in hours.
REFERENCE_RATE = 4.5e4
MEMORY_FRACTION = 0.8  # refuse a run that needs more than this share of the RAM
_F64 = 8


@dataclass(frozen=True)
class Cost:
    biped_steps: float
    memory: dict[str, float]  # bytes, by the key that drives each part

    @property
    def memory_bytes(self) -> float:
        return sum(self.memory.values())

    def line(self) -> str:
        hours = self.biped_steps / REFERENCE_RATE / 3600
        took = f"{hours:.2g} h" if hours >= 1 else f"{hours * 60:.2g} min"
        return (
            f"cost: at most {self.biped_steps:.2g} biped-steps (about {took} on one thread "
            f"if every biped walks the whole episode), about "
            f"{self.memory_bytes / 2**30:.2g} GiB of arrays"
        )


def estimate(cfg) -> Cost | None:
    """The cost of an evolution kind's run (None for the other kinds)."""
    if cfg.experiment.kind not in EVOLUTION_KINDS:
        return None
    steps, ga, kept, evaluator = 0.0, 0.0, 0.0, 0.0
    for _, point in sweep_points(cfg):
        evo, n = point.evolution, point.ctrnn.n_neurons
        runs = len(evo.strategies) * evo.runs
        n_steps = steps_of(point.fitness.episode, point.physics.dt)
        if point.experiment.kind == "feedback":  # every controller evolves its own runs
            runs *= len(point.feedback.controllers)
        trials = point.fitness.trials  # every genome's episodes: extra bipeds of a launch
        steps += float(runs) * evo.population * evo.generations * n_steps * trials
        genes = max(
            genome.genome_length(genome.get_strategy(s), n, point.sensors, point.morphology)
            for s in evo.strategies
        )
        # genomes, offspring and their decoded networks (float64 and float32 copies)
        ga = max(ga, float(runs) * evo.population * (3 * genes + 2 * (n * n + 2 * n)) * _F64)
        kept = max(kept, float(runs) * evo.generations * (genes + 8) * _F64)
        # The evaluator allocates its whole capacity, however few bipeds a run has.
        evaluator = max(evaluator, float(evo.batch_bipeds) * _per_biped(point))
    memory = {
        "evolution.population": ga,
        "evolution.generations": kept,
        "evolution.batch_bipeds": evaluator,
    }
    return Cost(steps, memory)


def _per_biped(cfg) -> float:
    """Bytes of one biped's rows of the evaluator's containers (``physics.api.StateFields``,
    ``ctrnn.CTRNNFields``, ``runner.evolution.episode.EpisodeFields``), from the fields
    their constructors declare: they are built for 1 and 2 bipeds with Taichi's field
    constructors replaced by ``_FieldBytes``, so nothing is allocated and no Taichi
    runtime is needed."""
    # deferred: Taichi and the containers below import it (cpg validate must not); mock is
    # only for patching Taichi, and costs 20 ms (asyncio) at every CLI start
    from unittest import mock

    import taichi as ti

    from ctrnn.fields import CTRNNFields
    from physics import api as physics_api
    from physics.contacts import contact_candidates
    from runner.evolution.episode import EpisodeFields
    from runner.evolution.evaluator import build_biped

    model = build_biped(cfg.physics)
    counts = SimpleNamespace(  # what StateFields reads of a ModelFields
        n_bodies=model.n_bodies,
        n_joints=model.n_joints,
        n_dofs=model.n_dofs,
        n_cand=len(contact_candidates(model)[0]),
    )
    sizes = []
    for n_envs in (1, 2):
        rec = _FieldBytes()
        with (
            mock.patch.object(ti, "field", rec.scalar),
            mock.patch.object(ti.Vector, "field", rec.vector),
            mock.patch.object(ti.Matrix, "field", rec.matrix),
        ):
            physics_api.StateFields(counts, n_envs, cfg.physics.max_contacts)
            CTRNNFields(n_envs, model.n_joints)
            EpisodeFields(n_envs, model.n_joints)
        sizes.append(rec.bytes)
    return float(sizes[1] - sizes[0])


class _FieldBytes:
    """Stands in for ``ti.field``, ``ti.Vector.field`` and ``ti.Matrix.field`` while
    containers are built: adds up the bytes of the fields declared, allocates nothing."""

    def __init__(self):
        self.bytes = 0

    def _add(self, entries: int, dtype, shape) -> None:
        import taichi as ti  # deferred: imports Taichi

        size = {ti.f64: 8, ti.i64: 8, ti.u64: 8, ti.f32: 4, ti.i32: 4, ti.u32: 4}[dtype]
        shape = (shape,) if isinstance(shape, int) else tuple(shape or ())
        self.bytes += entries * math.prod(shape) * size

    def scalar(self, dtype, shape=None, **_):
        self._add(1, dtype, shape)

    def vector(self, n, dtype, shape=None, **_):
        self._add(n, dtype, shape)

    def matrix(self, n, m, dtype, shape=None, **_):
        self._add(n * m, dtype, shape)


def machine_memory() -> float | None:
    """Bytes of RAM of this machine, or None where it cannot be read."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def check(source: str, cost: Cost | None, ram: float | None = None) -> list[str]:
    """Error lines for a run that cannot fit the machine's memory (empty if it fits)."""
    ram = machine_memory() if ram is None else ram
    if cost is None or ram is None or cost.memory_bytes <= MEMORY_FRACTION * ram:
        return []
    key = max(cost.memory, key=cost.memory.get)
    return [
        f"{source}: {key}: the run needs about {cost.memory_bytes / 2**30:.3g} GiB of memory, "
        f"more than {MEMORY_FRACTION:.0%} of this machine's {ram / 2**30:.3g} GiB"
    ]
