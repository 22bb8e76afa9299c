"""Can ``ti.real_func`` (Taichi 1.7's separately compiled function) take the solver's
repeated call sites? Issue 22 asked to measure it on the solver stages.

The solver inlines ``func_finish_free_row`` (a Cholesky solve per row) at five call sites;
a real function would be compiled once. This probe compiles the pattern that needs, a
real function that takes the state as a template and calls an ordinary ``ti.func`` with
its own arguments, in three variants, each in a fresh process, and checks the result
against the same code as plain ``ti.func``:

- ``leaf``: the real function calls no other function;
- ``calls_func``: it calls a ``ti.func`` with its arguments (as the solver's would);
- ``calls_func_copied``: the same, with the arguments copied to locals first.

    python bench/real_func.py

Results: ``bench/RESULTS.md`` ("Compile").
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import sys
import numpy as np
import taichi as ti

variant, real = sys.argv[1], sys.argv[2] == "1"
ti.init(arch=ti.cpu, offline_cache=False, cpu_max_num_threads=1, log_level=ti.WARN,
        fast_math=False)
F = ti.f64
N_ENVS, N_ROWS, ND = 8, 3, 4


@ti.data_oriented
class State:
    def __init__(self):
        self.a = ti.field(F, (N_ENVS, N_ROWS, ND))
        self.b = ti.field(F, (N_ENVS, N_ROWS, ND))
        self.n = ti.field(ti.i32, N_ENVS)


@ti.func
def func_double(state: ti.template(), i_e, r):
    for k in range(ND):
        state.b[i_e, r, k] = state.a[i_e, r, k] * 2.0 + 1.0


def finish_row(state: ti.template(), i_e: ti.i32, r: ti.i32, c: F) -> ti.i32:
    if ti.static(variant == "calls_func"):
        func_double(state, i_e, r)
    elif ti.static(variant == "calls_func_copied"):
        i_c, r_c = i_e + 0, r + 0
        func_double(state, i_c, r_c)
    else:
        for k in range(ND):
            state.b[i_e, r, k] = state.a[i_e, r, k] * 2.0 + 1.0
    d = c
    for k in range(ND):
        d += state.b[i_e, r, k]
    state.a[i_e, r, 0] = d
    return r + 1


finish_row = (ti.real_func if real else ti.func)(finish_row)


@ti.kernel
def kernel_rows(state: ti.template()):
    for i_e in range(N_ENVS):
        r = 0
        r = finish_row(state, i_e, r, 1.0)
        for _ in range(state.n[i_e]):
            r = finish_row(state, i_e, r, 2.0)
        state.n[i_e] = r


s = State()
s.n.fill(N_ROWS - 1)
kernel_rows(s)
print(repr((s.n.to_numpy().tolist(), float(s.a.to_numpy().sum()))))
"""

VARIANTS = ("leaf", "calls_func", "calls_func_copied")


def _run(script: Path, variant: str, real: bool) -> str:
    cmd = [sys.executable, str(script), variant, "1" if real else "0"]
    env = {**os.environ, "ENABLE_TAICHI_HEADER_PRINT": "0"}
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode < 0:
        return f"killed by signal {-r.returncode}"
    if r.returncode:
        return "error: " + (r.stderr.strip().splitlines() or ["?"])[-1]
    return r.stdout.strip().splitlines()[-1]


def main() -> int:
    print("| variant | ti.func (reference) | ti.real_func | same |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bench-real-func-") as tmp:
        script = Path(tmp) / "child.py"  # Taichi reads kernel source from a file
        script.write_text(CHILD)
        for variant in VARIANTS:
            ref, real = _run(script, variant, False), _run(script, variant, True)
            same = "yes" if ref == real else "**no**"
            print(f"| {variant} | `{ref}` | `{real}` | {same} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
