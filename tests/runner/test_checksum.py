"""The results of ``experiments/table2_quick.toml`` are pinned by a checksum (slow: 35 s
warm on one thread, ``pytest -m slow``).

A refactor must not change a single fitness: the digest below covers every run's best,
mean and standard deviation of fitness and its failure count at every generation
(``generations.csv``, as written: repr-exact floats). A change of the kernels' maths may
move results through float rounding; then the new digest is recorded here, in the same
commit, with the reason.
"""

import csv
import hashlib
from pathlib import Path

import pytest

from runner import cli

ROOT = Path(__file__).resolve().parents[2]
COLUMNS = ("strategy", "run", "generation", "best", "mean", "std", "failed")
# Recorded 2026-12-17 at the piecewise-planar ground's commit (the multi-plane contacts).
TABLE2_QUICK_SHA256 = "a437e6ed08a3abbab4bd7dd2dfdca20deeb1b7966e00b155460acb70f8aacfe4"


def digest(generations_csv: Path) -> str:
    rows = list(csv.DictReader(generations_csv.open()))
    text = "\n".join(",".join(r[k] for k in COLUMNS) for r in rows)
    return hashlib.sha256(text.encode()).hexdigest()


@pytest.mark.slow
def test_table2_quick_fitness_is_bit_identical_to_the_recorded_one(tmp_path):
    out = tmp_path / "t2q"
    argv = ["run", str(ROOT / "experiments/table2_quick.toml"), "--out", str(out), "--quiet"]
    assert cli.main(argv + ["--set", "experiment.threads=1"]) == 0
    assert digest(out / "generations.csv") == TABLE2_QUICK_SHA256
