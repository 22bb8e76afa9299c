"""``cpg figures``, ``cpg view`` and ``cpg replay``: seeing a run from its saved data.

- ``cpg figures DIR``: redraws ``DIR/figures/*.png|svg`` from the saved data
  (never re-runs an experiment); a figure whose data is missing is skipped
  with one line saying which file is missing.
- ``cpg view DIR | FILE.rrd``: opens the rerun viewer, its server bound to
  127.0.0.1. With no display it serves the web viewer instead and says how to
  reach it (an SSH tunnel) or connect a native viewer. ``DIR`` without a
  ``recording.rrd`` gets one from its saved data first.
- ``cpg replay DIR``: re-simulates a saved champion with the evaluation
  kernel (``runner.see.replay``), writes ``DIR/replays/<champion>.rrd`` and its
  trajectory ``.npz`` (which ``cpg view DIR`` and ``cpg figures DIR`` pick up).

Each command is a pair ``_args_<name>(parser)`` / ``cmd_<name>(args) -> int``,
rows of ``runner.cli.COMMANDS``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from runner import saved
from runner.config.loader import ConfigError
from runner.measure import robustness
from runner.rundir import RunDir
from runner.see.screenshot import HeadlessViewer, ViewerUnavailable, rerun_command
from runner.taichi_env import init_taichi

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _err(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# cpg figures


def _args_figures(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="a run directory")


def cmd_figures(args: argparse.Namespace) -> int:
    from runner.see import figures  # deferred: imports matplotlib

    try:
        written, skipped = figures.regenerate(args.dir)
    except saved.MissingData as e:
        _err(f"cpg figures: {e}")
        return EXIT_USAGE
    for path in written:
        print(path)
    for name, reason in skipped:
        _err(f"cpg figures: skipped {name}: {reason}")
    if not written and not skipped:
        _err(f"cpg figures: {args.dir}: its experiment kind has no figures")
    return EXIT_OK if written or not skipped else EXIT_FAILED


# ---------------------------------------------------------------------------
# cpg view


def _args_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", metavar="DIR|FILE.rrd", help="a run directory or a recording")
    p.add_argument("--port", type=int, default=9876, help="viewer (gRPC) port (default 9876)")
    p.add_argument(
        "--web-port", type=int, default=9090, help="web viewer port when serving (default 9090)"
    )
    p.add_argument(
        "--web", action="store_true", help="serve the web viewer even when a display is available"
    )
    p.add_argument(
        "--dry-run", action="store_true", help="print the viewer command instead of running it"
    )
    p.add_argument(
        "--screenshot",
        metavar="FILE.png",
        help="instead of opening a window: render headless, save a PNG and quit",
    )
    p.add_argument("--step", type=int, help="with --screenshot: the time cursor (step timeline)")
    p.add_argument("--view", metavar="NAME", help="with --screenshot: only the view titled NAME")
    p.add_argument(
        "--size", default="1280x800", metavar="WxH", help="with --screenshot: window size"
    )
    p.add_argument(
        "--settle",
        type=float,
        default=0.5,
        metavar="S",
        help="with --screenshot: seconds to wait before it (default 0.5)",
    )


def recordings_of(target: str | Path) -> list[Path]:
    """The ``.rrd`` files to open for a run directory or file. A run directory
    gets its ``recording.rrd`` (written from saved data when absent) and its
    ``replays/*.rrd``. Raises ``saved.MissingData`` when there is nothing to show."""
    from runner.see import recorders  # deferred: imports rerun and matplotlib

    target = Path(target)
    if target.is_file():
        return [target]
    if not target.is_dir():
        raise saved.MissingData(f"{target}: no such file or directory")
    main = target / recorders.RECORDING
    if not main.is_file():
        recorders.record_run(target)
    found = [main] if main.is_file() else []
    found += sorted((target / "replays").glob("*.rrd"))
    if not found:
        raise saved.MissingData(f"{target}: no recording and no recorder for its kind")
    return found


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view_command(files, port: int, web_port: int, web: bool) -> list[str]:
    cmd = [*rerun_command(), "--bind", "127.0.0.1", "--port", str(port)]
    if web:
        cmd += ["--serve-web", "--web-viewer-port", str(web_port)]
    return cmd + [str(f) for f in files]


def how_to_connect(port: int, web_port: int) -> str:
    host = os.uname().nodename
    url = f"http://127.0.0.1:{web_port}?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port}%2Fproxy"
    return (
        f"cpg view: no display here; serving the web viewer at {url}\n"
        f"  from another machine: ssh -L {web_port}:127.0.0.1:{web_port} "
        f"-L {port}:127.0.0.1:{port} {host}, then open that URL\n"
        f"  or a native viewer there: rerun --connect rerun+http://127.0.0.1:{port}/proxy\n"
        "  Ctrl-C stops the server"
    )


def cmd_view(args: argparse.Namespace) -> int:
    try:
        files = recordings_of(args.target)
    except saved.MissingData as e:
        _err(f"cpg view: {e}")
        return EXIT_USAGE
    if args.screenshot:
        return _screenshot(files, args)
    web = args.web or not has_display()
    cmd = view_command(files, args.port, args.web_port, web)
    if web:
        _err(how_to_connect(args.port, args.web_port))
    if args.dry_run:
        print(" ".join(cmd))
        return EXIT_OK
    try:
        return subprocess.call(cmd)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except OSError as e:
        _err(f"cpg view: cannot start the viewer: {e}")
        return EXIT_FAILED


def _screenshot(files, args: argparse.Namespace) -> int:
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        _err(f"cpg view: --size: expected WxH, got {args.size!r}")
        return EXIT_USAGE
    try:
        with HeadlessViewer(files, size=(w, h)) as viewer:
            out = viewer.screenshot(
                args.screenshot, step=args.step, view=args.view, settle=args.settle
            )
    except ViewerUnavailable as e:
        _err(f"cpg view: the headless viewer cannot start here: {e}")
        return EXIT_FAILED
    except (KeyError, TimeoutError, RuntimeError) as e:
        _err(f"cpg view: {type(e).__name__}: {e}")
        return EXIT_FAILED
    print(out)
    return EXIT_OK


# ---------------------------------------------------------------------------
# cpg replay


def _args_replay(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "dir",
        metavar="DIR|FILE.toml",
        help="an evolution run directory (with champions.npz) or a champion file "
        "(experiments/champions/*.toml, written by cpg champion)",
    )
    p.add_argument("--strategy", help="random | center_crossing | adaptive (default: the best)")
    p.add_argument("--run", type=int, metavar="K", help="the champion of replicate K")
    p.add_argument(
        "--rank", type=int, default=0, metavar="R", help="else the R-th best run (0 = best)"
    )
    p.add_argument("--mass-scale", type=float, metavar="X", help="multiply every mass by X")
    p.add_argument("--slope", type=float, metavar="DEG", help="ground slope in degrees")
    p.add_argument("--seconds", type=float, metavar="T", help="episode length in seconds")
    p.add_argument(
        "-o",
        "--out",
        metavar="DIR|FILE.rrd",
        help="DIR: write DIR/<champion>.rrd, .npz and DIR/gait.json; FILE.rrd: that file, its "
        ".npz and FILE.gait.json (default: DIR/replays/<champion>.*, or runs/replay-<name>/ "
        "for a champion file)",
    )
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")


def _replay_sets(args) -> list[str]:
    """A replay's ``--set`` overrides: the shorthands' first, then ``--set``'s (which win)."""
    from runner.see import replay  # deferred: imports Taichi

    return replay.replay_overrides(args.mass_scale, args.slope, args.seconds) + args.set


def _champion_and_config(args, generation: int | None = None):
    """(champion, config) that a replay of ``args.dir`` will use (``args.set`` applied);
    raises the loaders' errors."""
    from runner.evolution import champions  # deferred: imports Taichi

    sets = args.set
    if Path(args.dir).is_file():
        cfg, champ, _ = champions.load_champion_file(args.dir, sets)
        return champ, cfg
    champ = champions.select(args.dir, args.strategy, args.run, args.rank, generation)
    return champ, champions.body_config(champions.run_config(args.dir, sets), champ)


def _load_or_report(command: str, load):
    """``load()``, or None after printing its error (a bad directory, champion or config)."""
    from runner.evolution.champions import ChampionError  # deferred: imports Taichi

    try:
        return load()
    except (saved.MissingData, ChampionError) as e:
        _err(f"cpg {command}: {e}")
    except ConfigError as e:
        for line in e.messages:
            _err(line)
    return None


def cmd_replay(args: argparse.Namespace) -> int:
    from runner.see import replay  # deferred: imports Taichi

    args.set = _replay_sets(args)
    loaded = _load_or_report("replay", lambda: _champion_and_config(args))
    if loaded is None:
        return EXIT_USAGE
    champ, cfg = loaded
    init_taichi(cfg.experiment.threads, quiet=True)
    info = replay.replay(args.dir, champ.strategy, champ.replicate, sets=args.set, out=args.out)
    if not args.quiet:
        if info["bit_identical"] is not None:
            same = f" (bit-identical: {info['bit_identical']})"
        else:
            same = "" if info["changed"] else f" ({info['recorded_as']})"
        g = info["gait"]
        print(
            f"{info['champion']}: fitness {info['fitness_replayed']:.6f} m replayed, "
            f"{info['fitness_recorded']:.6f} m recorded{same}; {info['frames']} frames"
        )
        print(
            f"gait: {g['gait_class']}, {g['duration_s']:.2f} s, {g['distance_m']:.2f} m, "
            f"steps {g['steps_left']} left + {g['steps_right']} right, alternating "
            f"{g['alternating']}"
        )
        print(info["rrd"])
        print(info["gait_json"])
    return EXIT_OK


# ---------------------------------------------------------------------------
# cpg champion


def _args_champion(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="an evolution run (or sweep point) directory")
    p.add_argument("--strategy", help="random | center_crossing | adaptive (default: the best)")
    p.add_argument("--run", type=int, metavar="K", help="the champion of replicate K")
    p.add_argument(
        "--rank", type=int, default=0, metavar="R", help="else the R-th best run (0 = best)"
    )
    p.add_argument(
        "--generation", type=int, metavar="G",
        help="the best of generation G of the run instead of its final champion",
    )  # fmt: skip
    p.add_argument("-o", "--out", required=True, metavar="FILE.toml", help="the champion file")
    p.add_argument("--note", default="", help="a line for the file's header")
    p.add_argument("--force", action="store_true", help="overwrite an existing FILE.toml")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")


def _of_generation(champ) -> str:
    return "" if champ.generation is None else f" (the best of generation {champ.generation})"


def _fmt_period(period) -> str:
    return "n/a" if period is None else f"{period:.1f}"


def cmd_champion(args: argparse.Namespace) -> int:
    from runner.evolution import champions, frames  # deferred: import Taichi

    out = Path(args.out)
    if out.suffix != ".toml":
        _err(f"cpg champion: --out: {out}: must end in .toml")
        return EXIT_USAGE
    if out.exists() and not args.force:
        _err(f"cpg champion: --out: {out} exists (use --force to overwrite)")
        return EXIT_USAGE
    loaded = _load_or_report("champion", lambda: _champion_and_config(args, args.generation))
    if loaded is None:
        return EXIT_USAGE
    champ, cfg = loaded
    init_taichi(cfg.experiment.threads, quiet=True)
    evaluator = champions.make_evaluator(cfg)
    fitness, result = champions.evaluate(cfg, champ, evaluator)
    gait = frames.gait_of(cfg, champ, evaluator, int(result["ended"][0]))
    rob = robustness.champion_robustness(cfg, champ, evaluator)
    lines = [
        f"Champion {champ.key}{_of_generation(champ)} of {args.dir} (cpg champion); replay with: "
        f"cpg replay {out} --out DIR",
        args.note,
        f"gait: {gait['gait_class']}, {gait['duration_s']:.2f} s, {gait['distance_m']:.3f} m, "
        f"steps {gait['steps_left']} + {gait['steps_right']}, hip period "
        f"{_fmt_period(gait['hip_period_steps'])} steps; fitness {fitness:.6f} m",
        ""
        if rob is None
        else (
            f"robustness: {rob['walkers']} of {rob['trials']} held-out replays walk at node "
            f"noise {rob['noise_variance']:g} (cpg robustness {out})"
        ),
    ]
    header = "\n".join(line for line in lines if line)
    RunDir(out.parent).write_text(out.name, champions.champion_toml(cfg, champ, gait, header))
    if not args.quiet:
        print(f"{out}: {champ.key}, {gait['gait_class']}, fitness {fitness:.4f} m")
    return EXIT_OK
