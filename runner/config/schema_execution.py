"""The ``[execution]`` table: where an evolution's GA runs are computed (docs/cluster.md).

``scheduler`` is one of

- ``"local"`` (the default): this process, every run of a point batched into one kernel
  launch per generation (``runner.evolution.evolve``), as without Dask;
- ``"local:N"``: a Dask ``LocalCluster`` of N worker processes started for the run, one
  Taichi thread each, everything bound to 127.0.0.1;
- ``"tcp://HOST:PORT"``: an existing Dask scheduler (a ``dask scheduler`` or a
  ``SLURMCluster``'s) whose workers share the run directory's filesystem.

How a run is computed never changes what it computes: a GA run's results depend only on
its config and seed. So ``Config`` compares equal whatever this table says (a run
interrupted on a cluster resumes in-process and the other way round), and ``cpg run`` /
``cpg resume --scheduler`` override it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from runner.config.loader import meta

LOCAL = "local"
_LOCAL_N = re.compile(r"^local:(\d+)$")
_TCP = re.compile(r"^tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
SCHEDULER_FORMS = '"local", "local:N" (N >= 1 worker processes) or "tcp://HOST:PORT"'


def parse_scheduler(text: str) -> tuple[str, int | str]:
    """``("local", 0)``, ``("local", N)`` or ``("tcp", "tcp://HOST:PORT")``; ValueError with
    the message for anything else."""
    if text == LOCAL:
        return "local", 0
    m = _LOCAL_N.match(text)
    if m:
        n = int(m.group(1))
        if n < 1:
            raise ValueError(f"{text!r} has no workers: local:N needs N >= 1")
        return "local", n
    m = _TCP.match(text)
    if m and 0 < int(m.group(2)) < 65536:
        return "tcp", text
    raise ValueError(f"must be {SCHEDULER_FORMS}, got {text!r}")


@dataclass(frozen=True)
class Execution:
    """Where the GA runs are computed; never what they compute."""

    scheduler: str = field(
        default=LOCAL,
        metadata=meta(
            doc='"local" (this process), "local:N" (a LocalCluster of N workers on '
            '127.0.0.1) or "tcp://HOST:PORT" (an existing Dask scheduler)'
        ),
    )
    dashboard: bool = field(
        default=False,
        metadata=meta(
            doc="serve the Dask dashboard of a local:N cluster on 127.0.0.1 (needs bokeh; "
            "an existing scheduler's own dashboard is printed when it has one)"
        ),
    )
    connect_timeout: float = field(
        default=10.0,
        metadata=meta(doc="how long to wait for the scheduler to answer", unit="s", gt=0),
    )

    def check(self) -> list[tuple[str, str]]:
        try:
            parse_scheduler(self.scheduler)
        except ValueError as e:
            return [("scheduler", str(e))]
        return []

    @property
    def distributed(self) -> bool:
        """Whether the runs go to Dask workers (anything but "local")."""
        return self.scheduler != LOCAL


def with_execution(cfg, execution: Execution):
    """``cfg`` with another ``[execution]`` table (its sweep kept)."""
    import dataclasses

    new = dataclasses.replace(cfg, execution=execution)
    object.__setattr__(new, "sweep", cfg.sweep)  # not an init field: replace drops it
    return new


def without_execution(cfg):
    """``cfg`` with ``[execution]`` at its defaults: what its runs compute, as a checkpoint
    records it (the same bits whether the runs were computed here or on Dask)."""
    return cfg if cfg.execution == Execution() else with_execution(cfg, Execution())
