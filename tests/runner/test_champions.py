"""The committed champions (experiments/champions/*.toml) are robust walkers: the walkers
(``*_walker.toml``) walk in at least ``FLOOR`` of ``TRIALS`` replays under held-out node
noise of variance ``NOISE``, under the default IEEE arithmetic and under fast math
(``TI_FAST_MATH=1``).

A test of a chaotic outcome asks "k of n perturbed replays walk", never "these bits": a
walker that walks at one float rounding only is a trajectory, not a gait (issue 21), and
a change of the kernels or of the CPU moves the rounding. Each file is a champion's
decoded network plus the resolved config it evolved under (``cpg champion``); its replays
are ``runner.measure.robustness``'s (held-out draws, side by side in one batch, every
gait classed by ``runner.measure.gait``). The fast-math replays run in a subprocess
started with the session (``tests/warm.py``: Taichi compiles the kernel again with it).
The simple-biped champions share one compiled kernel; the complete biped's is another,
larger compile, so its check is marked ``slow``. The champions kept as the inputs of a
study that are no walkers say so by name (``*_lunger``, ``*_climber``) and are not tested
here; among them the modulation study's ramp controller, a walker of the deterministic
evaluation under fast math only, for which no robust replacement evolved (issue 21).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from runner.evolution import champions
from runner.evolution.episode import END_LOW, END_TIME
from runner.measure import robustness
from tests import warm

CHAMPIONS = sorted(
    (Path(__file__).resolve().parents[2] / "experiments" / "champions").glob("*.toml")
)
FLOOR, TRIALS, NOISE = 12, 16, 1e-4  # issue 21: at least 12 of 16 walk at variance 1e-4
SEED = 0  # of the held-out draws (robustness.seed's default)


def _complete(path: Path) -> bool:
    return 'biped = "complete"' in path.read_text()


WALKERS = [p for p in CHAMPIONS if p.stem.endswith("_walker")]
SIMPLE_WALKERS = [p for p in WALKERS if not _complete(p)]


def walkers_of(path: Path) -> int:
    """Walkers among the champion's TRIALS replays at node noise NOISE (this process's
    fast-math setting)."""
    cfg, champ, _ = champions.load_champion_file(path)
    evaluator = champions.make_evaluator(cfg)
    (row,) = robustness.measure(cfg, champ, evaluator, [("noise", NOISE)], TRIALS, SEED)
    return row["walkers"]


def main() -> int:
    """``python -m tests.runner.test_champions``: the simple walkers' counts as JSON (the
    fast-math job runs it with ``TI_FAST_MATH=1``)."""
    from runner.taichi_env import init_taichi

    init_taichi(quiet=True)
    print(json.dumps({p.stem: walkers_of(p) for p in SIMPLE_WALKERS}))
    return 0


_FAST = "champions-fast-math"
warm.job(_FAST, [sys.executable, "-m", "tests.runner.test_champions"],
         warm.node(__file__, "test_committed_walker_is_robust_under_fast_math"),
         env={"TI_FAST_MATH": "1"})  # fmt: skip


def _param(p: Path):
    return pytest.param(p, marks=pytest.mark.slow) if _complete(p) else p


@pytest.mark.parametrize("path", [_param(p) for p in WALKERS], ids=[p.stem for p in WALKERS])
def test_committed_walker_is_robust(path):
    walkers = walkers_of(path)
    assert walkers >= FLOOR, f"{path.stem}: {walkers} of {TRIALS} replays walk at {NOISE:g}"


@pytest.mark.parametrize("path", SIMPLE_WALKERS, ids=[p.stem for p in SIMPLE_WALKERS])
def test_committed_walker_is_robust_under_fast_math(path):
    counts = json.loads(warm.output(_FAST).strip().splitlines()[-1])
    walkers = counts[path.stem]
    assert walkers >= FLOOR, (
        f"{path.stem}: {walkers} of {TRIALS} fast-math replays walk at {NOISE:g}"
    )


def test_every_committed_champion_says_what_it_is():
    """A file is a walker (held to the floor here) or, by its name, a study input that is
    none: a lunger or a climber."""
    others = [p.name for p in CHAMPIONS if not p.stem.endswith(("_walker", "_lunger", "_climber"))]
    assert not others


def test_there_are_walker_champions_for_flat_slope_and_complete():
    kinds = set()
    for p in WALKERS:
        physics = champions.load_champion_file(p)[0].physics
        kinds.add("complete" if _complete(p) else "slope" if physics.slope_deg == 8.6 else "flat")
    assert kinds >= {"flat", "slope", "complete"}


def test_at_rest_the_servo_stand_mapping_holds_the_standing_pose():
    """A network at rest (zero weights and biases: every output 1/2) under the walkable
    profile's body: the servo's targets are mid-range (hips flexed 52 deg, knees -67 deg),
    so the biped sinks out of the band at once; servo_stand's are the standing pose, so it
    stands the whole episode where it started. (The evaluator of the flat walker's config:
    the same compiled kernel.)"""
    cfg, _, _ = champions.load_champion_file(CHAMPIONS[0].parent / "fig6_flat_walker.toml")
    n = cfg.ctrnn.n_neurons
    rest = (np.zeros((1, n, n)), np.ones((1, n)), np.zeros((1, n)), np.zeros(1, dtype=int))
    ended = {}
    for mapping in ("servo", "servo_stand"):
        c = dataclasses.replace(cfg, coupling=dataclasses.replace(cfg.coupling, mapping=mapping))
        evaluator = champions.make_evaluator(c)
        evaluator.configure(c)
        result = evaluator.evaluate(*rest)
        ended[mapping] = (int(result["ended"][0]), int(result["steps"][0]))
        assert abs(result["distance"][0]) < 0.05, mapping
    assert ended["servo"][0] == END_LOW and ended["servo"][1] < 50
    assert ended["servo_stand"] == (END_TIME, 800)


if __name__ == "__main__":
    sys.exit(main())
