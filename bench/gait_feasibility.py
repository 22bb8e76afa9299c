"""Can the simple biped walk at all? A scripted open-loop gait search, per foot length.

Usage: ``.venv/bin/python bench/gait_feasibility.py [--feet 0.005 0.03] [--population 1000]
[--generations 12] [--band 0.1] [--seed 1]``

No CTRNN here: each biped plays an 8-parameter sinusoidal gait (legs in antiphase) —

    hip    = h0 + A sin(phi)               phi = 2 pi t / T (+ pi for the right leg)
    knee   = -K max(0, sin(phi + psi))     flexes in one half cycle (swing)
    ankle  = a0 + B sin(phi + chi)

every target clipped to the joint's Table 1 range and ramped in over the first second,
tracked by the ODE-style velocity motors at rate 20 (target - q) clamped to +-6 rad/s.
It is scored exactly as the evolution scores a CTRNN (Sect. 6): the COM's forward
displacement until the COM height leaves [1 - band, 1 + band] x its initial value, over
8 s. A truncation GA (best 25% replicated, Gaussian mutation of 5% of each parameter's
range, elitist) searches the 8 parameters per foot length.

This separates the body from the controller: if no scripted gait of this family stays
in the band for 8 s, the CTRNN, which drives the same motors open loop, cannot either.
Runs on the CPU backend in float64; ~15-50 s per generation of 1000 bipeds on 2 cores.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import taichi as ti

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from physics.api import BipedSim  # noqa: E402
from physics.model import build_model  # noqa: E402

NAMES = ("T", "A", "h0", "K", "psi", "a0", "B", "chi")
LOWER = np.array([0.3, 0.05, -0.2, 0.0, 0.0, -0.5, 0.0, 0.0])
UPPER = np.array([1.6, 0.6, 0.3, 1.5, 2 * np.pi, 0.0, 0.4, 2 * np.pi])
GAIN, MAX_RATE, DT, EPISODE, RAMP = 20.0, 6.0, 0.01, 8.0, 1.0


def joint_targets(params: np.ndarray, t: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N, 6) target angles of the scripted gait at time t (joint order of physics.model)."""
    period, amp, h0, knee, psi, a0, amp_ankle, chi = params.T
    ramp = min(1.0, t / RAMP)
    out = np.empty((len(params), 6))
    for side, offset in ((0, 0.0), (1, np.pi)):
        phase = 2 * np.pi * t / period + offset
        out[:, 3 * side] = h0 + amp * np.sin(phase)
        out[:, 3 * side + 1] = -knee * np.maximum(0.0, np.sin(phase + psi))
        out[:, 3 * side + 2] = a0 + amp_ankle * np.sin(phase + chi)
    return np.clip(ramp * out, lo, hi)


def evaluate(sim: BipedSim, params: np.ndarray, band: float):
    """Fitness (m), end time (s) and the 8-s survivors of one population."""
    lo, hi = sim.model_np.joint_limit_lo, sim.model_np.joint_limit_hi
    sim.reset()
    com0 = sim.com()
    n = len(params)
    alive = np.ones(n, bool)
    t_end = np.full(n, EPISODE)
    dist = np.zeros(n)
    for k in range(int(round(EPISODE / DT))):
        target = joint_targets(params, k * DT, lo, hi)
        sim.set_motors(np.clip(GAIN * (target - sim.joint_q()), -MAX_RATE, MAX_RATE))
        sim.step(1)
        com = sim.com()
        height = com[:, 2] / com0[:, 2]
        out = (height < 1 - band) | (height > 1 + band) | (sim.errno() != 0)
        t_end[alive & out] = (k + 1) * DT
        alive &= ~out
        if not alive.any():
            break
        dist[alive] = com[alive, 0] - com0[alive, 0]
    return np.maximum(dist, 0.0), t_end, alive


def search(foot: float, args) -> dict:
    rng = np.random.default_rng(args.seed)
    sim = BipedSim(build_model("simple", foot_segment_length=foot), args.population)
    pop = rng.uniform(LOWER, UPPER, (args.population, len(NAMES)))
    history = []
    for gen in range(args.generations):
        start = time.perf_counter()
        fit, t_end, alive = evaluate(sim, pop, args.band)
        order = np.argsort(-fit, kind="stable")
        best = order[0]
        row = dict(
            generation=gen,
            best=float(fit[best]),
            best_t_end=float(t_end[best]),
            survivors=int(alive.sum()),
            best_survivor=float(fit[alive].max()) if alive.any() else 0.0,
            params=dict(zip(NAMES, np.round(pop[best], 3).tolist(), strict=True)),
        )
        history.append(row)
        print(
            f"foot {foot:.3f} gen {gen:2d} ({time.perf_counter() - start:4.1f} s): best "
            f"{row['best']:.2f} m (ended {row['best_t_end']:.2f} s), 8-s survivors "
            f"{row['survivors']}/{args.population}, best survivor {row['best_survivor']:.2f} m",
            flush=True,
        )
        parents = pop[order[: args.population // 4]]
        children = parents[np.arange(args.population) % len(parents)]
        children = children + rng.normal(0.0, 0.05, children.shape) * (UPPER - LOWER)
        children[0] = pop[best]
        pop = np.clip(children, LOWER, UPPER)
    return dict(foot_segment_length=foot, sole_length=6 * foot, history=history)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--feet", type=float, nargs="+", default=[0.005, 0.03])
    parser.add_argument("--population", type=int, default=1000)
    parser.add_argument("--generations", type=int, default=12)
    parser.add_argument("--band", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    ti.init(arch=ti.cpu, default_fp=ti.f64, cpu_max_num_threads=args.threads, log_level=ti.WARN)
    results = [search(foot, args) for foot in args.feet]
    print("\n| segment (m) | sole (m) | best (m) | ended (s) | 8-s survivors | best survivor (m) |")
    print("|---|---|---|---|---|---|")
    for res in results:
        last = res["history"][-1]
        print(
            f"| {res['foot_segment_length']:.3f} | {res['sole_length']:.2f} | {last['best']:.2f} "
            f"| {last['best_t_end']:.2f} | {last['survivors']}/{args.population} "
            f"| {last['best_survivor']:.2f} |"
        )
    for res in results:
        print(f"best gait, segment {res['foot_segment_length']:.3f}:", res["history"][-1]["params"])


if __name__ == "__main__":
    main()
