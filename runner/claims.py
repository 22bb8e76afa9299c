"""The paper's claims and the rules that judge them, from a run directory's saved results.

For every claim of Santos & Campo (2012) that an experiment tests (Figs. 1, 2, 5-10,
Table 2, the mass and slope results, the oscillation census), a builder reads what a run
saved (``manifest.json``, ``results.json``, ``tables/*.csv``; nothing is simulated) and
returns ``Finding``s: the paper's number or statement, ours, and a verdict (reproduced /
partly / not) with the reason for any difference. A run directory's claims follow from
its ``experiment.kind`` and, for the paper experiments (``paper_evolution``), from
``analysis.claim`` in its results (``findings_of``). Every verdict rule is in the builders
below; the thresholds are stated in the text they write, and ``docs/interpretation.md``
(Paper experiments) says why. ``runner.report`` writes the document.
"""

from __future__ import annotations

import csv
import json
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from runner import saved
from runner.config.loader import ConfigError, read_toml, toml_value

REPRODUCED, PARTLY, NOT, NOT_RUN = "reproduced", "partly", "not", "not run"
RISE = 1.05  # Fig. 9: a frequency "rises" when it exceeds the previous one by 5%
SIZE_KEYS = frozenset({"evolution.runs", "evolution.population", "evolution.generations"})
# --set keys that change neither the model nor the search: not a variant.
NEUTRAL_KEYS = frozenset({"experiment.threads", "experiment.name"})
WALKER_NOTE = (
    "a walker ran the whole episode inside the height band, with alternating steps "
    "(runner/measure/gait.py), and walked >= {d:g} m"
)


@dataclass(frozen=True)
class Run:
    """A run directory's saved results."""

    path: Path
    kind: str
    results: dict
    manifest: dict

    @property
    def command(self) -> str:
        argv = self.manifest.get("argv") or []
        return shlex.join(argv) if argv else "(unknown)"

    @property
    def setup_changes(self) -> list[str]:
        """Its profile and the ``--set`` overrides of its command that change the model,
        not only the size of the search (runs, population, generations): a run with any
        changes the paper's setup, and the report labels it a variant."""
        ignored = SIZE_KEYS | NEUTRAL_KEYS | {"experiment.profile"}
        out = [f"{k}={v}" for k, v in self.overrides if k not in ignored]
        profile = self.profile
        return ([f"profile {profile}"] if profile else []) + out

    @property
    def overrides(self) -> list[tuple[str, str]]:
        """(dotted key, value as written) of its ``--set``: the manifest's data (kept by
        ``cpg resume``), or, for a run from before it was stored, parsed from argv."""

        def written(v) -> str:  # as typed after --set KEY= (a bare word for a string)
            return v if isinstance(v, str) else toml_value(v)

        previous = self.manifest.get("previous_manifests") or []
        stored = next((m for m in [self.manifest, *previous] if "overrides" in m), None)
        if stored is not None:
            return [(o["key"], written(o["value"])) for o in stored["overrides"]]
        argv = self.manifest.get("argv") or []
        sets = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--set"]
        sets += [a.split("=", 1)[1] for a in argv if a.startswith("--set=")]
        return [(k.strip(), v.strip()) for k, _, v in (s.partition("=") for s in sets)]

    @property
    def profile(self) -> str:
        """The profile its config was run under (``experiment.profile``), or ""."""
        path = self.path / "config.toml"
        try:
            raw, _ = read_toml(path)
        except ConfigError:
            return ""
        return str(raw.get("experiment", {}).get("profile", ""))

    @property
    def commit(self) -> str:
        git = self.manifest.get("git") or {}
        sha = (git.get("commit") or "")[:10]
        return sha + ("+dirty" if git.get("dirty") else "") if sha else "unknown"


@dataclass(frozen=True)
class Finding:
    claim: str
    paper: str
    ours: str
    verdict: str
    reason: str
    run: Run | None = None


def load_run(path: str | Path) -> Run:
    """Raises ``saved.MissingData`` naming what is missing."""
    path = Path(path)
    manifest_path = path / "manifest.json"
    manifest = json.loads(manifest_path.read_text("utf-8")) if manifest_path.is_file() else {}
    return Run(path, saved.kind(path), saved.results(path), manifest)


def _f(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "n/a"
    return f"{v:.{digits}f}" if isinstance(v, (int, float)) else str(v)


def _ms(mean, sd, digits: int = 2) -> str:
    return f"{_f(mean, digits)} ± {_f(sd, digits)}"


# ---------------------------------------------------------------------------
# The CTRNN studies.


def fig1(run: Run) -> list[Finding]:
    cc, ad = run.results["center_crossing"], run.results["adaptive"]
    ours = (
        f"center-crossing: {cc['n_attractors']} attractors ({cc['n_fixed_point_attractors']} "
        f"fixed points), {cc['fraction_limit_cycle']:.2f} of {cc['n_initial_states']} starts "
        f"on a limit cycle; adaptive: {ad['n_attractors']} attractor(s), "
        f"{ad['fraction_limit_cycle']:.2f} of starts on a limit cycle"
    )
    if cc["n_attractors"] >= 2 and ad["fraction_limit_cycle"] == 1 and ad["n_attractors"] == 1:
        verdict, reason = REPRODUCED, ""
    elif ad["fraction_limit_cycle"] >= 0.9:
        verdict, reason = PARTLY, "the adaptive network misses the cycle from some starts"
    else:
        verdict, reason = NOT, "the adaptive network does not oscillate from most starts"
    paper = (
        "a center-crossing CTRNN reaches different attractors, mostly fixed points, "
        "depending on its initial state; with run-time adaptive biases the same network "
        "reaches one limit cycle from every start"
    )
    return [Finding("Fig. 1", paper, ours, verdict, reason, run)]


def fig2(run: Run) -> list[Finding]:
    noisy = [n for n in run.results["noise"] if n["variance"] > 0]
    ours = "; ".join(
        f"σ² = {n['variance']:g}: {n['fraction_limit_cycle']:.2f} of {n['runs']} runs keep the "
        f"cycle, period {_f(n['period_mean'], 1)}"
        for n in run.results["noise"]
    )
    kept = min((n["fraction_limit_cycle"] for n in noisy), default=0.0)
    if noisy and kept == 1:
        verdict, reason = REPRODUCED, ""
    elif kept >= 0.5:
        verdict, reason = PARTLY, "some noisy runs lose the limit cycle"
    else:
        verdict, reason = NOT, "most noisy runs lose the limit cycle"
    paper = "the adaptive network keeps its limit cycle under node noise of variance 0.05 and 0.1"
    return [Finding("Fig. 2", paper, ours, verdict, reason, run)]


def census(run: Run) -> list[Finding]:
    rows, ok_cc, ok_ad = [], True, True
    for s in run.results["settings"]:
        f = s["fraction_oscillating"]
        rows.append(
            f"N = {s['n_neurons']}, τ ∈ {s['tau_range']}: random {f['random']:.3f}, "
            f"center-crossing {f['center_crossing']:.3f}, adaptive {f['adaptive']:.3f}"
            + (f" (literal Eq. 3: {f['adaptive_literal']:.3f})" if "adaptive_literal" in f else "")
        )
        ok_cc &= f["center_crossing"] > 5 * max(f["random"], 1e-9)
        ok_ad &= f["adaptive"] >= 0.9
    paper = (
        "center-crossing networks oscillate far more often than random ones (Mathayomchan & "
        "Beer, N = 5: 0.266 vs 0.012); with adaptive biases all individuals are rhythmic "
        "(Sect. 7.1)"
    )
    if ok_cc and ok_ad:
        verdict, reason = REPRODUCED, ""
    elif ok_cc:
        verdict, reason = PARTLY, "fewer than 90% of the adaptive networks oscillate"
    else:
        verdict, reason = NOT, "center-crossing networks are not 5x as often oscillating"
    return [Finding("Oscillation census", paper, "; ".join(rows), verdict, reason, run)]


# ---------------------------------------------------------------------------
# Table 2 and Fig. 5.

_ORDER = ("random", "center_crossing", "adaptive")  # Table 2's ranking: a claim, not the registry


def table2(run: Run) -> list[Finding]:
    st, paper_t = run.results["strategies"], run.results["paper"]
    have = [s for s in _ORDER if s in st]
    ours = "; ".join(
        f"{s}: best {_ms(st[s]['best_mean'], st[s]['best_std'])}, average "
        f"{_ms(st[s]['average_mean'], st[s]['average_std'])} ({st[s]['runs']} runs)"
        for s in have
    )
    paper = "; ".join(
        f"{s}: best {_ms(*paper_t[s]['best'])}, average {_ms(*paper_t[s]['average'])}"
        for s in _ORDER
    )
    out = []
    if len(have) == 3:
        order_best = [st[s]["best_mean"] for s in _ORDER]
        order_avg = [st[s]["average_mean"] for s in _ORDER]
        holds = [o == sorted(o) for o in (order_best, order_avg)]
        tests = {(t["a"], t["b"], t["measure"]): t["p"] for t in run.results.get("tests", [])}
        p_best = tests.get(("random", "adaptive", "best"), float("nan"))
        if all(holds) and p_best < 0.05:
            verdict, reason = REPRODUCED, "ordering random < center-crossing < adaptive holds"
        elif all(holds):
            verdict = PARTLY
            reason = (
                "ordering random < center-crossing < adaptive holds for both measures, but "
                + ("random vs adaptive best is not significant (p >= 0.05)" if p_best >= 0.05
                   else "no test of random vs adaptive best")
            )  # fmt: skip
        elif holds[0] or holds[1]:
            measure = "best" if holds[0] else "average"
            verdict, reason = PARTLY, f"the ordering holds for the {measure} fitness only"
        else:
            verdict, reason = NOT, "the ordering of the strategies differs"
        reason += (
            f" (Mann-Whitney p, random vs adaptive best: {p_best:.2g}); absolute distances "
            "depend on our solver and body, not ODE's"
        )
        out.append(Finding("Table 2", paper, ours, verdict, reason, run))
        out.append(fig5(run))
    osc = st.get("adaptive", {}).get("oscillating_first")
    if osc is not None:
        verdict = REPRODUCED if osc >= 0.95 else PARTLY if osc >= 0.7 else NOT
        out.append(
            Finding(
                "All adaptive individuals rhythmic (Sect. 7.1)",
                "with run-time adaptive biases all individuals of the population oscillate",
                f"{osc:.2f} of the adaptive generation-0 networks oscillate (episode run)",
                verdict,
                "" if verdict == REPRODUCED else "some adaptive networks settle to fixed points",
                run,
            )
        )
    return out


def fig5(run: Run) -> Finding:
    path = run.path / "tables" / "fig5.csv"
    paper = (
        "mean best and average fitness per generation: adaptive above center-crossing above "
        "random, adaptive reaching high fitness in fewer generations"
    )
    if not path.is_file():
        return Finding("Fig. 5", paper, f"{path} missing", NOT_RUN, "no Fig. 5 data", run)
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    marks = sorted({len(rows) // 4, len(rows) // 2, len(rows) - 1})
    ours = "; ".join(
        f"gen {rows[g]['generation']}: "
        + ", ".join(
            f"{s} {float(rows[g][f'{s}_best']):.2f} (avg {float(rows[g][f'{s}_average']):.2f})"
            for s in _ORDER
        )
        for g in marks
    )

    def ordered(g: int, measure: str) -> bool:
        v = [float(rows[g][f"{s}_{measure}"]) for s in _ORDER]
        return v[0] <= v[1] <= v[2]

    best_ok = [ordered(g, "best") for g in marks]
    average_ok = ordered(marks[-1], "average")
    if all(best_ok) and average_ok:
        verdict, reason = REPRODUCED, ""
    elif best_ok[-1]:
        verdict = PARTLY
        reason = (
            "the best curves are ordered as in the paper at the end"
            + ("" if all(best_ok) else ", not at every quarter")
            + ("" if average_ok else "; the average curves are not")
        )
    else:
        verdict, reason = NOT, "the best curves are not ordered as in the paper at the end"
    return Finding("Fig. 5", paper, ours, verdict, reason, run)


# ---------------------------------------------------------------------------
# The paper experiments (runner.experiments.paper).


def _rows(run: Run) -> list[dict]:
    return run.results.get("rows", [])


def _walk_text(row: dict) -> str:
    return (
        f"best {_ms(row['best_mean'], row['best_std'])} m, average "
        f"{_ms(row['average_mean'], row['average_std'])} m over {row['runs']} runs; walkers "
        f"{row['walkers']}/{row['runs']}; champion {_f(row['champion_fitness'], 2)} m "
        f"(ended: {row['champion_ended']}), hip period {_f(row['champion_hip_period'], 1)} "
        "iterations"
    )


def _walks(run: Run, claim: str, paper: str) -> Finding:
    row = _rows(run)[0]
    best = run.results["points"][0]["best"]
    rhythmic = best["hip"]["rhythmic"]
    # The claim is walking; rhythmic activations alone are the separate Sect. 7.1 claim.
    if row["walkers"] > 0 and rhythmic:
        verdict, reason = REPRODUCED, ""
    elif row["walkers"] > 0:
        verdict, reason = PARTLY, "a champion walks, but its hip activations are not rhythmic"
    else:
        verdict = NOT
        reason = "no champion is a stable walker" + (
            " (their activations are rhythmic)" if rhythmic else ""
        )
    d = run.results["protocol"]["walker_distance"]
    return Finding(claim, paper, _walk_text(row) + f" ({WALKER_NOTE.format(d=d)})", verdict,
                   reason, run)  # fmt: skip


def fig6(run: Run) -> list[Finding]:
    paper = (
        "an evolved adaptive CTRNN (coef 0.01) walks the simple biped on flat ground, with "
        "rhythmic hip and knee activations (swing and stand phases)"
    )
    return [_walks(run, "Fig. 6 (flat)", paper)]


def fig7(run: Run) -> list[Finding]:
    paper = "the simple biped also walks up an 8.6° slope (coef 0.01), in a stable posture"
    return [_walks(run, "Fig. 7 / slope", paper)]


def fig8(run: Run) -> list[Finding]:
    paper = "the complete biped walks (coef 0.005)"
    out = [_walks(run, "Fig. 8 (complete biped)", paper)]
    best = run.results["points"][0]["best"]
    period, cycle = best["hip"]["period"], best["hip"]["cycle_period"]
    body = (best.get("replay") or {}).get("body_cycle_period")
    ours = (
        f"{_f(period, 1)} iterations (hip activations' spectral peak); cycle detection "
        f"{_f(cycle, 1)}; the body's hip angle {_f(body, 1)}"
    )
    if isinstance(period, (int, float)):
        err = abs(period - 76) / 76
        verdict = REPRODUCED if err <= 0.25 else PARTLY if err <= 0.5 else NOT
        reason = "" if verdict == REPRODUCED else f"{err:.0%} from 76 (the GA tunes the period)"
    else:
        verdict, reason = NOT, "the champion's hip nodes have no measurable period"
    out.append(Finding("Fig. 8: gait cycle", "76 network iterations per gait cycle (both legs)",
                       ours, verdict, reason, run))  # fmt: skip
    return out


def _by_coef(run: Run) -> list[dict]:
    return sorted(_rows(run), key=lambda r: r["coef"])


def fig9(run: Run) -> list[Finding]:
    rows = _by_coef(run)
    ours = "; ".join(
        f"coef {r['coef']:g}: hip {_f(r['hip_hz_mean'], 2)} Hz, knee {_f(r['knee_hz_mean'], 2)} "
        f"Hz ({r['rhythmic']}/{r['runs']} champions rhythmic)"
        for r in rows
    )
    hip = [r["hip_hz_mean"] for r in rows]
    ok = [h is not None for h in hip]
    rising = all(ok) and all(b > RISE * a for a, b in zip(hip, hip[1:], strict=False))
    top = all(ok) and len(hip) > 1 and hip[-1] > RISE * min(hip[:-1])
    verdict = REPRODUCED if rising else PARTLY if top else NOT
    reason = {
        REPRODUCED: "",
        PARTLY: "the highest coef is the fastest, but the frequency does not rise at every step",
        NOT: "the frequency does not rise with coef",
    }[verdict]
    if not all(ok):
        reason = "no rhythmic champion at some coef"
    paper = "the hip and knee activations' frequency rises with coef (0.005, 0.01, 0.1)"
    ours += f" (mean over rhythmic champions; rising: each > {RISE:g} x the previous)"
    return [Finding("Fig. 9", paper, ours, verdict, reason, run)]


def fig10(run: Run) -> list[Finding]:
    rows = _by_coef(run)
    ours = "; ".join(
        f"coef {r['coef']:g}: best {_f(r['best_mean'], 2)}, average {_f(r['average_mean'], 2)}"
        for r in rows
    )
    mid = [r["average_mean"] for r in rows if 0.05 <= r["coef"] <= 0.2]
    low = [r["average_mean"] for r in rows if r["coef"] < 0.05]
    high = [r["average_mean"] for r in rows if r["coef"] > 0.2]
    peak = max(mid) if mid else float("nan")
    parts = [bool(low) and max(low) < peak, bool(high) and max(high) < peak]
    verdict = REPRODUCED if all(parts) else PARTLY if any(parts) else NOT
    reason = "; ".join(
        text
        for ok, text in zip(
            parts,
            ("coef < 0.05 not lower than 0.05-0.2", "coef > 0.2 not lower than 0.05-0.2"),
            strict=True,
        )
        if not ok
    )
    paper = (
        "average fitness lower for coef < 0.05 and worse for coef > 0.2 than in between "
        "(10 runs x 100 x 120 per value); a high-fitness walker can appear at 0.3"
    )
    return [Finding("Fig. 10", paper, ours + " (final generation, mean over runs)", verdict,
                    reason, run)]  # fmt: skip


def mass(run: Run) -> list[Finding]:
    rows = _rows(run)
    ours = "; ".join(
        f"{r.get('biped', '?')} x{r.get('mass_scale', 1):g}: walkers {r['walkers']}/{r['runs']}, "
        f"best {_f(r['best_mean'], 2)} m"
        for r in rows
    )
    simple = [r for r in rows if r.get("biped") == "simple"]
    complete = [r for r in rows if r.get("biped") == "complete"]
    ok_simple = bool(simple) and all(r["walkers"] > 0 for r in simple)
    ok_complete = (
        bool(complete)
        and all(r["walkers"] > 0 for r in complete if r["mass_scale"] <= 2)
        and all(r["walkers"] == 0 for r in complete if r["mass_scale"] > 2)
    )
    verdict = (
        REPRODUCED if ok_simple and ok_complete else PARTLY if ok_simple or ok_complete else NOT
    )
    if rows and not any(r["walkers"] for r in rows):
        reason = "no walker at any mass, so the mass limits cannot show"
    else:
        lacking = [f"x{r['mass_scale']:g}" for r in simple if r["walkers"] == 0]
        wrong = [f"x{r['mass_scale']:g}" for r in complete
                 if (r["walkers"] > 0) != (r["mass_scale"] <= 2)]  # fmt: skip
        reason = "; ".join(
            t
            for ok, t in ((ok_simple, f"no simple walker at {', '.join(lacking) or 'any scale'}"),
                          (ok_complete, "the complete biped's walkers do not match 'up to x2' "
                                        f"at {', '.join(wrong) or 'any scale'}"))
            if not ok
        )  # fmt: skip
    d = run.results["protocol"]["walker_distance"]
    paper = (
        "the simple biped gives stable walkers up to mass x10; the complete biped not when "
        "its masses are multiplied by more than 2"
    )
    return [Finding("Mass", paper, f"{ours} ({WALKER_NOTE.format(d=d)})", verdict, reason, run)]


PAPER_CLAIMS: dict[str, Callable[[Run], list[Finding]]] = {
    "fig6": fig6,
    "fig7": fig7,
    "fig8": fig8,
    "fig9": fig9,
    "fig10": fig10,
    "mass": mass,
}
KINDS: dict[str, Callable[[Run], list[Finding]]] = {
    "fig1_initial_conditions": fig1,
    "fig2_noise": fig2,
    "oscillation_census": census,
    "table2_strategies": table2,
}
# Every claim, in the report's order, with the command that tests it.
CLAIMS = (
    ("Fig. 1", "cpg run experiments/fig1_initial_conditions.toml"),
    ("Fig. 2", "cpg run experiments/fig2_noise.toml"),
    ("Oscillation census", "cpg run experiments/oscillation_census.toml"),
    ("All adaptive individuals rhythmic (Sect. 7.1)", "cpg run experiments/table2_strategies.toml"),
    ("Table 2", "cpg run experiments/table2_strategies.toml"),
    ("Fig. 5", "cpg run experiments/table2_strategies.toml"),
    ("Fig. 6 (flat)", "cpg run experiments/fig6_flat.toml"),
    ("Fig. 7 / slope", "cpg run experiments/fig7_slope.toml"),
    ("Fig. 8 (complete biped)", "cpg run experiments/fig8_complete.toml"),
    ("Fig. 8: gait cycle", "cpg run experiments/fig8_complete.toml"),
    ("Fig. 9", "cpg run experiments/fig9_coef_activation.toml"),
    ("Fig. 10", "cpg run experiments/fig10_coef_sweep.toml"),
    ("Mass", "cpg run experiments/mass.toml"),
)


def findings_of(run: Run) -> list[Finding]:
    if run.kind == "paper_evolution":
        builder = PAPER_CLAIMS.get(run.results.get("claim", ""))
    else:
        builder = KINDS.get(run.kind)
    return builder(run) if builder else []
