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
# Recorded 2026-12-18 with issue 21's kernel (the per-biped mass scale, push and motor
# factors of a trial's draw): at their defaults they multiply by 1 and add nothing, yet under
# fast math the compiled arithmetic moves the last bits (relative 1e-9 in the first row).
# This digest is of the 2-core Xeon of the development machine: the previous one
# (a437e6ed..., 2026-12-17) was not reproduced there by the unchanged code either
# (dc427e71...), as fast math rounds by the CPU (bench/RESULTS.md, "Compile").
TABLE2_QUICK_SHA256 = "8ba7757697a811032fedc58b4392d587058e06925101afec9bfe0a678275baef"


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
