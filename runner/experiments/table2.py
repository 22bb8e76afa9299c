"""Table 2 and Fig. 5: random vs center-crossing vs adaptive CTRNNs (Sect. 7.1).

Runs the evolution (``runner.evolution.evolve``: strategies x runs, population, generations
from ``[evolution]``) and writes, from the saved history only:

- ``tables/table2.csv`` / ``tables/table2.md``: per strategy, mean and sample standard
  deviation over runs of the best and of the average population fitness at the last
  generation, next to the paper's Table 2; the fraction of oscillating networks at the
  first and last generation; pairwise two-sided Mann-Whitney U tests (``runner.measure.stats``);
- ``tables/fig5.csv``: per generation, the mean over runs of the best and of the average
  fitness (the paper's Fig. 5), and ``figures/fig5.png`` (``runner.see.figures_evolution``,
  from the saved ``generations.csv``);
- ``results.json``: {"strategies": {name: {"runs", "best_mean", "best_std",
  "average_mean", "average_std", ...}}, "paper": ..., "tests": ...}.
"""

from __future__ import annotations

import itertools

import numpy as np

from runner import saved
from runner.cluster import client as cluster
from runner.config.schema_modulation import coef_label
from runner.evolution import champions, frames
from runner.evolution.evolve import HISTORY_COLUMNS, Evolution
from runner.measure import gait, robustness, stats
from runner.see import figures_evolution

PAPER = {  # Table 2: mean and standard deviation over 50 runs at generation 120
    "random": {"best": (1.538, 0.498), "average": (1.282, 0.436)},
    "center_crossing": {"best": (9.072, 2.795), "average": (4.558, 1.758)},
    "adaptive": {"best": (10.795, 2.207), "average": (5.070, 1.282)},
}
_BEST, _MEAN = HISTORY_COLUMNS.index("best"), HISTORY_COLUMNS.index("mean")
_OSC = HISTORY_COLUMNS.index("oscillating")
_FAILED = HISTORY_COLUMNS.index("failed")


def _sd(x: np.ndarray) -> float:
    return float(np.std(x, ddof=1)) if len(x) > 1 else float("nan")


def summarise(evolution: Evolution) -> dict:
    """Per strategy: the final-generation statistics over its runs."""
    hist = evolution.history
    last = evolution.generation - 1
    out = {}
    for strategy in evolution.cfg.evolution.strategies:
        idx = [r.index for r in evolution.runs if r.strategy == strategy]
        best, avg = hist[idx, last, _BEST], hist[idx, last, _MEAN]
        out[strategy] = {
            "runs": len(idx),
            "best_mean": float(best.mean()),
            "best_std": _sd(best),
            "average_mean": float(avg.mean()),
            "average_std": _sd(avg),
            "oscillating_first": float(hist[idx, 0, _OSC].mean()),
            "oscillating_last": float(hist[idx, last, _OSC].mean()),
            "failed_per_generation": float(hist[idx, : last + 1, _FAILED].mean()),
            "best_per_run": best.tolist(),
            "average_per_run": avg.tolist(),
        }
    return out


def tests(summary: dict) -> list[dict]:
    """Pairwise Mann-Whitney U tests of the final best and average fitness."""
    rows = []
    for a, b in itertools.combinations(summary, 2):
        for measure in ("best", "average"):
            res = stats.mann_whitney_u(
                summary[a][f"{measure}_per_run"], summary[b][f"{measure}_per_run"]
            )
            rows.append({"a": a, "b": b, "measure": measure, **res})
    return rows


def _fmt(mean: float, sd: float) -> str:
    sd_text = "n/a" if not np.isfinite(sd) else f"{sd:.3f}"
    return f"{mean:.3f} ± {sd_text}"


def write_tables(rundir, evolution: Evolution, summary: dict, test_rows: list[dict]) -> None:
    evo = evolution.cfg.evolution
    rows = []
    for s, v in summary.items():
        paper = PAPER[s]
        rows.append(
            {
                "strategy": s,
                "runs": v["runs"],
                "best_mean": v["best_mean"],
                "best_std": v["best_std"],
                "paper_best_mean": paper["best"][0],
                "paper_best_std": paper["best"][1],
                "average_mean": v["average_mean"],
                "average_std": v["average_std"],
                "paper_average_mean": paper["average"][0],
                "paper_average_std": paper["average"][1],
                "oscillating_first": v["oscillating_first"],
                "oscillating_last": v["oscillating_last"],
                "failed_per_generation": v["failed_per_generation"],
                **{k: v[k] for k in ("walkers", "walker_fraction", "robust_walkers") if k in v},
            }
        )
    rundir.write_csv("tables/table2.csv", rows)
    lines = [
        "# Table 2: fitness at the last generation (distance walked, m)",
        "",
        f"{evo.runs} runs x {evo.population} individuals x {evolution.generation} generations "
        f"per strategy; biped {evolution.cfg.physics.biped!r}, slope "
        f"{evolution.cfg.physics.slope_deg} deg; adaptation rule "
        f"{evolution.cfg.ctrnn.adaptation!r}, coef {coef_label(evolution.cfg.ctrnn.coef)}. "
        "Mean ± sample sd over runs; the paper: 50 runs x 100 x 120.",
        "",
        "| strategy | best (ours) | best (paper) | average (ours) | average (paper) "
        "| oscillating gen 0 / last | champions: walker / shuffler / lunger / faller "
        "| robust walkers |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s, v in summary.items():
        p = PAPER[s]
        g = v.get("gait_classes")
        gaits = (
            " / ".join(str(g[k]) for k in ("walker", "shuffler", "lunger", "faller"))
            if g
            else "n/a"
        )
        lines.append(
            f"| {s} | {_fmt(v['best_mean'], v['best_std'])} | {_fmt(*p['best'])} "
            f"| {_fmt(v['average_mean'], v['average_std'])} | {_fmt(*p['average'])} "
            f"| {v['oscillating_first']:.2f} / {v['oscillating_last']:.2f} | {gaits} "
            f"| {'n/a' if v.get('robust_walkers') is None else v['robust_walkers']} |"
        )
    if evolution.cfg.robustness.trials:
        lines += ["", robustness.criterion(evolution.cfg.robustness)]
    lines += ["", "Two-sided Mann-Whitney U tests between strategies:", ""]
    lines += ["| a | b | measure | U | p | method |", "|---|---|---|---|---|---|"]
    for t in test_rows:
        lines.append(
            f"| {t['a']} | {t['b']} | {t['measure']} | {t['u']:.1f} | {t['p']:.3g} "
            f"| {t['method']} |"
        )
    rundir.write_text("tables/table2.md", "\n".join(lines) + "\n")
    if test_rows:
        rundir.write_csv("tables/mann_whitney.csv", test_rows)


def fig5_data(evolution: Evolution) -> dict[str, np.ndarray]:
    """Per strategy, [generations] mean over runs of the best and of the average fitness."""
    hist = evolution.history[:, : evolution.generation]
    out = {"generation": np.arange(evolution.generation)}
    for s in evolution.cfg.evolution.strategies:
        idx = [r.index for r in evolution.runs if r.strategy == s]
        out[f"{s}_best"] = hist[idx, :, _BEST].mean(axis=0)
        out[f"{s}_average"] = hist[idx, :, _MEAN].mean(axis=0)
    return out


def run(cfg, rundir, progress) -> dict:
    cluster.evolve(rundir, [(cfg, rundir)], progress)  # the runs on Dask ([execution])
    # The process's evaluator (runner.evolution.champions, as paper_evolution's): loading
    # the episode kernel (seconds, even from the offline cache) is paid once per process.
    evolution = Evolution(cfg, rundir, progress, evaluator=champions.make_evaluator(cfg))
    evolution.run()
    return report(rundir, evolution, progress)


def champion_gaits(evolution: Evolution, progress) -> dict[str, list[dict]]:
    """Per strategy, every run's champion replayed and its gait classified
    (``runner.measure.gait``), and its robustness at the test perturbation
    (``runner.measure.robustness``), in run order."""
    out: dict[str, list[dict]] = {}
    cfg, evaluator = evolution.cfg, evolution.evaluator
    with progress.phase("champions' gaits"):
        for r in evolution.runs:
            champ = champions.select(evolution.rundir.path, r.strategy, r.replicate)
            c_cfg = champions.body_config(cfg, champ)
            evaluator.configure(c_cfg)
            gait = frames.gait_of(c_cfg, champ, evaluator)
            rob = robustness.champion_robustness(c_cfg, champ, evaluator)
            row = {"key": champ.key, **gait, "robustness": rob, "body": dict(champ.body)}
            out.setdefault(r.strategy, []).append(row)
    return out


def report(rundir, evolution: Evolution, progress) -> dict:
    """Tables, Fig. 5 and the content of results.json, from the history (and the
    champions' gaits, from one replayed episode each)."""
    summary = summarise(evolution)
    for strategy, gaits in champion_gaits(evolution, progress).items():
        classes = gait.counts([g["gait_class"] for g in gaits])
        summary[strategy].update(
            robust_walkers=robustness.robust_count([g["robustness"] for g in gaits]),
            walkers=classes["walker"],
            walker_fraction=classes["walker"] / len(gaits),
            gait_classes=classes,
            champion_gaits=gaits,
        )
    test_rows = tests(summary)
    with progress.phase("tables and figures"):
        write_tables(rundir, evolution, summary, test_rows)
        data = fig5_data(evolution)
        rundir.write_csv("tables/fig5.csv", {k: v.tolist() for k, v in data.items()})
        figures_evolution.fig5(rundir, saved.evolution_curves(rundir.path))
    evolution.rundir.update_manifest(evolution={"generations": evolution.generation_s})
    for s, v in summary.items():
        progress.log(
            f"{s}: best {_fmt(v['best_mean'], v['best_std'])}, "
            f"average {_fmt(v['average_mean'], v['average_std'])} over {v['runs']} runs; "
            f"walkers {v['walkers']}/{v['runs']}, robust walkers "
            f"{'-' if v['robust_walkers'] is None else v['robust_walkers']}/{v['runs']}"
        )
    evo = evolution.cfg.evolution
    return {
        "strategies": summary,
        "paper": PAPER,
        "tests": test_rows,
        "protocol": {
            "runs": evo.runs,
            "population": evo.population,
            "generations": evolution.generation,
            "biped": evolution.cfg.physics.biped,
            "adaptation": evolution.cfg.ctrnn.adaptation,
        },
    }
