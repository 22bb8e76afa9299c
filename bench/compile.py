"""Cold compile time and speed of the fused episode kernel under Taichi compile options.

Each (body, option set) runs in two fresh processes on one empty offline cache: the first
compiles (cold), the second loads what the first wrote (warm). A row reports:

- ``compile_s``: in the first, the first ``Evaluator.evaluate`` of one network (compile +
  1 episode) less a second one of one network; ``load_s``: the same in the second (the
  load of the cached kernel);
- ``steps_per_s``: biped-steps/s of ``--n`` copies of a committed walker champion (simple,
  complete: all survive the whole episode) or ``--n`` random networks (chain), warm;
- ``fitness_sha``: SHA-256 of those networks' fitness bits (equal rows compute the same).

An option set is applied on top of what ``cpg`` compiles with
(``runner.taichi_env.compile_options``: IEEE arithmetic unless ``TI_FAST_MATH=1``, no
advanced IR optimisation); ``fast_math`` and ``adv`` turn those on.

Usage::

    python bench/compile.py                       # simple biped, every option set
    python bench/compile.py --bodies simple,chain --options default,adv --n 100

The chain body is the tests' (``tests/bodies.py``). Results: ``bench/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

OPTIONS = {  # on top of what cpg compiles with (runner.taichi_env.compile_options)
    "default": {},
    "fast_math": {"fast_math": True},
    "adv": {"advanced_optimization": True},  # Taichi's default, cpg's until issue 22
    "adv_no_cfg_opt": {"advanced_optimization": True, "cfg_optimization": False},
    "llvm_o0": {"opt_level": 0},
    "no_loop_cache": {"cache_loop_invariant_global_vars": False},
    "one_compile_thread": {"num_compile_threads": 1},
}
CHAMPIONS = {  # bodies whose speed batch is a committed walker, tiled
    "simple": ROOT / "experiments" / "champions" / "fig6_flat_walker.toml",
    "complete": ROOT / "experiments" / "champions" / "fig8_complete_walker.toml",
}
CONFIGS = {  # the others: random networks of this config
    "chain": (
        ROOT / "experiments" / "fig6_flat.toml",
        ["physics.biped=chain", "ctrnn.n_neurons=2", "fitness.height_lo=0.8"],
    ),
}


def _child(body: str, option: str, cache: str, n: int, threads: int) -> dict:
    import numpy as np
    import taichi as ti

    from runner.taichi_env import compile_options

    options = {**compile_options(), **OPTIONS[option]}
    ti.init(arch=ti.cpu, offline_cache=True, offline_cache_file_path=cache,
            cpu_max_num_threads=threads, default_fp=ti.f32, log_level=ti.WARN,
            **options)  # fmt: skip
    import tests.bodies  # noqa: F401 (the chain body)
    from runner.config.schema import load_config
    from runner.evolution.champions import load_champion_file
    from runner.evolution.evaluator import Evaluator
    from runner.evolution.genome import STRATEGIES

    rng = np.random.default_rng(0)
    if body in CHAMPIONS:  # every biped walks the whole episode
        cfg, champ, _ = load_champion_file(CHAMPIONS[body])
        cfg = replace(cfg, evolution=replace(cfg.evolution, batch_bipeds=128))

        def nets(k):
            tile = [np.repeat(a[None], k, 0) for a in (champ.weight, champ.tau, champ.bias0)]
            return (*tile, np.full(k, int(STRATEGIES[champ.strategy].adapts), np.int32))
    else:
        path, sets = CONFIGS[body]
        cfg = load_config(path, [*sets, "evolution.batch_bipeds=128"])
        nj = cfg.ctrnn.n_neurons

        def nets(k):
            w = rng.uniform(-16, 16, (k, nj, nj))
            tau = rng.uniform(1, 2, (k, nj))
            b = rng.uniform(-4, 4, (k, nj))
            return w, tau, b, np.ones(k, np.int32)

    t0 = time.perf_counter()
    ev = Evaluator(cfg, 128)
    one = nets(1)
    ev.evaluate(*one)
    first = time.perf_counter() - t0
    t1 = time.perf_counter()
    ev.evaluate(*one)
    warm_one = time.perf_counter() - t1
    batch = nets(n)
    t2 = time.perf_counter()
    res = ev.evaluate(*batch)
    dt = time.perf_counter() - t2
    steps = int(np.sum(res["steps"]))
    fitness = np.ascontiguousarray(res["distance"], dtype=np.float64)
    return {
        "body": body,
        "option": option,
        "threads": threads,
        "compile_s": round(first - warm_one, 2),
        "steps_per_s": round(steps / dt),
        "biped_steps": steps,
        "fitness_sha": hashlib.sha256(fitness.tobytes()).hexdigest()[:12],
    }


def _measure(body: str, option: str, n: int, threads: int) -> str | None:
    """Two children on one empty offline cache: the first compiles (and writes the cache at
    its exit), the second loads; one JSON row, or None (printed why) if one failed."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ENABLE_TAICHI_HEADER_PRINT": "0"}
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-compile-") as cache:
        for _ in range(2):
            cmd = [sys.executable, __file__, "--child", body, option, cache, "--n", str(n),
                   "--threads", str(threads)]  # fmt: skip
            r = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if r.returncode:
                print(f"{body} {option}: failed\n{r.stderr[-2000:]}", file=sys.stderr)
                return None
            rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
    cold, warm = rows
    if warm["fitness_sha"] != cold["fitness_sha"]:
        print(f"{body} {option}: the cached kernel computes other bits", file=sys.stderr)
    cold["load_s"] = warm.pop("compile_s")
    cold["steps_per_s"] = max(cold["steps_per_s"], warm["steps_per_s"])
    return json.dumps(cold)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bodies", default="simple")
    ap.add_argument("--options", default=",".join(OPTIONS))
    ap.add_argument("--n", type=int, default=100, help="networks in the speed batch")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--child", nargs=3, metavar=("BODY", "OPTION", "CACHE"), help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help="append the rows as JSON lines here")
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(_child(*a.child, a.n, a.threads)))
        return 0
    for body in a.bodies.split(","):
        for option in a.options.split(","):
            row = _measure(body, option, a.n, a.threads)
            if row is None:
                continue
            print(row, flush=True)
            if a.out:
                with a.out.open("a") as f:
                    f.write(row + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
