"""``cpg report DIR...``: the reproduction report (``docs/reproduction.md``) from saved results.

For every claim of Santos & Campo (2012) that an experiment tests, the report gives the
paper's number or statement, ours, the run directory and the command that made it, and
a verdict (reproduced / partly / not, or "not run" when no directory given holds it)
with the reason for any difference: the claims and their rules are ``runner.claims``.
It reads only what runs saved (``manifest.json``, ``results.json``, ``tables/*.csv``);
nothing is simulated.

The report cites the directories it is given, every one of them. So that it does not
go stale unseen, it also looks at the finished runs beside them (the other directories
of their parent folders) and says, for each claim, which runs of it finished after the
one it cites (``newer``), or, for a claim not run, which runs of it exist there.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from datetime import datetime, timezone
from pathlib import Path

from runner import saved
from runner.claims import CLAIMS, NOT_RUN, Finding, Run, findings_of, load_run
from runner.config.loader import ConfigError, read_toml
from runner.experiments import bodies
from runner.rundir import MANIFEST, RESULTS

DEFAULT_OUT = Path("docs/reproduction.md")


# ---------------------------------------------------------------------------
# The document.


def finished(run: Run) -> datetime | None:
    """When the run finished (its manifest's ``finished``; UTC when it names no zone), or
    None if it does not say."""
    try:
        when = datetime.fromisoformat(run.manifest["finished"])
    except (KeyError, TypeError, ValueError):
        return None
    return when if when.tzinfo else when.replace(tzinfo=timezone.utc)


def claims_of(run: Run) -> set[str]:
    """The claims a run tests (none where its results do not read as its kind's)."""
    try:
        return {f.claim for f in findings_of(run)}
    except (KeyError, TypeError, ValueError, IndexError, AttributeError):
        return set()


def beside(runs: list[Run]) -> list[Run]:
    """The run directories with results beside ``runs`` (in their parent directories),
    not among them, named as their parents were given (``runs/x``)."""
    given = {r.path.resolve() for r in runs}
    parents = {r.path.resolve().parent: r.path.parent for r in runs}
    out = []
    for resolved in sorted(parents):
        for d in sorted(resolved.iterdir()):
            if d in given or not (d / RESULTS).is_file() or not (d / MANIFEST).is_file():
                continue
            try:
                out.append(load_run(parents[resolved] / d.name))
            except (saved.MissingData, OSError, ValueError):  # unreadable: not a run
                continue
    return out


def newer(f: Finding, pool: list[Run], claims: dict[Path, set[str]]) -> list[Run]:
    """The runs of ``pool`` that test ``f``'s claim and finished after ``f``'s run, newest
    first; for a claim not run, every run of ``pool`` that tests it."""
    of_claim = [r for r in pool if f.claim in claims[r.path]]
    if f.run is None:
        out = of_claim
    else:
        when = finished(f.run)
        out = [r for r in of_claim if when and finished(r) and finished(r) > when]
    oldest = datetime.min.replace(tzinfo=timezone.utc)
    return sorted(out, key=lambda r: finished(r) or oldest, reverse=True)


def build(
    runs: list[Run],
    notes: str = "",
    notes_path: str | Path | None = None,
    others: list[Run] = (),
) -> str:
    """The Markdown report of ``runs`` (same runs, same text: no date of its own), with
    ``notes`` (Markdown written by hand: how the runs were made) appended. ``others``
    (``beside``) are runs not reported: a claim's newer runs among them and among ``runs``
    are named next to the run cited."""
    found: dict[str, list[Finding]] = {}
    for run in runs:
        for f in findings_of(run):
            found.setdefault(f.claim, []).append(f)
    pool = [*runs, *others]
    claims = {r.path: claims_of(r) for r in pool}
    given = {r.path for r in runs}
    order = [c for c, _ in CLAIMS] + [c for c in found if c not in dict(CLAIMS)]
    commands = dict(CLAIMS)
    rows, sections = [], []
    for claim in order:
        for f in found.get(claim) or [Finding(claim, "", "", NOT_RUN, "no run directory given")]:
            later = newer(f, pool, claims)
            where = f"`{f.run.path}`" if f.run else f"`{commands.get(claim, '')}`"
            if later:
                paths = ", ".join(f"`{r.path}`" for r in later)
                where += f" ({'newer' if f.run else 'run'}: {paths})"
            rows.append(f"| {_title(f)} | {f.verdict} | {where} |")
            sections.append(_section(f, commands.get(claim, "")) + _newer_text(f, later, given))
    sources = sorted({str(r.path) for r in runs})
    lines = [
        "# Reproduction report: Santos & Campo (2012)",
        "",
        "Written by `cpg report` from saved results only (`manifest.json`, `results.json`, "
        "`tables/*.csv` of each run directory); nothing here was simulated for the report. "
        "Regenerate with:",
        "",
        "```sh",
        "cpg report "
        + " ".join(shlex.quote(s) for s in sources)
        + (f" --notes {shlex.quote(str(notes_path))}" if notes_path is not None else ""),
        "```",
        "",
        "Verdicts: **reproduced** (the paper's statement holds by the rule given), **partly** "
        "(part of it holds), **not** (it does not), **not run** (no run directory given). "
        "Distances are ours: our rigid-body solver and bodies follow Table 1 but are not ODE, "
        "so the paper's absolute numbers are context, and the verdicts judge its statements "
        "(orderings, trends, walking or not). The rules and their reasons: "
        "`docs/interpretation.md`, sections CTRNN studies, Evolution and Paper experiments.",
        "",
        "## Summary",
        "",
        "| claim | verdict | run directory (or the command that tests it) |",
        "|---|---|---|",
        *rows,
        "",
        "## Claims",
        *sections,
    ]
    lines += beyond(runs)
    if notes.strip():
        lines += ["", notes.strip()]
    return "\n".join(lines).rstrip() + "\n"


def _ground(run: Run) -> str:
    """The run's ``physics.ground`` as its saved config.toml gives it ("plane" if unsaid)."""
    try:
        physics = read_toml(run.path / "config.toml")[0].get("physics", {})
    except (ConfigError, OSError):
        return "unknown"
    return str(physics.get("ground", "plane"))


def beyond(runs: list[Run]) -> list[str]:
    """The section "Beyond the paper: co-evolution" (issue 25): for each run given whose
    champions carry evolved bodies, its ground and its per-arm table of held-out walking,
    distance, steps climbed (stairs) and evolved dimensions with the Mann-Whitney tests
    between the arms (``runner.experiments.bodies.table``, from its results.json); none:
    no section."""
    co = [r for r in runs if r.kind == "paper_evolution"
          and bodies.has_bodies(r.results.get("points", []))]  # fmt: skip
    if not co:
        return []
    out = [
        "",
        "## Beyond the paper: co-evolution",
        "",
        "The paper's Sect. 8 names its next step: co-evolve the morphology (leg and foot "
        "dimensions) with the adaptive networks, for difficult surfaces such as stairs. "
        "Each run below compares controller-only arms on fixed bodies with an arm whose "
        "body is evolved too ([morphology]), every arm under the same profile. The "
        'answer and its reading: `docs/interpretation.md`, "Beyond the paper: '
        'co-evolution".',
    ]
    for r in sorted(co, key=lambda r: str(r.path)):
        table = bodies.table(r.results["points"]).split("\n", 1)[1].strip()
        out += [
            "",
            f"### `{r.path}` (ground: {_ground(r)})",
            "",
            f"Made by `{r.command}`"
            + (f" (variant: {', '.join(r.setup_changes)})" if r.setup_changes else "")
            + f", commit {r.commit}.",
            "",
            table,
        ]
    return out


def _title(f: Finding) -> str:
    """The claim, and the overrides of a variant run (one that changes the paper's setup)."""
    changes = f.run.setup_changes if f.run else []
    return f.claim + (" — variant: " + ", ".join(f"`{v}`" for v in changes) if changes else "")


def _section(f: Finding, command: str) -> str:
    changes = f.run.setup_changes if f.run else []
    out = ["", f"### {_title(f)}", ""]
    if f.run is None:
        out.append(
            f"- **Verdict**: {NOT_RUN}. Run `{command}`, then `cpg report` on its directory."
        )
        return "\n".join(out)
    status = f.run.manifest.get("status", "unknown")
    finished = f.run.manifest.get("finished", "")
    verdict = f"{f.verdict}" + (f": {f.reason}" if f.reason else "")
    out += [
        f"- **Paper**: {f.paper}.",
        f"- **Ours**: {f.ours}.",
        f"- **Verdict**: {verdict}."
        + (
            (
                f" This run is under the `{f.run.profile}` profile (experiments/profiles/"
                f"{f.run.profile}.toml; docs/interpretation.md, Walkers): the paper's "
                "experiment on the readings under which bipeds walk, not the literal reading."
                if f.run.profile
                else " This run changes the paper's setup (the variant above): read it as a "
                "diagnosis, not as the paper's experiment."
            )
            if changes
            else ""
        ),
        f"- **Run**: `{f.run.path}` ({f.run.kind}, status {status}"
        + (f", finished {finished}" if finished else "")
        + f", commit {f.run.commit}); made by `{f.run.command}`.",
    ]
    return "\n".join(out)


def _newer_text(f: Finding, later: list[Run], given: set[Path]) -> str:
    """The section's line on the claim's runs that finished after the one cited (or, for
    a claim not run, that exist beside the runs given)."""
    if not later:
        return ""
    items = []
    for r in later:
        when = r.manifest.get("finished")
        about = [f"finished {when}"] if when else []
        if r.setup_changes:
            about.append("variant: " + ", ".join(f"`{v}`" for v in r.setup_changes))
        about.append("in this report" if r.path in given else "not in this report")
        items.append(f"`{r.path}` ({', '.join(about)}; made by `{r.command}`)")
    if f.run is None:
        return "\n- **Runs of this claim beside those given**: " + "; ".join(items) + "."
    return (
        "\n- **Newer run**: this claim was run again after the run cited here: "
        + "; ".join(items)
        + ". The verdict above is the cited run's."
    )


def write(
    dirs: list[str | Path], out: str | Path = DEFAULT_OUT, notes: str | Path | None = None
) -> Path:
    """Build the report of run directories ``dirs`` (and the Markdown file ``notes``, if
    given) into ``out`` (atomically)."""
    notes_text = ""
    if notes is not None:
        try:
            notes_text = Path(notes).read_text("utf-8")
        except OSError as e:
            raise saved.MissingData(f"{notes}: cannot read the notes file ({e.strerror})") from e
    runs = [load_run(d) for d in dirs]
    others = beside(runs)
    for run in runs:
        if not findings_of(run):
            claim = run.results.get("claim", "") if isinstance(run.results, dict) else ""
            print(f"cpg report: {run.path}: no claim of the paper in it (kind {run.kind!r}"
                  + (f", claim {claim!r}" if claim else "") + ")", file=sys.stderr)  # fmt: skip
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(build(runs, notes_text, notes, others), encoding="utf-8")
    tmp.replace(out)
    return out


def _args_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories (any kinds)")
    p.add_argument(
        "-o", "--out", default=str(DEFAULT_OUT), help=f"the report (default {DEFAULT_OUT})"
    )
    p.add_argument(
        "--notes",
        metavar="FILE.md",
        help="Markdown appended to the report: which runs were reduced and how, by hand",
    )


def cmd_report(args: argparse.Namespace) -> int:
    try:
        out = write(args.dirs, args.out, args.notes)
    except saved.MissingData as e:
        print(f"cpg report: {e}", file=sys.stderr, flush=True)
        return 2
    except (KeyError, TypeError) as e:
        print(f"cpg report: unexpected results.json content: {type(e).__name__}: {e}",
              file=sys.stderr, flush=True)  # fmt: skip
        return 1
    print(out)
    return 0
