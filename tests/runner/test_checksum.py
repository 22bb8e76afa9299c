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
# Recorded 2026-12-22 under IEEE arithmetic, the default since issue 22 (runner.taichi_env.
# fast_math): the digest no longer depends on how LLVM's fast math rounds on a CPU. Under
# fast math the same code gave f096e5ff... on this machine's 2-core Xeon, before and after
# issue 23's contact keys (b64519d: their defaults keep the bits), where the 2026-12-18
# digest (8ba77576..., of the previous machine) was not reproduced by the unchanged code.
TABLE2_QUICK_SHA256 = "c38dd66a6e37b5b6e5f4bbd50e59381f3953d8507b37fe4cf2ff99b0130de960"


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
