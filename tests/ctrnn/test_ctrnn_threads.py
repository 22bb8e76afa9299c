"""Thread-count invariance: the same run on 1 and 2 CPU threads gives the same bits."""

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np

_REPO = Path(__file__).resolve().parents[2]

# Run in a fresh interpreter: the thread count is fixed by ti.init, once per process.
_SCRIPT = """
import sys
import numpy as np
import taichi as ti

ti.init(arch=ti.cpu, cpu_max_num_threads=int(sys.argv[1]), offline_cache=True,
        log_level=ti.WARN)
import ctrnn

rng = np.random.default_rng(0)
n_nets, n = 2000, 6
params = ctrnn.Params(rng.uniform(-16, 16, (n_nets, n, n)), rng.uniform(0.5, 5, (n_nets, n)),
                      rng.uniform(-16, 16, (n_nets, n)), net_id=np.arange(n_nets) + 77)
y0 = rng.uniform(-1, 1, (n_nets, n))
settings = ctrnn.Settings(variant="adaptive", noise_variance=0.05, bias_limit=16.0)
record = ctrnn.Record(every=10, summary_window=100)
result = ctrnn.simulate(params, y0, 300, settings, record)
np.savez(sys.argv[2], y=result.y, bias=result.bias, abs_diff=result.summary.abs_diff_sum)
"""


def _run(n_threads: int, tmp_path: Path) -> dict:
    out = tmp_path / f"threads{n_threads}.npz"
    subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(n_threads), str(out)],
        cwd=_REPO,
        check=True,
        capture_output=True,
        timeout=120,
    )
    with np.load(out) as data:
        return {key: data[key] for key in data.files}


def test_one_and_two_threads_give_identical_bits(tmp_path):
    one, two = _run(1, tmp_path), _run(2, tmp_path)
    for key in one:
        assert (
            hashlib.sha256(one[key].tobytes()).digest()
            == hashlib.sha256(two[key].tobytes()).digest()
        ), key
    assert np.all(np.isfinite(one["y"]))
