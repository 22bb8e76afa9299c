"""SLURM workers for ``--scheduler tcp://...`` through dask-jobqueue (docs/cluster.md).

A cluster file (``experiments/cluster/slurm_example.toml``) has one ``[slurm]`` table:
the jobs, their cores, memory and walltime, the Python of the project's virtualenv and
where the workers find the Taichi offline cache. ``job_kwargs`` turns it into the
arguments of ``dask_jobqueue.SLURMCluster`` / ``SLURMJob``: one worker process per core,
one thread each, ``--preload runner.cluster.worker`` (Taichi initialised when the
worker starts), ``TI_OFFLINE_CACHE_FILE_PATH`` exported for the workers.

- ``cpg cluster-script FILE``: the job script dask-jobqueue would submit (``sbatch``),
  printed without SLURM and without starting anything;
- ``make_cluster(FILE)``: the ``SLURMCluster`` (its scheduler in this process, on
  ``scheduler_host:scheduler_port``) scaled to ``jobs``; ``cpg run ... --scheduler`` its
  ``scheduler_address``.

dask-jobqueue is the optional extra ``cluster`` (``pip install -e '.[cluster]'``); without
it both say so in one line (exit status 2).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

from runner.config import loader
from runner.config.loader import ConfigError, meta
from runner.execute import EXIT_OK, EXIT_USAGE, print_error

PLACEHOLDER = "tcp://SCHEDULER:8786"  # the scheduler address of a printed job script


@dataclass(frozen=True)
class Slurm:
    """SLURM jobs of Dask workers (dask-jobqueue's ``SLURMCluster``)."""

    jobs: int = field(default=1, metadata=meta(doc="SLURM jobs to start (make_cluster)", ge=1))
    cores: int = field(
        default=16,
        metadata=meta(doc="cores per job: as many worker processes, one thread each", ge=1),
    )
    memory: str = field(default="32GB", metadata=meta(doc="memory per job (SLURM --mem)"))
    walltime: str = field(default="04:00:00", metadata=meta(doc="per job, HH:MM:SS"))
    queue: str = field(default="", metadata=meta(doc="partition (-p); empty: the default"))
    account: str = field(default="", metadata=meta(doc="account (-A); empty: none"))
    python: str = field(
        default="",
        metadata=meta(
            doc="the workers' Python (the project's .venv on the shared filesystem); "
            "empty: this Python"
        ),  # fmt: skip
    )
    offline_cache: str = field(
        default="",
        metadata=meta(
            doc="Taichi's offline cache for every worker (TI_OFFLINE_CACHE_FILE_PATH) on the "
            "shared filesystem, so the kernels are compiled once; empty: ~/.cache/taichi"
        ),
    )
    local_directory: str = field(
        default="", metadata=meta(doc="workers' scratch directory, node-local ($TMPDIR)")
    )
    log_directory: str = field(default="", metadata=meta(doc="job logs; empty: the cwd"))
    interface: str = field(
        default="", metadata=meta(doc="workers' network interface (e.g. ib0); empty: default")
    )
    job_extra_directives: tuple[str, ...] = field(
        default=(), metadata=meta(doc='more #SBATCH lines, e.g. ["--exclusive"]')
    )
    prologue: tuple[str, ...] = field(
        default=(), metadata=meta(doc='shell lines before the worker starts ("module load ...")')
    )
    scheduler_host: str = field(
        default="",
        metadata=meta(
            doc="where make_cluster's scheduler listens (the login node's address the "
            "compute nodes reach); empty: dask-jobqueue's choice"
        ),  # fmt: skip
    )
    scheduler_port: int = field(
        default=8786, metadata=meta(doc="make_cluster's scheduler port", ge=1, le=65535)
    )


@dataclass(frozen=True)
class ClusterFile:
    """A cluster file: ``[slurm]``."""

    slurm: Slurm = field(default_factory=Slurm, metadata=meta(doc="SLURM jobs"))


def load(path: str | Path) -> Slurm:
    """The ``[slurm]`` table of a cluster file (``runner.config.loader.ConfigError`` if bad)."""
    return loader.load(path, ClusterFile).slurm


def job_kwargs(s: Slurm) -> dict:
    """``SLURMJob`` / ``SLURMCluster`` arguments for ``s``."""
    env = ["export ENABLE_TAICHI_HEADER_PRINT=0"]
    if s.offline_cache:
        env.append(f"export TI_OFFLINE_CACHE_FILE_PATH={s.offline_cache}")
    kwargs = {
        "name": "cpg-worker",
        "job_name": "cpg-worker",
        "cores": s.cores,
        "processes": s.cores,  # one worker process per core, one thread each
        "memory": s.memory,
        "walltime": s.walltime,
        "job_script_prologue": [*s.prologue, *env],
        "worker_extra_args": ["--preload", "runner.cluster.worker"],
        "job_extra_directives": list(s.job_extra_directives),
    }
    optional = {
        "queue": s.queue,
        "account": s.account,
        "python": s.python,
        "local_directory": s.local_directory,
        "log_directory": s.log_directory,
        "interface": s.interface,
    }
    kwargs.update({k: v for k, v in optional.items() if v})
    return kwargs


class MissingJobqueue(ImportError):
    """dask-jobqueue is not installed."""


def _jobqueue():
    try:
        import dask_jobqueue  # deferred: the optional extra, tried where it is used
    except ImportError as e:
        raise MissingJobqueue(
            "dask-jobqueue is not installed (the optional extra: pip install -e '.[cluster]')"
        ) from e
    return dask_jobqueue


def job_script(s: Slurm, scheduler: str = PLACEHOLDER) -> str:
    """The job script dask-jobqueue submits for one job of ``s`` (nothing is started)."""
    slurm_job = _jobqueue().slurm.SLURMJob
    return slurm_job(scheduler=scheduler, **job_kwargs(s)).job_script()


def make_cluster(path: str | Path):
    """A ``SLURMCluster`` from the cluster file at ``path``, scaled to its ``jobs``; its
    ``scheduler_address`` is what ``cpg run --scheduler`` takes."""
    s = load(path)
    options = {"port": s.scheduler_port, "dashboard_address": "127.0.0.1:8787"}
    if s.scheduler_host:
        options["host"] = s.scheduler_host
    cluster = _jobqueue().SLURMCluster(scheduler_options=options, **job_kwargs(s))
    cluster.scale(jobs=s.jobs)
    return cluster


# ---------------------------------------------------------------------------
# cpg cluster-script


def _args_cluster_script(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="cluster file (experiments/cluster/*.toml)")
    p.add_argument(
        "--scheduler",
        default=PLACEHOLDER,
        metavar="ADDRESS",
        help=f"the scheduler address written into the script (default {PLACEHOLDER})",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="SCRIPT",
        help="write the script to SCRIPT instead of stdout (stdout also carries the "
        "banner Taichi prints when cpg starts)",
    )


def cmd_cluster_script(args: argparse.Namespace) -> int:
    try:
        s = load(args.file)
    except ConfigError as e:
        for line in e.messages:
            print_error(line)
        return EXIT_USAGE
    try:
        _jobqueue()
    except MissingJobqueue as e:
        print_error(f"cpg: cluster-script: {e}")
        return EXIT_USAGE
    script = job_script(s, args.scheduler)
    if args.output:
        Path(args.output).write_text(script, encoding="utf-8")
    else:
        print(script, end="")
    return EXIT_OK
