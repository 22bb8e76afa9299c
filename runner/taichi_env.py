"""Taichi initialisation for the runner: once per process, on the CPU.

Nothing calls ``ti.init`` at import time (docs/architecture.md); the CLI calls
``init_taichi`` before running an experiment.
"""

from __future__ import annotations

import contextlib
import io
import os

_initialised: dict[str, int] = {}
# Taichi's default (100 MB) holds about four bodies' episode kernels: more, and the oldest
# are evicted and compiled again (minutes each). 1 GiB keeps every body, capacity and test.
OFFLINE_CACHE_BYTES = 2**30


def init_taichi(threads: int = 0, quiet: bool = False) -> bool:
    """``ti.init`` on the CPU with the offline kernel cache, f32, IEEE arithmetic unless
    ``TI_FAST_MATH=1`` (``fast_math``), ``compile_options`` and warnings only.

    Args:
        threads: CPU threads for Taichi's parallel loops, 0 = all cores.
        quiet: hide Taichi's banner lines ("[Taichi] version ...", "Starting on").

    Idempotent: a second call (or a process where Taichi is already
    initialised, e.g. by the test fixture) changes nothing. Returns True if
    this call initialised Taichi. Results never depend on the thread count.
    """
    if quiet:
        os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    # deferred: imports Taichi, which prints its banner at import unless told otherwise above
    import taichi as ti
    from taichi.lang import impl

    if _initialised or impl.get_runtime().prog is not None:
        return False
    n = threads or os.cpu_count() or 1
    banner = contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext()
    with banner:
        _init(ti, n)
    _initialised["threads"] = n
    return True


def fast_math() -> bool:
    """Whether kernels compile with fast math. IEEE arithmetic by default (issue 22): the
    results follow the source, so a committed result is the same on every x86-64 CPU;
    ``TI_FAST_MATH=1`` in the environment turns fast math on (``cpg robustness`` replays
    under the other setting that way, in a child process)."""
    return os.environ.get("TI_FAST_MATH", "").strip() not in ("", "0")


def compile_options() -> dict:
    """The ``ti.init`` options that decide how kernels compile and run, for ``cpg`` and the
    benches alike (issue 22; bench/RESULTS.md, "Issue 22, 2026-12-24"):

    - ``fast_math``: the arithmetic (IEEE unless ``TI_FAST_MATH=1``);
    - no advanced IR optimisation: under IEEE arithmetic Taichi's advanced passes change
      no bit of a result but are three quarters of the compile (the simple biped's
      episode kernel: 26 s instead of 103 s, at the same speed);
    - no ``make_cpu_multithreading_loop``: that pass gives each thread at least 512
      iterations of a parallel loop, so a loop over 512 bipeds or fewer (a paper-sized
      population) ran on one thread. Without it the loop is cut into small tasks that
      the threads take in turn; each biped still owns its iteration, so no bit changes.
    """
    return {
        "fast_math": fast_math(),
        "advanced_optimization": False,
        "make_cpu_multithreading_loop": False,
    }


def _init(ti, n: int) -> None:
    ti.init(
        arch=ti.cpu,
        cpu_max_num_threads=n,
        **compile_options(),
        offline_cache=True,
        offline_cache_max_size_of_files=OFFLINE_CACHE_BYTES,
        default_fp=ti.f32,
        log_level=ti.WARN,
    )
