"""Running an experiment in a run directory: the config and manifest first, the results,
timings and status after (``cpg run`` and ``cpg resume`` both end here), and the exit
statuses and error lines of the CLI."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence

from runner.config.loader import ConfigError
from runner.config.schema import Config, dump_config, load_config, table_warnings
from runner.progress import Progress
from runner.rundir import CONFIG, MANIFEST, RESULTS, RunDir, new_manifest, now_iso
from runner.taichi_env import init_taichi

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def print_error(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def load_or_report(path: str, overrides: Sequence[str]) -> Config | None:
    """The validated config, or None after printing every error to stderr; a table the
    experiment's kind does not read is a warning line (``table_warnings``)."""
    try:
        cfg = load_config(path, list(overrides))
    except ConfigError as e:
        for line in e.messages:
            print_error(line)
        return None
    for line in table_warnings(path, cfg, overrides):
        print_error(line)
    return cfg


def execute(
    cfg: Config,
    rundir: RunDir,
    experiment: Callable[..., Mapping],
    argv: Sequence[str],
    quiet: bool = False,
    overrides: Sequence[dict] = (),
) -> int:
    """Run ``experiment`` in ``rundir``: config and manifest first (``overrides``: the
    ``--set`` of the run as data, ``runner.rundir.set_data``), results, timings and
    status after. Returns the exit status."""
    start = time.monotonic()
    rundir.write_text(CONFIG, dump_config(cfg))
    e = cfg.experiment
    rundir.write_json(MANIFEST, new_manifest(e.seed, e.kind, e.name, argv, overrides))
    progress = Progress(quiet=quiet)
    timings: dict[str, object] = {}

    def finish(status: str, **fields: object) -> None:
        timings["phases_s"] = progress.timings
        timings["total_s"] = time.monotonic() - start
        rundir.update_manifest(status=status, finished=now_iso(), timings=timings, **fields)

    try:
        with _sigterm_as_interrupt():
            t0 = time.monotonic()
            init_taichi(e.threads, quiet=quiet)
            timings["taichi_init_s"] = time.monotonic() - t0
            results = experiment(cfg, rundir, progress)
        if results is None:
            results = {}
        if not isinstance(results, Mapping):
            raise TypeError(f"experiment returned {type(results).__name__}, expected a dict")
        rundir.write_json(RESULTS, results)
        from runner.see.recorders import record_after_run  # deferred: imports rerun, matplotlib

        record_after_run(rundir, progress)
    except KeyboardInterrupt:
        finish("interrupted", error="KeyboardInterrupt")
        progress.error(f"cpg: interrupted; partial run in {rundir.path}")
        return EXIT_INTERRUPTED
    except Exception as exc:
        message = f"{type(exc).__name__}: {exc}".splitlines()[0]
        rundir.write_text("error.log", traceback.format_exc())
        finish("failed", error=message)
        progress.error(f"cpg: run failed: {message} (traceback in {rundir.path / 'error.log'})")
        return EXIT_FAILED
    finish("complete")
    progress.log(f"run complete: {rundir.path}")
    return EXIT_OK


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Treat SIGTERM (a scheduler's kill) like Ctrl-C, so the manifest says so.

    SIGINT stays as cpg was started with it. A background job of a non-interactive shell
    (``cpg run ... &`` in a script, nohup or not) starts with SIGINT ignored (POSIX):
    there a Ctrl-C at the terminal reaches the script's whole process group, and the
    ignore keeps it from stopping the background jobs too. Python then raises no
    KeyboardInterrupt, and cpg does not undo that choice either (as Python does not): a
    ``kill -INT`` of such a run does nothing, ``kill PID`` (SIGTERM) stops it the same way
    as Ctrl-C, checkpoint and "Resume with" line included. (From an interactive shell a
    background job starts with SIGINT at its default, and ``kill -INT`` stops it.)"""

    def raise_interrupt(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
