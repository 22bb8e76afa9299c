"""Contact quality under flailing for ``bench/physics.py``: N simple bipeds driven by the
throughput workload's sinusoidal target rates (``bench.harness.Workload``: they fall and
kick on the ground), read after every step on both engines.

Per engine: the deepest penetration of any biped at any step, the fraction of bipeds
whose deepest penetration exceeds ``PEN_LIMIT_M``, the largest joint-limit overshoot
(rad, the angle past [lo, hi]) and, for ours, the error codes. MuJoCo's penetration is
the deepest of its contacts (``-dist``) at the state after each ``mj_step`` (``mj_forward``
there, as in ``bench/contact_scenes.py``).

Run alone, it diagnoses ours: for every biped and step deeper than ``PEN_LIMIT_M``, whether
the deepest candidate point had a contact row in that step (a solver or linearisation
error) or not (a detection miss), under solver settings given as ``--set NAME=VALUE``
(``physics.api.BipedSim`` arguments)::

    python bench/flail.py --n 200 --set n_iter=100
    python bench/flail.py --n 200 --substeps 4     # each step of 0.01 s as 4 of 2.5 ms
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package

from bench.harness import DT, Ours, Workload, init_taichi  # noqa: E402
from bench.mjcf import build_mujoco, standing_qpos  # noqa: E402
from physics.model import build_model  # noqa: E402

PEN_LIMIT_M = 0.010  # the bound on the deepest penetration
OVERSHOOT_LIMIT_RAD = 0.02


def _overshoot(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., n_joints) angles -> (...) rad past the nearest limit, 0 inside."""
    return np.maximum(np.maximum(q - hi, lo - q), 0.0).max(-1)


def _summary(pen: np.ndarray, over: np.ndarray) -> dict:
    """pen, over: (n_envs,) per-biped maxima over the episode."""
    return {
        "max_penetration_mm": float(pen.max() * 1e3),
        "p99_penetration_mm": float(np.percentile(pen, 99) * 1e3),
        "frac_over_10mm": float((pen > PEN_LIMIT_M).mean()),
        "max_overshoot_rad": float(over.max()),
        "frac_over_0.02rad": float((over > OVERSHOOT_LIMIT_RAD).mean()),
    }


def _ours(
    model, work: Workload, n_envs: int, n_steps: int, friction, substeps: int = 1, **sim_kw
) -> dict:
    """Ours under ``work``, read after every step: the summary, the error codes, and for
    every biped-step deeper than ``PEN_LIMIT_M`` whether its deepest point had a contact
    row in that step (``sim_kw``: more ``physics.api.BipedSim`` arguments). With
    ``substeps`` k, each step of DT is k steps of DT / k under the same targets (the
    sub-step cure's cost is k), read after every one."""
    ours = Ours(model, n_envs, friction=friction, dt=DT / substeps, **sim_kw)
    ours.reset(*model.standing_pose())
    sim = ours.sim
    cb, cp = sim.model.cand_body.to_numpy(), sim.model.cand_pos.to_numpy()
    cr = sim.model.cand_radius.to_numpy()
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    pen_max, over_max = np.zeros(n_envs), np.zeros(n_envs)
    with_row, without_row = [], []

    def probe(_t):
        count, cand = sim.state.n_contacts.to_numpy(), sim.state.contact_cand.to_numpy()
        world = sim.body_pos()[:, cb] + np.einsum("nkij,kj->nki", sim.body_rot()[:, cb], cp)
        pen = cr[None] - sim.ground.separation(world)[0]  # (n_envs, n_cand), > 0 inside
        for i in np.nonzero(pen.max(1) > PEN_LIMIT_M)[0]:
            k = int(pen[i].argmax())
            (with_row if k in set(cand[i, : count[i]].tolist()) else without_row).append(pen[i, k])
        pen_max[:] = np.maximum(pen_max, pen.max(1))
        over_max[:] = np.maximum(over_max, _overshoot(sim.joint_q(), lo, hi))

    ours.run(np.repeat(work.targets(n_steps), substeps, axis=1), probe=probe)
    out = _summary(pen_max, over_max)
    err = ours.errors()
    codes, counts = np.unique(err[err != 0], return_counts=True)
    out.update(
        errno_counts={int(c): int(k) for c, k in zip(codes, counts, strict=True)},
        deep_steps_with_row=len(with_row), deep_steps_without_row=len(without_row),
        deepest_without_row_mm=float(max(without_row, default=0.0) * 1e3),
    )  # fmt: skip
    return out


def _mujoco(model, work: Workload, n_envs: int, n_steps: int, friction) -> dict:
    import mujoco

    mjm, _, _ = build_mujoco(model, dt=0.01, slope_deg=0.0, friction=friction)
    targets = work.targets(n_steps)
    d = mujoco.MjData(mjm)
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    pen = np.zeros(n_envs)
    over = np.zeros(n_envs)
    for i in range(n_envs):
        mujoco.mj_resetData(mjm, d)
        d.qpos[:] = standing_qpos(model)
        mujoco.mj_forward(mjm, d)
        for t in range(n_steps):
            d.ctrl[:] = targets[i, t]
            mujoco.mj_step(mjm, d)
            mujoco.mj_forward(mjm, d)
            if d.ncon:
                pen[i] = max(pen[i], -float(d.contact.dist[: d.ncon].min()))
            over[i] = max(over[i], float(_overshoot(d.qpos[7:], lo, hi)))
    return _summary(pen, over)


def worker_flail(args) -> dict:
    """Both engines, N = args.sizes[0] bipeds, args.steps steps, read after every step."""
    model = build_model("simple")
    n_envs, n_steps = args.sizes[0], args.steps
    work = Workload(model, n_envs, seed=args.seed, amp_scale=args.amp_scale)
    out = {"n_envs": n_envs, "steps": n_steps, "amp_scale": args.amp_scale}
    engines = args.engines.split(",")
    if "ours" in engines:
        init_taichi(args.threads)
        out["ours"] = _ours(model, work, n_envs, n_steps, args.friction)
    if "mujoco" in engines:
        out["mujoco"] = _mujoco(model, work, n_envs, n_steps, args.friction)
    return out


def diagnose(n_envs: int, n_steps: int, seed: int = 0, substeps: int = 1, **sim_kw) -> dict:
    """Ours alone under the flailing workload (see the module docstring)."""
    from physics.api import FRICTION_MAX

    model = build_model("simple")
    work = Workload(model, n_envs, seed=seed)
    out = _ours(model, work, n_envs, n_steps, FRICTION_MAX, substeps, **sim_kw)
    return {"sim": sim_kw, "substeps": substeps, "n_envs": n_envs, "steps": n_steps, **out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Diagnose our contacts under flailing.")
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--substeps", type=int, default=1, help="steps of DT / k per step")
    a = ap.parse_args(argv)
    kw = {}
    for item in a.set:
        name, value = item.split("=", 1)
        kw[name] = float(value) if any(c in value for c in ".e") else int(value)
    init_taichi(a.threads)
    print(json.dumps(diagnose(a.n, a.steps, substeps=a.substeps, **kw)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
