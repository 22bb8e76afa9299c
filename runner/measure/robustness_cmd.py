"""``cpg robustness FILE_OR_DIR``: robustness curves of champions (issue 21).

Every champion of the target (a champion file, a directory of champion files such as
``experiments/champions``, or an evolution run directory, sweep points included) is
replayed ``--trials`` times at each size of each perturbation asked for
(``runner.measure.robustness``: held-out draws, never a training draw), under this
process's fast-math setting and, unless ``--fast-math this``, under the other one too (a
child process with ``TI_FAST_MATH`` flipped: Taichi compiles the kernel again for it).

Writes into ``--out`` (default ``DIR/robustness`` for a run directory, else
``runs/robustness-<name>``):

- ``robustness.json``: one row per champion, perturbation, size and fast-math setting
  (``champion``, ``perturbation``, ``size``, ``trials``, ``walkers``, ``fast_math``, the
  gait classes, the median time in the band, the mean distance);
- ``tables/robustness.md|csv``: the same rows;
- ``figures/robustness.png|svg``: the fraction of replays that walk against the size of
  each perturbation, a curve per champion (dashed: the other fast-math setting).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from runner import saved
from runner.config.loader import ConfigError
from runner.config.schema import load_config
from runner.measure import robustness
from runner.progress import Progress
from runner.rundir import RunDir
from runner.taichi_env import init_taichi

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
DEFAULT_NOISE = "1e-6,1e-4,1e-2"
ROBUSTNESS_JSON = "robustness.json"


def args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "target",
        metavar="FILE_OR_DIR",
        help="a champion file (.toml), a directory of champion files, or a run directory",
    )
    p.add_argument("--trials", type=int, default=16, help="replays per size (default 16)")
    p.add_argument(
        "--noise", default=DEFAULT_NOISE, help=f"node noise variances (default {DEFAULT_NOISE})"
    )
    for kind in ("push", "joint", "rate", "motor", "mass"):
        p.add_argument(f"--{kind}", default="", help=f"sizes: {robustness.KINDS[kind][1]}")
    p.add_argument("--seed", type=int, default=0, help="seed of the held-out draws")
    p.add_argument(
        "--fast-math",
        choices=("both", "this"),
        default="both",
        help="also replay under the other fast-math setting (both, default) or not (this)",
    )
    p.add_argument("--out", metavar="DIR", help="output directory")
    p.add_argument("--force", action="store_true", help="replace an existing robustness.json")
    p.add_argument("--threads", type=int, default=0, help="CPU threads (0 = all)")
    p.add_argument("--rows-json", metavar="FILE", help=argparse.SUPPRESS)  # the child's output


class BadInput(Exception):
    """A target or an option that cannot be used (one line, exit 2)."""


def sizes_of(a: argparse.Namespace) -> list[tuple[str, float]]:
    out = []
    for kind in robustness.KINDS:
        text = getattr(a, kind)
        for part in (p.strip() for p in text.split(",") if p.strip()):
            try:
                size = float(part)
            except ValueError:
                raise BadInput(f"--{kind}: {part!r} is not a number") from None
            if not size >= 0:
                raise BadInput(f"--{kind}: sizes must be >= 0, got {part}")
            out.append((kind, size))
    if not out:
        raise BadInput("no perturbation sizes given (--noise, --push, ...)")
    return out


def champions_of(target: Path, sets=()) -> list[tuple[str, object, object]]:
    """(name, config, Champion) of every champion of ``target``, each config changed by the
    ``--set`` overrides ``sets``."""
    from runner.evolution import champions  # deferred: imports Taichi

    if target.is_file():
        cfg, champ, _ = champions.load_champion_file(target, sets)
        return [(target.stem, cfg, champ)]
    if not target.is_dir():
        raise BadInput(f"{target}: no such file or directory")
    out = []
    for npz in sorted(target.rglob(saved.CHAMPIONS)):
        run_dir = npz.parent
        cfg = load_config(run_dir / "config.toml", sets)
        prefix = "" if run_dir == target else f"{run_dir.relative_to(target)}/"
        for key in saved.champions(run_dir):
            strategy, _, replicate = key.rpartition("_")
            champ = champions.select(run_dir, strategy, int(replicate))
            out.append((prefix + key, champions.body_config(cfg, champ), champ))
    if not out:
        for path in sorted(target.glob("*.toml")):
            if f"[{champions.CHAMPION_TABLE}]" in path.read_text():
                cfg, champ, _ = champions.load_champion_file(path, sets)
                out.append((path.stem, cfg, champ))
    if not out:
        raise BadInput(f"{target}: holds no champions.npz and no champion file")
    return out


def out_dir(a: argparse.Namespace, target: Path) -> Path:
    if a.out:
        return Path(a.out)
    if target.is_dir() and any(target.rglob(saved.CHAMPIONS)):
        return target / "robustness"
    return Path("runs") / f"robustness-{target.stem}"


def measure_here(champs, sizes, trials: int, seed: int, progress) -> list[dict]:
    """Rows of every champion under this process's fast-math setting."""
    from taichi.lang import impl  # deferred: imports Taichi

    from runner.evolution import champions  # deferred: imports Taichi

    fast_math = bool(impl.current_cfg().fast_math)
    rows = []
    with progress.task("robustness (champion x size)", len(champs) * len(sizes)) as task:
        for name, cfg, champ in champs:
            evaluator = champions.make_evaluator(cfg)
            for kind, size in sizes:
                (row,) = robustness.measure(cfg, champ, evaluator, [(kind, size)], trials, seed)
                rows.append({"champion": name, **row, "fast_math": fast_math})
                task.advance(1)
    return rows


def measure_other(a: argparse.Namespace, fast_math_here: bool) -> list[dict]:
    """Rows of the same replays in a child process under the other fast-math setting."""
    with tempfile.TemporaryDirectory() as tmp:
        rows_json = Path(tmp) / "rows.json"
        argv = [sys.executable, "-m", "runner", "robustness", a.target, "--fast-math", "this",
                "--trials", str(a.trials), "--seed", str(a.seed), "--threads", str(a.threads),
                "--rows-json", str(rows_json)]  # fmt: skip
        for s in a.set:
            argv += ["--set", s]
        for kind in robustness.KINDS:
            argv += [f"--{kind}", getattr(a, kind)]
        env = dict(os.environ, TI_FAST_MATH="0" if fast_math_here else "1")
        done = subprocess.run(argv, env=env, stdin=subprocess.DEVNULL, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"the replays under the other fast-math setting failed "
                               f"(exit status {done.returncode})")  # fmt: skip
        return json.loads(rows_json.read_text())


def table(rows: list[dict]) -> str:
    lines = [
        "# Robustness: replays that walk, per champion and perturbation",
        "",
        "Held-out draws (runner.measure.robustness); a walker: the whole episode in the "
        "height band, alternating steps, the walker distance (runner.measure.gait).",
        "",
        "| champion | perturbation | size | fast math | replays that walk | median time in "
        "band (s) | mean distance (m) |",
        "|---|---|---:|---|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['champion']} | {r['perturbation']} | {r['size']:g} | "
            f"{'on' if r['fast_math'] else 'off'} | {r['walkers']} / {r['trials']} | "
            f"{r['median_duration_s']:.2f} | {r['mean_distance_m']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def figure(rundir, rows: list[dict]) -> None:
    """Robustness curves: the walking fraction against the size, a panel per perturbation."""
    from runner.see.plotting import plt, save  # deferred: matplotlib takes 0.45 s to import

    kinds = [k for k in robustness.KINDS if any(r["perturbation"] == k for r in rows)]
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds) + 2.0, 3.4), squeeze=False)
    names = sorted({r["champion"] for r in rows})
    colours = [plt.get_cmap("tab20")(i % 20) for i in range(len(names))]
    for ax, kind in zip(axes[0], kinds, strict=True):
        for i, name in enumerate(names):
            for fm in (True, False):
                pts = sorted((r["size"], r["walkers"] / r["trials"]) for r in rows
                             if r["champion"] == name and r["perturbation"] == kind
                             and r["fast_math"] == fm)  # fmt: skip
                if not pts:
                    continue
                x, y = zip(*pts, strict=True)
                ax.plot(x, y, "o-" if fm else "s--", color=colours[i % len(colours)],
                        label=name if fm else f"{name} (fast math off)", lw=1.2, ms=4)  # fmt: skip
        if kind == "noise" and all(r["size"] > 0 for r in rows if r["perturbation"] == kind):
            ax.set_xscale("log")
        ax.set_xlabel(robustness.KINDS[kind][1])
        ax.set_ylim(-0.03, 1.03)
        ax.set_ylabel("fraction of replays that walk")
        ax.grid(alpha=0.3)
    right = 1.0 - 2.0 / fig.get_figwidth()  # the legend's column
    fig.legend(*axes[0][0].get_legend_handles_labels(), fontsize=6, loc="center left",
               bbox_to_anchor=(right, 0.5))  # fmt: skip
    fig.tight_layout(rect=(0.0, 0.0, right, 1.0))
    save(rundir, fig, "robustness")


def cmd(a: argparse.Namespace) -> int:
    target = Path(a.target)
    try:
        if a.trials < 1:
            raise BadInput(f"--trials: must be >= 1, got {a.trials}")
        sizes = sizes_of(a)
        champs = champions_of(target, a.set)
        out = out_dir(a, target)
        if a.rows_json is None and (out / ROBUSTNESS_JSON).exists() and not a.force:
            raise BadInput(f"{out / ROBUSTNESS_JSON} exists (--force replaces it)")
    except BadInput as e:
        print(f"cpg robustness: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ConfigError as e:
        for line in e.messages:
            print(line, file=sys.stderr)
        return EXIT_USAGE
    init_taichi(a.threads, quiet=True)
    progress = Progress(quiet=a.rows_json is not None)
    rows = measure_here(champs, sizes, a.trials, a.seed, progress)
    if a.rows_json is not None:  # the child of measure_other
        Path(a.rows_json).write_text(json.dumps(rows))
        return EXIT_OK
    if a.fast_math == "both":
        progress.log("the same replays under the other fast-math setting (a child process)")
        rows += measure_other(a, rows[0]["fast_math"])
    if a.set:
        rows = [{**r, "overrides": list(a.set)} for r in rows]
    rundir = RunDir(out)
    rundir.write_json(ROBUSTNESS_JSON, rows)
    rundir.write_csv("tables/robustness.csv", [{k: v for k, v in r.items() if k != "classes"}
                                               for r in rows])  # fmt: skip
    text = table(rows) + (f"\nConfig changed by: {', '.join(a.set)}\n" if a.set else "")
    rundir.write_text("tables/robustness.md", text)
    figure(rundir, rows)
    print(text, end="")
    print(f"wrote {out / ROBUSTNESS_JSON}, tables/robustness.md, figures/robustness.png")
    return EXIT_OK
