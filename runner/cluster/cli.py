"""``--scheduler`` of ``cpg run`` / ``cpg resume`` and the scheduler opened before the run
directory is written (``runner.cluster.client``)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from collections.abc import Sequence

from runner.config.loader import Source
from runner.config.schema_execution import SCHEDULER_FORMS, parse_scheduler, with_execution
from runner.execute import print_error
from runner.experiments import EVOLUTION_KINDS

FLAG = "--scheduler"
KEY = "execution.scheduler"


def add_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        FLAG,
        metavar="WHERE",
        help=f"where the GA runs are computed, overriding [execution] scheduler: {SCHEDULER_FORMS}"
        ' ("local", the default: this process; "local:N": N Dask workers on 127.0.0.1; '
        '"tcp://...": an existing Dask scheduler; docs/cluster.md)',
    )


def with_scheduler(cfg, scheduler: str):
    """``cfg`` with ``execution.scheduler`` replaced (ClusterError for a bad value)."""
    from runner.cluster import client as cluster  # deferred: imports Taichi

    try:
        parse_scheduler(scheduler)
    except ValueError as e:
        raise cluster.ClusterError("scheduler", str(e)) from None
    return with_execution(cfg, dataclasses.replace(cfg.execution, scheduler=scheduler))


def _where(key: str, flag: str | None, file: str, overrides: Sequence[str]) -> str:
    """Where the value of ``execution.<key>`` came from, as ``runner.config.loader`` names it."""
    dotted = f"execution.{key}"
    if flag and dotted == KEY:
        return FLAG
    set_keys = [o.partition("=")[0].strip() for o in overrides]
    try:
        with open(file, encoding="utf-8") as f:
            text = f.read()
    except OSError:
        text = ""
    return Source(file, text, set_keys).where(dotted)


def open_or_report(
    stack: contextlib.ExitStack, cfg, flag: str | None, file: str, overrides=(), quiet=False
):
    """``cfg`` with ``--scheduler`` applied and its scheduler opened on ``stack``; None after
    printing the one-line error (the caller exits with status 2, nothing written)."""
    from runner.cluster import client as cluster  # deferred: imports Taichi

    try:
        if flag:
            cfg = with_scheduler(cfg, flag)
        kind = cfg.experiment.kind
        if cfg.execution.distributed and kind not in EVOLUTION_KINDS:
            where = _where("scheduler", flag, file, overrides)
            print_error(f"{where}: warning: {KEY} has no effect on experiment.kind {kind!r} "
                        "(it has no GA runs): it runs here")  # fmt: skip
            return cfg
        stack.enter_context(cluster.session(cfg.execution, quiet=quiet))
    except cluster.ClusterError as e:
        print_error(e.line(_where(e.key, flag, file, overrides)))
        return None
    return cfg
