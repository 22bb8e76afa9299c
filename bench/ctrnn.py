"""CTRNN throughput: network-steps per second, Taichi (1 and 2 CPU threads) vs NumPy reference.

Usage: ``.venv/bin/python bench/ctrnn.py [--nets 10000] [--neurons 6] [--steps 2000]``

Each Taichi case is one ``ctrnn.simulate`` launch in census mode (no trajectory, the
in-kernel summary over the last 500 steps), timed after a warm-up launch that compiles it;
the best of ``--repeats`` is reported. The thread count is fixed by ``ti.init``, so Taichi is
re-initialised per thread count. Wall-clock numbers: note what else ran on the machine.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import taichi as ti

# This file is named like the package: run as a script, its own folder comes first on
# sys.path and would shadow ``ctrnn``. Drop that entry and make sure the repository is there.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

import ctrnn  # noqa: E402

_CASES = {
    "plain, no noise": ctrnn.Settings(variant="plain"),
    "adaptive, no noise": ctrnn.Settings(variant="adaptive"),
    "adaptive + noise 0.05": ctrnn.Settings(variant="adaptive", noise_variance=0.05),
}


def _networks(n_nets: int, n: int):
    rng = np.random.default_rng(0)
    params = ctrnn.Params(
        rng.uniform(-16, 16, (n_nets, n, n)),
        rng.uniform(0.5, 5, (n_nets, n)),
        rng.uniform(-16, 16, (n_nets, n)),
    )
    return params, rng.uniform(-1, 1, (n_nets, n))


def _best_seconds(run, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nets", type=int, default=10_000)
    parser.add_argument("--neurons", type=int, default=6)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--reference-steps", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    params, y0 = _networks(args.nets, args.neurons)
    record = ctrnn.Record(window=0, summary_window=min(500, args.steps))
    rows = []
    for n_threads in args.threads:
        ti.init(arch=ti.cpu, cpu_max_num_threads=n_threads, offline_cache=True, log_level=ti.WARN)
        for case, settings in _CASES.items():
            ctrnn.simulate(params.select(slice(0, 8)), y0[:8], 10, settings, record=ctrnn.Record())
            seconds = _best_seconds(
                lambda s=settings: ctrnn.simulate(params, y0, args.steps, s, record), args.repeats
            )
            rows.append((f"taichi f32, {n_threads} thread(s)", case, args.steps, seconds))
        ti.reset()
    steps = args.reference_steps
    for case, settings in _CASES.items():
        seconds = _best_seconds(
            lambda s=settings: ctrnn.simulate_reference(params, y0, steps, s, ctrnn.NO_TRAJECTORY),
            1,
        )
        rows.append(("numpy f64 reference", case, steps, seconds))
    print(f"{args.nets} networks x {args.neurons} neurons")
    print(f"{'implementation':<26} {'case':<24} {'steps':>6} {'seconds':>8} {'net-steps/s':>12}")
    for name, case, steps, seconds in rows:
        rate = args.nets * steps / seconds
        print(f"{name:<26} {case:<24} {steps:>6} {seconds:>8.3f} {rate:>12.3e}")


if __name__ == "__main__":
    main()
