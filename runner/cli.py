"""The ``cpg`` command line: ``cpg run experiments/X.toml`` and friends.

Exit status: 0 success, 1 the experiment failed, 2 bad input (config errors,
a refused run directory, bad arguments; nothing is written), 130 Ctrl-C.

Subcommands are rows of ``COMMANDS``: a name, a help line, a function adding
its arguments and a handler ``(args) -> int``. Add later ones (resume,
replay, view, figures, report, bench) the same way.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from runner import report, resume
from runner.cluster import cli as cluster_cli
from runner.cluster import slurm as cluster_slurm
from runner.config.schema import dump_config
from runner.evolution import cost
from runner.execute import EXIT_FAILED, EXIT_OK, EXIT_USAGE, execute, load_or_report, print_error
from runner.experiments import EXPERIMENTS, resolve
from runner.measure import robustness_cmd
from runner.rundir import (
    RunDir,
    RunDirError,
    default_path,
    set_data,
)
from runner.see import commands as see


def _version() -> str:
    try:
        return metadata.version("cpg-biped")
    except metadata.PackageNotFoundError:
        return "unknown"


class _ProfileAction(argparse.Action):
    """``--profile NAME``: the same as ``--set experiment.profile=NAME``."""

    def __call__(self, parser, namespace, values, option_string=None):
        namespace.set = [*(namespace.set or []), f"experiment.profile={json.dumps(values)}"]


def _add_overrides(p: argparse.ArgumentParser) -> None:
    add_set_argument(p)
    p.add_argument(
        "--profile",
        action=_ProfileAction,
        metavar="NAME",
        help="lay a named reading over the file (experiments/profiles/NAME.toml, e.g. "
        "walkable); the same as --set experiment.profile=NAME",
    )


def _with_set(add_arguments):
    """``add_arguments`` and then the ``--set`` option."""

    def add(p: argparse.ArgumentParser) -> None:
        add_arguments(p)
        add_set_argument(p)

    return add


def add_set_argument(p: argparse.ArgumentParser) -> None:
    """The ``--set KEY.PATH=VALUE`` option (``runner.config.loader.apply_overrides`` reads
    its values), for ``run``, ``validate``, ``show`` and ``replay``/``champion``."""
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a config value, e.g. --set ctrnn.dt=0.05 or "
        "--set 'ctrnn.tau_range=[0.5, 10]' (a TOML value; a bare word is a string); "
        "repeatable",
    )


# ---------------------------------------------------------------------------
# cpg validate


def _args_validate(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help="experiment TOML files")
    _add_overrides(p)


def cmd_validate(args: argparse.Namespace) -> int:
    bad = 0
    for path in args.files:
        if load_or_report(path, args.set) is None:
            bad += 1
        else:
            print(f"{path}: ok")
    return EXIT_USAGE if bad else EXIT_OK


# ---------------------------------------------------------------------------
# cpg show


def _args_show(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="experiment TOML file")
    _add_overrides(p)


def cmd_show(args: argparse.Namespace) -> int:
    cfg = load_or_report(args.file, args.set)
    if cfg is None:
        return EXIT_USAGE
    sys.stdout.write(dump_config(cfg))
    return EXIT_OK


# ---------------------------------------------------------------------------
# cpg run


def _args_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="experiment TOML file (experiments/*.toml)")
    _add_overrides(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        help="run directory (default: runs/<experiment.name>-YYYYMMDD-HHMMSS)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="reuse a non-empty run directory, deleting its contents first",
    )
    cluster_cli.add_argument(p)
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")


def cmd_run(args: argparse.Namespace) -> int:
    # Everything that can be wrong with the input is checked before the run
    # directory is touched.
    cfg = load_or_report(args.file, args.set)
    if cfg is None:
        return EXIT_USAGE
    estimate = cost.estimate(cfg)
    refused = cost.check(args.file, estimate)
    for line in refused:
        print_error(line)
    if refused:
        return EXIT_USAGE
    if estimate is not None and not args.quiet:
        print(estimate.line(), flush=True)
    kind = cfg.experiment.kind
    try:
        experiment = resolve(kind)
    except (ImportError, AttributeError) as e:
        print_error(f"cpg: experiment {kind!r} is not available: {type(e).__name__}: {e}")
        return EXIT_FAILED
    out = Path(args.out) if args.out else default_path(cfg.experiment.name)
    with contextlib.ExitStack() as stack:  # the scheduler ([execution]) is open throughout
        cfg = cluster_cli.open_or_report(
            stack, cfg, args.scheduler, args.file, args.set, args.quiet
        )
        if cfg is None:
            return EXIT_USAGE
        try:
            rundir = RunDir.create(out, force=args.force)
        except (RunDirError, OSError) as e:
            print_error(f"cpg: {e}")
            return EXIT_USAGE
        overrides = set_data(args.set or [])
        return execute(cfg, rundir, experiment, args.argv, quiet=args.quiet, overrides=overrides)


# ---------------------------------------------------------------------------
# The command table.


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]
    epilog: str = ""


COMMANDS: tuple[Command, ...] = (
    Command(
        "run",
        "run an experiment into a new run directory",
        "Validate FILE, create the run directory (config.toml and manifest.json "
        "first), run the experiment and write results.json.",
        _args_run,
        cmd_run,
        "Exit status: 0 done; 1 the experiment failed (manifest status 'failed', "
        "traceback in error.log); 2 bad input, nothing written; 130 interrupted "
        "(Ctrl-C or SIGTERM; manifest status 'interrupted').",
    ),
    Command(
        "resume",
        "continue an interrupted run from its checkpoint",
        "Load DIR/config.toml and continue the experiment from DIR/checkpoint.npz "
        "(written after every generation); the results equal an uninterrupted run's.",
        resume._args_resume,
        resume.cmd_resume,
    ),
    Command(
        "validate",
        "check experiment files without running anything",
        "Print 'FILE: ok' for each valid file and every error of the others "
        "(exit status 2 if any is bad).",
        _args_validate,
        cmd_validate,
    ),
    Command(
        "show",
        "print the resolved config (defaults and --set applied)",
        "Print FILE as the fully resolved TOML that `cpg run` would write as config.toml.",
        _args_show,
        cmd_show,
    ),
    Command(
        "figures",
        "redraw a run directory's figures from its saved data",
        "Write DIR/figures/*.png and *.svg from the data DIR holds (never re-runs "
        "anything); a figure whose data is missing is skipped with the reason.",
        see._args_figures,
        see.cmd_figures,
    ),
    Command(
        "view",
        "open the rerun viewer on a run directory or .rrd file",
        "Open DIR's recording.rrd (written from saved data when absent) and "
        "replays/*.rrd, or FILE.rrd, in the rerun viewer, served on 127.0.0.1. "
        "With no display, serve the web viewer and print how to connect.",
        see._args_view,
        see.cmd_view,
    ),
    Command(
        "replay",
        "re-simulate a saved champion and record it (.rrd)",
        "Re-run a champion of DIR/champions.npz under DIR/config.toml, or of a champion "
        "file, with the evaluation kernel (optionally changed: --set KEY=VALUE as for cpg "
        "run, or the shorthands --mass-scale, --slope, --seconds); write its .rrd, "
        "trajectory .npz and gait.json (runner/measure/gait.py: "
        "steps, alternation, gait class). Unchanged, the replayed fitness equals the "
        "recorded one bit for bit.",
        _with_set(see._args_replay),
        see.cmd_replay,
    ),
    Command(
        "champion",
        "save a champion as a self-contained file (genome plus resolved config)",
        "Write a champion of DIR (as cpg replay selects it) to FILE.toml: DIR/config.toml "
        "resolved, plus a [champion] table with its decoded network and its replayed gait. "
        "cpg replay FILE.toml re-simulates it anywhere.",
        _with_set(see._args_champion),
        see.cmd_champion,
    ),
    Command(
        "robustness",
        "replay champions under held-out perturbations: robustness curves",
        "Replay every champion of FILE_OR_DIR (a champion file, a directory of them, or a run "
        "directory) --trials times at each perturbation size, each replay under a held-out "
        "draw, under both fast-math settings; write robustness.json, tables/robustness.md and "
        "figures/robustness.png (runner/measure/robustness_cmd.py). --set changes each "
        "champion's config for the replays (e.g. a physics reading).",
        _with_set(robustness_cmd.args),
        robustness_cmd.cmd,
        "Exit status: 0 done; 1 failed; 2 bad input, nothing written.",
    ),
    Command(
        "cluster-script",
        "print the SLURM job script of a cluster file (dask-jobqueue)",
        "Print the job script that dask-jobqueue would submit (sbatch) for one job of "
        "FILE's [slurm] table: worker processes of one thread with --preload "
        "runner.cluster.worker and the shared Taichi cache. Needs no SLURM (docs/cluster.md).",
        cluster_slurm._args_cluster_script,
        cluster_slurm.cmd_cluster_script,
    ),
    Command(
        "report",
        "write the reproduction report from saved results",
        "Write docs/reproduction.md (or -o FILE): for each claim of the paper, its "
        "statement, ours, the run directory and command that made it, and a verdict, "
        "from the saved results of the run directories DIR... only.",
        report._args_report,
        report.cmd_report,
    ),
)


def build_parser() -> argparse.ArgumentParser:
    kinds = ", ".join(EXPERIMENTS)
    parser = argparse.ArgumentParser(
        prog="cpg",
        description="Adaptive center-crossing CTRNN CPGs for bipeds "
        "(Santos & Campo 2012): experiment runner.",
        epilog=f"experiment kinds: {kinds}. Example: cpg run experiments/fig1_initial_conditions"
        ".toml --set experiment.seed=3 --out runs/try",
    )
    parser.add_argument("--version", action="version", version=f"cpg {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for c in COMMANDS:
        p = sub.add_parser(c.name, help=c.help, description=c.description, epilog=c.epilog)
        c.add_arguments(p)
        p.set_defaults(handler=c.handler)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``cpg`` and ``python -m runner``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, usage errors
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    if not getattr(args, "handler", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    args.argv = ["cpg", *argv]
    return args.handler(args)
