"""The paper experiments (Figs. 6-10, mass): their files, toy runs through the CLI, the report.

Each experiment file carries three recipes in its header: the full protocol (the file as
it is), ``# quick`` (minutes) and ``# toy`` (seconds: the test-only chain body). The toy
recipes run here through ``cpg run`` in process, then ``cpg report`` reads what they
saved. The report's verdict rules are checked on hand-made results.
"""

from __future__ import annotations

import csv
import json
import re
import shlex
import shutil
from pathlib import Path

import pytest

from runner import claims, cli
from runner.config.schema import load_config, sweep_points
from runner.experiments import paper

ROOT = Path(__file__).resolve().parents[2]
FILES = {
    "fig6_flat": "fig6",
    "fig7_slope": "fig7",
    "fig8_complete": "fig8",
    "fig9_coef_activation": "fig9",
    "fig10_coef_sweep": "fig10",
    "mass": "mass",
}


def recipe(name: str, which: str) -> list[str]:
    """The ``--set`` arguments of a file's ``# quick`` or ``# toy`` header line."""
    text = (ROOT / "experiments" / f"{name}.toml").read_text()
    line = re.search(rf"^# {which}[^:]*:(.*)$", text, re.M).group(1)
    args = shlex.split(line)
    start = args.index("--set") if "--set" in args else len(args)
    return args[start:]


def sets(args: list[str]) -> list[str]:
    return [a for a in args[1::2]] if args[::2] == ["--set"] * (len(args) // 2) else []


@pytest.mark.parametrize("name", FILES)
def test_files_follow_the_paper_and_their_recipes_validate(name):
    path = ROOT / "experiments" / f"{name}.toml"
    cfg = load_config(path)
    assert cfg.experiment.kind == "paper_evolution" and cfg.analysis.claim == FILES[name]
    assert cfg.evolution.strategies == ("adaptive",)
    assert (cfg.evolution.population, cfg.evolution.generations) == (100, 120)
    points = [p for _, p in sweep_points(cfg)]
    for which, most in (("quick", 2 * 20 * 5), ("toy", 2 * 6 * 2)):
        small = load_config(path, sets(recipe(name, which)))
        e = small.evolution
        assert e.runs * e.population * e.generations <= most, which
        assert len(sweep_points(small)) <= len(points)
    coefs = sorted({p.ctrnn.coef for p in points})
    bodies = [(p.physics.biped, p.physics.mass_scale) for p in points]
    expected = {
        "fig6": (coefs == [0.01] and bodies == [("simple", 1.0)]),
        "fig7": (coefs == [0.01] and points[0].physics.slope_deg == 8.6),
        "fig8": (coefs == [0.005] and bodies == [("complete", 1.0)]),
        "fig9": coefs == [0.005, 0.01, 0.1],
        "fig10": set(coefs) >= {0.005, 0.01, 0.05, 0.1, 0.2, 0.3} and cfg.evolution.runs == 10,
        "mass": set(bodies)
        >= {("simple", m) for m in (1.0, 2.0, 5.0, 10.0)} | {("complete", 1.0), ("complete", 2.0)},
    }
    assert expected[FILES[name]]


TOY_RUNS = ("fig6_flat", "fig9_coef_activation", "mass", "walkers_screen", "robust_screen_min")


@pytest.fixture(scope="module")
def toy_runs(tmp_path_factory):
    """The toy recipes of three files (unswept, a coef sweep, the zipped mass file with
    its lists overridden) through ``cpg run``, in process. The mass toy keeps one mass:
    each further body compiles the episode kernel again (a minute or two), which the
    sweep of a body key does not need to show."""
    tmp = tmp_path_factory.mktemp("paper")
    out = {}
    for name in TOY_RUNS:
        argv = ["run", str(ROOT / "experiments" / f"{name}.toml"), *recipe(name, "toy")]
        if name != "fig6_flat":  # the replays' filmstrips are drawn once, for fig6
            argv += ["--set", "analysis.replay_frames=false"]
        if name == "mass":
            argv += ["--set", "physics.mass_scale=[1]"]
        argv += ["--out", str(tmp / name), "--quiet"]
        assert cli.main(argv) == cli.EXIT_OK, (tmp / name / "error.log").read_text()
        out[name] = tmp / name
    return out


def test_toy_screen_writes_main_effects(toy_runs):
    """The walker screen's 2^(7-3) design plus its literal reference point: every point
    run, the reference left out of the main effects, one effect per swept key."""
    d = toy_runs["walkers_screen"]
    res = json.loads((d / "results.json").read_text())
    screen = res["screen"]
    assert len(screen["points"]) == 17
    keys = {e["key"] for e in screen["main_effects"]}
    assert keys == {"coef", "net_steps", "foot_segment_length", "armature", "height_of",
                    "mapping", "max_velocity"}  # fmt: skip
    for e in screen["main_effects"]:
        assert len(e["levels"]) == 2  # the reference point's third sole is not a level
        assert 0.0 <= min(e["walker_fraction_by_level"]) <= 1.0
    assert (d / "tables" / "main_effects.md").is_file()
    assert (d / "figures" / "main_effects.png").is_file()
    for c in res["points"][0]["champions"]:
        assert c["gait_class"] in ("walker", "shuffler", "lunger", "faller")


def test_toy_robust_screen_measures_held_out_walking(toy_runs):
    """The robust screen's 2 x 2 design (trials x training noise): every point's champions
    carry their held-out robustness, and the screen's responses include it."""
    res = json.loads((toy_runs["robust_screen_min"] / "results.json").read_text())
    screen = res["screen"]
    assert len(screen["points"]) == 4
    assert {e["key"] for e in screen["main_effects"]} == {"noise_variance", "trials"}
    for p in screen["points"]:
        assert 0.0 <= p["heldout_walk_fraction"] <= 1.0 and p["robust_fraction"] == 0.0
    for point in res["points"]:
        for c in point["champions"]:
            rob = c["robustness"]
            assert rob["trials"] == 16 and rob["noise_variance"] == 1e-4
            assert rob["walkers"] == 0 and rob["robust"] is False  # the chain has no feet
    assert [r["robust_walkers"] for r in res["rows"]] == [0, 0, 0, 0]


def test_toy_unswept_run(toy_runs):
    d = toy_runs["fig6_flat"]
    res = json.loads((d / "results.json").read_text())
    assert res["claim"] == "fig6" and res["sweep"] == {} and len(res["points"]) == 1
    best = res["points"][0]["best"]
    assert best["replay"]["bit_identical"] is True
    assert best["fitness"] == best["fitness_recorded"]
    assert (d / "replays" / f"{best['key']}.npz").is_file()
    assert (d / "figures" / f"cycle_{best['key']}.png").is_file()
    assert best["hip"]["period"] > 0 and best["hip"]["share"] > 0


def test_toy_sweep_runs_each_point_in_its_directory(toy_runs):
    d = toy_runs["fig9_coef_activation"]
    res = json.loads((d / "results.json").read_text())
    assert res["sweep"] == {"ctrnn.coef": [0.005, 0.01, 0.1]}
    assert [p["dir"] for p in res["points"]] == [
        "points/coef=0.005",
        "points/coef=0.01",
        "points/coef=0.1",
    ]
    for p in res["points"]:
        point_cfg = load_config(d / p["dir"] / "config.toml")
        assert point_cfg.sweep == () and point_cfg.ctrnn.coef == p["coef"]
        assert (d / p["dir"] / "champions.npz").is_file()
    with open(d / "generations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["coef"] for r in rows} == {"0.005", "0.01", "0.1"}
    assert len({r["run"] for r in rows}) == 3 * 2  # renumbered across the points
    assert (d / "figures" / "fig10.png").is_file()
    assert (d / "figures" / "fitness_by_point.png").is_file()


def test_toy_mass_points(toy_runs):
    res = json.loads((toy_runs["mass"] / "results.json").read_text())
    assert res["sweep"] == {"physics.mass_scale": [1.0]}
    assert [(r["point"], r["biped"], r["mass_scale"]) for r in res["rows"]] == [
        ("mass_scale=1", "chain", 1.0)
    ]
    assert all(0 <= r["walkers"] <= r["runs"] == 2 for r in res["rows"])
    toy = load_config(ROOT / "experiments" / "mass.toml", sets(recipe("mass", "toy")))
    assert [label for label, _ in sweep_points(toy)] == ["mass_scale=1", "mass_scale=10"]


def test_report_from_the_toy_runs(toy_runs, tmp_path):
    out = tmp_path / "reproduction.md"
    dirs = [str(toy_runs[n]) for n in TOY_RUNS]
    assert cli.main(["report", *dirs, "-o", str(out)]) == cli.EXIT_OK
    text = out.read_text()
    summary = dict(
        re.findall(r"^\| ([^|]+?)(?: — variant: [^|]*)? \| (reproduced|partly|not|not run) \|",
                   text, re.M)
    )  # fmt: skip
    assert "— variant: `physics.biped=chain`" in text  # the toy recipes change the body
    assert summary["Table 2"] == "not run" and summary["Fig. 10"] == "not run"
    for claim in ("Fig. 6 (flat)", "Fig. 9", "Mass"):
        assert summary[claim] != "not run", claim
    assert f"`{toy_runs['fig9_coef_activation']}`" in text
    assert "made by `cpg run " in text
    assert cli.main(["report", str(tmp_path / "nope"), "-o", str(out)]) == cli.EXIT_USAGE
    notes = tmp_path / "notes.md"
    notes.write_text("## How these runs were reduced\n\nBy hand.\n")
    assert cli.main(["report", *dirs, "-o", str(out), "--notes", str(notes)]) == cli.EXIT_OK
    with_notes = out.read_text()
    assert with_notes.startswith(text.split("```sh")[0])
    assert with_notes.rstrip().endswith("By hand.") and f"--notes {notes}" in with_notes
    missing = ["report", *dirs, "-o", str(out), "--notes", str(tmp_path / "none.md")]
    assert cli.main(missing) == cli.EXIT_USAGE
    assert out.read_text() == with_notes  # nothing half-written


def test_resume_runs_only_the_points_not_done(toy_runs, tmp_path):
    d = tmp_path / "sweep"
    shutil.copytree(toy_runs["fig9_coef_activation"], d)
    before = json.loads((d / "results.json").read_text())
    manifest = json.loads((d / "manifest.json").read_text())
    (d / "manifest.json").write_text(json.dumps({**manifest, "status": "interrupted"}))
    (d / "results.json").unlink()
    (d / "points" / "coef=0.1" / "results.json").unlink()
    done_earlier = (d / "points" / "coef=0.005" / "results.json").stat().st_mtime_ns
    assert cli.main(["resume", str(d), "--quiet"]) == cli.EXIT_OK
    assert (d / "points" / "coef=0.005" / "results.json").stat().st_mtime_ns == done_earlier
    assert json.loads((d / "results.json").read_text())["points"] == before["points"]
    assert cli.main(["resume", str(d), "--quiet"]) == cli.EXIT_USAGE  # complete now


# ---------------------------------------------------------------------------
# Verdict rules on hand-made results.


def _run(results: dict, kind: str = "paper_evolution") -> claims.Run:
    return claims.Run(Path("runs/x"), kind, results, {"argv": ["cpg", "run", "x.toml"]})


def _row(**kw) -> dict:
    row = dict(best_mean=1.0, best_std=0.1, average_mean=0.5, average_std=0.1, runs=10)
    row.update(walkers=1, rhythmic=10, hip_hz_mean=1.0, knee_hz_mean=1.0, coef=0.01)
    row.update(champion_fitness=2.0, champion_ended="time", champion_hip_period=76.0)
    row.update(kw)
    return row


def test_the_log_line_names_its_best_the_mean_of_the_runs_best():
    """``cpg run``'s summary line of a point (near the end of ./run's output) gives Table
    2's "best", the mean of the runs' best, under that name, and the champion's fitness
    beside it, so that it is not read as the champion's (results.json's best)."""
    row = _row(strategy="adaptive", best_mean=7.47, champion_fitness=8.445, runs=3)
    row.update(walkers=3, robust_walkers=None, hip_period_mean=43.62)
    assert paper.summary_line("walker_quick", row) == (
        "walker_quick adaptive: mean of the runs' best 7.470 m, champion 8.445 m, average "
        "0.500 m, walkers 3/3, robust walkers n/a/3, hip period 43.6 it"
    )


def _saved_run(root: Path, name: str, claim: str, finished: str, argv_tail=()) -> str:
    """A paper_evolution run directory ``root/name`` of one claim, finished then."""
    d = root / name
    d.mkdir(parents=True)
    best = {"hip": {"period": 80.0, "cycle_period": 80.0, "rhythmic": True}}
    res = {"claim": claim, "rows": [_row()], "protocol": {"walker_distance": 1.0},
           "points": [{"best": best}]}  # fmt: skip
    argv = ["cpg", "run", f"{claim}.toml", *argv_tail, "--out", str(d)]
    manifest = {"experiment": {"kind": "paper_evolution"}, "finished": finished, "argv": argv}
    (d / "results.json").write_text(json.dumps(res))
    (d / "manifest.json").write_text(json.dumps(manifest))
    return str(Path(root.name) / name)


def test_the_report_names_newer_runs_of_a_claim_than_the_one_it_cites(tmp_path, monkeypatch):
    """A report of an old run says that a newer run of its claim lies beside it (in the
    summary and the claim's section), and names the runs of a claim it was not given."""
    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "runs"
    old = _saved_run(runs, "fig8_old", "fig8", "2026-12-16T07:56:21+00:00")
    new = _saved_run(runs, "fig8_new", "fig8", "2026-12-18T10:00:00+00:00",
                     ["--profile", "walkable_complete"])  # fmt: skip
    flat = _saved_run(runs, "fig6_flat", "fig6", "2026-12-17T10:00:00+00:00")
    out = tmp_path / "report.md"
    assert cli.main(["report", old, "-o", str(out)]) == cli.EXIT_OK
    text = out.read_text()
    assert f"| Fig. 8 (complete biped) | reproduced | `{old}` (newer: `{new}`) |" in text
    assert (
        f"- **Newer run**: this claim was run again after the run cited here: `{new}` "
        "(finished 2026-12-18T10:00:00+00:00, not in this report; made by `cpg run fig8.toml "
        f"--profile walkable_complete --out {tmp_path / new}`). The verdict above is the "
        "cited run's."
    ) in text
    assert (
        f"| Fig. 6 (flat) | not run | `cpg run experiments/fig6_flat.toml` (run: `{flat}`) |"
        in text
    )
    assert f"- **Runs of this claim beside those given**: `{flat}` (finished" in text
    assert cli.main(["report", old, new, "-o", str(out)]) == cli.EXIT_OK
    both = out.read_text()
    assert f"`{old}` (newer: `{new}`)" in both and "in this report; made by" in both
    assert f"`{new}` (newer" not in both  # nothing newer than the newest


def _verdict(claim: str, rows: list[dict], **extra) -> str:
    res = {"claim": claim, "rows": rows, "protocol": {"walker_distance": 1.0}, **extra}
    return claims.findings_of(_run(res))[-1].verdict


@pytest.mark.parametrize(
    "hz, verdict",
    [((1.0, 1.5, 2.0), "reproduced"), ((1.0, 1.02, 2.0), "partly"), ((2.0, 1.0, 1.0), "not")],
)
def test_fig9_rule(hz, verdict):
    rows = [_row(coef=c, hip_hz_mean=h) for c, h in zip((0.005, 0.01, 0.1), hz, strict=True)]
    assert _verdict("fig9", rows) == verdict


@pytest.mark.parametrize(
    "average, verdict",
    [
        ((1, 1, 3, 3, 3, 1), "reproduced"),
        ((3, 3, 3, 3, 3, 1), "partly"),
        ((3, 3, 1, 1, 1, 3), "not"),
    ],
)
def test_fig10_rule(average, verdict):
    coefs = (0.005, 0.01, 0.05, 0.1, 0.2, 0.3)
    rows = [_row(coef=c, average_mean=float(a)) for c, a in zip(coefs, average, strict=True)]
    assert _verdict("fig10", rows) == verdict


@pytest.mark.parametrize(
    "walkers, rhythmic, verdict",
    [(1, True, "reproduced"), (1, False, "partly"), (0, True, "not"), (0, False, "not")],
)
def test_walking_rule(walkers, rhythmic, verdict):
    """Figs. 6-8 claim walking: rhythmic activations without a walker are not it."""
    res = {
        "claim": "fig6",
        "rows": [_row(walkers=walkers)],
        "points": [{"best": {"hip": {"rhythmic": rhythmic}}}],
        "protocol": {"walker_distance": 1.0},
    }
    assert claims.findings_of(_run(res))[0].verdict == verdict


def test_a_run_that_changes_the_setup_is_labelled_a_variant():
    argv = ["cpg", "run", "x.toml", "--set", "evolution.runs=5", "--set",
            "physics.foot_segment_length=0.03", "--set=evolution.generations=3"]  # fmt: skip
    run = claims.Run(Path("runs/x"), "paper_evolution", {}, {"argv": argv})
    assert run.setup_changes == ["physics.foot_segment_length=0.03"]
    sized = claims.Run(Path("runs/y"), "paper_evolution", {}, {"argv": argv[:5]})
    assert sized.setup_changes == []
    # the manifest's --set data wins over argv; a resumed run's are its first attempt's
    data = [{"key": "physics.foot_segment_length", "value": 0.1}]
    stored = claims.Run(Path("runs/z"), "paper_evolution", {}, {"argv": argv, "overrides": data})
    assert stored.setup_changes == ["physics.foot_segment_length=0.1"]
    resumed = {"argv": ["cpg", "resume", "runs/z"], "previous_manifests": [{"overrides": data}]}
    assert claims.Run(Path("runs/z"), "paper_evolution", {}, resumed).setup_changes == [
        "physics.foot_segment_length=0.1"
    ]


@pytest.mark.parametrize(
    "walkers, verdict",
    [((3, 2, 1, 1, 2, 1, 0), "reproduced"), ((3, 2, 1, 0, 2, 1, 0), "partly"),
     ((0, 0, 0, 0, 0, 0, 2), "not")],
)  # fmt: skip
def test_mass_rule(walkers, verdict):
    bodies = [("simple", m) for m in (1, 2, 5, 10)] + [("complete", m) for m in (1, 2, 5)]
    rows = [
        _row(biped=b, mass_scale=float(m), walkers=w)
        for (b, m), w in zip(bodies, walkers, strict=True)
    ]
    assert _verdict("mass", rows) == verdict


@pytest.mark.parametrize(
    "period, verdict", [(80.0, "reproduced"), (110.0, "partly"), (20.0, "not"), (None, "not")]
)
def test_fig8_period_rule(period, verdict):
    best = {"hip": {"period": period, "cycle_period": period, "rhythmic": True}}
    assert _verdict("fig8", [_row()], points=[{"best": best}]) == verdict


def _table2(tmp_path, best: dict, p: float, averages=(0.05, 0.1, 0.15), average=None):
    """A table2 run of these mean bests (``average``: the mean averages, default best / 2),
    Mann-Whitney p of random vs adaptive best, and Fig. 5 curves of slopes ``averages``."""
    average = average or {s: b / 2 for s, b in best.items()}
    strategies = {
        s: {"runs": 5, "best_mean": b, "best_std": 0.5, "average_mean": average[s],
            "average_std": 0.2, "oscillating_first": 1.0 if s == "adaptive" else 0.3}
        for s, b in best.items()
    }  # fmt: skip
    paper = {s: {"best": (1.0, 0.1), "average": (0.5, 0.1)} for s in best}
    tests = [{"a": "random", "b": "adaptive", "measure": "best", "p": p}]
    (tmp_path / "tables").mkdir(exist_ok=True)
    rows = [
        "generation,random_best,random_average,center_crossing_best,"
        "center_crossing_average,adaptive_best,adaptive_average"
    ]
    a_r, a_c, a_a = averages
    rows += [f"{g},{0.1 * g},{a_r * g},{0.2 * g},{a_c * g},{0.3 * g},{a_a * g}" for g in range(8)]
    (tmp_path / "tables" / "fig5.csv").write_text("\n".join(rows) + "\n")
    res = {"strategies": strategies, "paper": paper, "tests": tests}
    return claims.Run(tmp_path, "table2_strategies", res, {})


@pytest.mark.parametrize(
    "best, p, verdict",
    [
        ({"random": 1.0, "center_crossing": 2.0, "adaptive": 3.0}, 0.01, "reproduced"),
        ({"random": 1.0, "center_crossing": 2.0, "adaptive": 3.0}, 0.2, "partly"),
        ({"random": 3.0, "center_crossing": 2.0, "adaptive": 1.0}, 0.01, "not"),
    ],
)
def test_table2_and_fig5_rules(tmp_path, best, p, verdict):
    found = {f.claim: f for f in claims.findings_of(_table2(tmp_path, best, p))}
    assert found["Table 2"].verdict == verdict
    assert found["Fig. 5"].verdict == "reproduced"  # adaptive ahead at every quarter
    assert found["All adaptive individuals rhythmic (Sect. 7.1)"].verdict == "reproduced"


@pytest.mark.parametrize(
    "average, p, reason",
    [
        (None, 0.01, "ordering random < center-crossing < adaptive holds"),
        (None, 0.2, "ordering random < center-crossing < adaptive holds for both measures, but "
                    "random vs adaptive best is not significant (p >= 0.05)"),
        (None, float("nan"), "ordering random < center-crossing < adaptive holds for both "
                             "measures, but no test of random vs adaptive best"),
        ((0.5, 0.4, 0.3), 0.01, "the ordering holds for the best fitness only"),
    ],
)  # fmt: skip
def test_table2_reason_says_what_holds(tmp_path, average, p, reason):
    best = {"random": 1.0, "center_crossing": 2.0, "adaptive": 3.0}
    average = average and dict(zip(best, average, strict=True))
    (found,) = [f for f in claims.findings_of(_table2(tmp_path, best, p, average=average))
                if f.claim == "Table 2"]  # fmt: skip
    assert found.reason.split(" (Mann-Whitney p")[0] == reason


def test_fig5_needs_the_average_curves_ordered_too(tmp_path):
    """Best curves ordered but the adaptive population average lowest: partly."""
    best = {"random": 1.0, "center_crossing": 2.0, "adaptive": 3.0}
    run = _table2(tmp_path, best, 0.01, averages=(0.15, 0.1, 0.05))
    found = {f.claim: f for f in claims.findings_of(run)}
    assert found["Fig. 5"].verdict == "partly"
    assert "average curves are not" in found["Fig. 5"].reason
