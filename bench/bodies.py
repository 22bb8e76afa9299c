"""Per-biped bodies against the shared body they replaced (issue 25): what the batch pays
for every biped reading its own masses, anchors and contact points.

    python bench/bodies.py                 # N = 100 and 1000, 1 thread, 400 steps
    python bench/bodies.py --sizes 1000 --threads 2 --reps 3

Workload: ``bench/harness.py``'s (N simple bipeds driven by seeded sinusoidal joint
targets, one kernel launch per episode). Three arms, each in a fresh process:

- ``shared``: the solver before per-biped bodies (``--shared-rev``, default 9e094e5^:
  every biped read the one model's body fields), exported with ``git archive``;
- ``one``: this tree, every biped the model's body (what a fixed-body run does);
- ``own``: this tree, each biped its own body: N morphologies drawn uniformly in the
  co-evolution study's ranges (experiments/coevolution.toml), each standing in its own
  pose, given by ``BipedSim.set_bodies`` (its cost is reported apart, ``set_bodies_s``).

The arms alternate over ``--reps`` rounds and each keeps its best, since the machine is
shared; the 1-minute load average is printed with each row. ``one / shared`` is the cost
of the per-biped reads (the same bodies, the same motion). ``own`` is another motion:
other bodies under the same targets fall and touch otherwise, so its rate is the
workload's, not the reads' (the mean active contacts per biped and step say how much).
Results go to stdout as Markdown and to ``--json`` when given.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
RANGES = {  # experiments/coevolution.toml's [morphology] ranges
    "foot_segment_length": (0.005, 0.15),
    "foot_arc_deg": (2.0, 12.0),
    "thigh_length": (0.3, 0.7),
    "shank_length": (0.3, 0.7),
    "leg_radius": (0.03, 0.07),
    "leg_spacing": (0.1, 0.4),
}


def worker(args) -> dict:
    """One arm at each N: biped-steps/s of the best of ``reps`` episodes."""
    sys.path.insert(0, str(args.root))  # physics from the arm's tree
    sys.path.insert(1, str(HERE))  # bench.harness from this one
    from bench.harness import DT, Workload, _episode_kernel, init_taichi
    from physics.api import BipedSim
    from physics.model import build_model

    init_taichi(args.threads)
    model = build_model("simple")
    kernel = _episode_kernel()
    rows = []
    for n in args.sizes:
        sim = BipedSim(model, n, dt=DT)
        work = Workload(model, n, seed=0)
        bodies, pose, set_s = None, {}, 0.0
        if args.arm == "own":
            rng = np.random.Generator(np.random.PCG64(1))
            draws = [{k: rng.uniform(*r) for k, r in RANGES.items()} for _ in range(n)]
            bodies = [build_model("simple", **d) for d in draws]
            stand = [b.standing_pose() for b in bodies]  # each on its own legs and soles
            names = ("base_pos", "base_quat", "joint_q")
            pose = {k: np.stack(x) for k, x in zip(names, zip(*stand, strict=True), strict=True)}

        def episode(bodies=bodies, pose=pose, sim=sim, work=work):
            sim.reset(**pose)
            t0 = time.perf_counter()
            if bodies is not None:
                sim.set_bodies(bodies)
            t1 = time.perf_counter()
            kernel(sim.model, sim.state, sim.params, work.freq, work.phase, work.amp, 0,
                   args.steps)  # fmt: skip
            sim.errno()  # waits for the launch
            return t1 - t0, time.perf_counter() - t1

        episode()  # compile outside the timing
        sim.reset(**pose)  # an untimed pass in chunks: the mean active contacts per step
        if bodies is not None:
            sim.set_bodies(bodies)
        contacts = []
        for t0 in range(0, args.steps, 20):
            kernel(sim.model, sim.state, sim.params, work.freq, work.phase, work.amp, t0, 20)
            contacts.append(sim.state.n_contacts.to_numpy().mean())
        best = np.inf
        for _ in range(args.reps):
            set_s, run_s = episode()
            best = min(best, run_s)
        rows.append(dict(arm=args.arm, n_envs=n, threads=args.threads, steps=args.steps,
                         steps_per_s=n * args.steps / best, set_bodies_s=set_s,
                         contacts_mean=float(np.mean(contacts)),
                         errors=int((sim.errno() != 0).sum()),
                         loadavg_1min=os.getloadavg()[0]))  # fmt: skip
    return {"rows": rows}


def _export(rev: str, dest: Path) -> None:
    """``physics/`` of git revision ``rev`` into ``dest``."""
    tar = subprocess.run(["git", "-C", str(HERE), "archive", rev, "physics"],
                         check=True, capture_output=True).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(dest)], input=tar, check=True)


def _run(arm: str, root: Path, args) -> list[dict]:
    cmd = [sys.executable, __file__, "--worker", "--arm", arm, "--root", str(root),
           "--sizes", ",".join(map(str, args.sizes)), "--threads", str(args.threads),
           "--steps", str(args.steps), "--reps", "1"]  # fmt: skip
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["rows"]


def report(best: dict, rev: str) -> str:
    lines = [
        f"| N | threads | shared ({rev}) steps/s | one body | own bodies | one / shared | "
        "own / shared | own / one | set_bodies (s) | contacts per biped (shared / one / own) "
        "| load (1 min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n in sorted({k[1] for k in best}):
        s, o, w = (best.get((a, n)) for a in ("shared", "one", "own"))
        if not (s and o and w):
            continue
        lines.append(
            f"| {n} | {o['threads']} | {s['steps_per_s']:,.0f} | {o['steps_per_s']:,.0f} | "
            f"{w['steps_per_s']:,.0f} | {o['steps_per_s'] / s['steps_per_s']:.2f} | "
            f"{w['steps_per_s'] / s['steps_per_s']:.2f} | "
            f"{w['steps_per_s'] / o['steps_per_s']:.2f} | {w['set_bodies_s']:.3f} | "
            + " / ".join(f"{r['contacts_mean']:.1f}" for r in (s, o, w))
            + f" | {max(r['loadavg_1min'] for r in (s, o, w)):.1f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=lambda s: [int(x) for x in s.split(",")], default=[100, 1000])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--reps", type=int, default=2, help="rounds of the three arms (best kept)")
    p.add_argument("--shared-rev", default="9e094e5^", help="the solver with one shared body")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--arm", default="one", help=argparse.SUPPRESS)
    p.add_argument("--root", type=Path, default=HERE, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args)))
        return 0
    best: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        _export(args.shared_rev, Path(tmp))
        roots = {"shared": Path(tmp), "one": HERE, "own": HERE}
        for _ in range(args.reps):
            for arm, root in roots.items():
                for row in _run(arm, root, args):
                    print(json.dumps(row), file=sys.stderr, flush=True)
                    key = (arm, row["n_envs"])
                    if key not in best or row["steps_per_s"] > best[key]["steps_per_s"]:
                        best[key] = row
    text = report(best, args.shared_rev)
    print(text)
    if args.json:
        args.json.write_text(json.dumps([*best.values()], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
