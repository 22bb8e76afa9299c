"""How far one step of our solver is from converged once motors saturate (issue 23, 22).

Usage::

    .venv/bin/python bench/pgs_convergence.py [--bipeds 8] [--seed 1]

``--bipeds`` simple bipeds stand in the standing pose; each gets random motor targets of up
to 6 rad/s (torque bound 50 N m, so that most motors saturate against the ground) and takes
one step, at 20 (the default), 200, 2,000 and 20,000 PGS sweeps
(``physics.api.BipedSim(n_iter=...)``). Printed: per biped, the largest motor torque and the
largest difference of the joint rates after the step from the 20,000-sweep step. The
solver's exact direct solve runs only while every motor holds (physics/solver.py); with a
saturated motor, PGS and the motors' active set decide the step, and this shows how far
from one answer they are (docs/physics.md, "ODE's reading").
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

SWEEPS = (20, 200, 2000, 20000)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bipeds", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    from runner.taichi_env import init_taichi

    init_taichi(threads=1, quiet=True)
    from physics.api import BipedSim
    from physics.model import build_model

    sim = BipedSim(build_model("simple"), args.bipeds)
    targets = np.random.default_rng(args.seed).uniform(-6.0, 6.0, (args.bipeds, 6))
    rates, torque = {}, {}
    for n in SWEEPS:
        sim.configure(n_iter=n)
        sim.reset()
        sim.set_motors(targets)
        sim.step(1)
        rates[n], torque[n] = sim.joint_vel().copy(), np.abs(sim.joint_torque()).max(1)
    ref = rates[SWEEPS[-1]]
    print("| biped | largest torque (N m) | " + " | ".join(
        f"{n} sweeps: max diff (rad/s)" for n in SWEEPS[:-1]) + " |")  # fmt: skip
    print("|---:|---:|" + "---:|" * (len(SWEEPS) - 1))
    for i in range(args.bipeds):
        cells = [f"{np.abs(rates[n][i] - ref[i]).max():.2g}" for n in SWEEPS[:-1]]
        print(f"| {i} | {torque[SWEEPS[-1]][i]:.1f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
