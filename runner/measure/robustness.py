"""Robustness of champions: replays under held-out perturbations (issue 21, robust walkers).

A gait that is a stable limit cycle (Sect. 1, after Aoi & Tsuchiya) keeps walking when
its nodes are perturbed (Fig. 2's noise), its start is perturbed or its body is pushed; a
trajectory that only happens to stay up at one float rounding does not. A champion is
replayed ``trials`` times under each perturbation, each replay under its own *held-out*
draw (``runner.evolution.trials.heldout``: a stream that no training draw uses), the
replays side by side in one batch, and each replay's gait is classed
(``runner.measure.gait``). A row of the result: how many of the replays are walkers.

Perturbations (``KINDS``), one at a time, every other one off:

- ``noise``: node noise of that variance (``ctrnn.noise_variance``);
- ``push``: one horizontal push of that impulse (N s, ``perturbation.push_impulse``, in
  the config's ``perturbation.push_window``);
- ``joint``: initial joint angles of that standard deviation (rad);
- ``rate``: initial joint rates of that standard deviation (rad/s);
- ``motor``, ``mass``: relative jitter of the motors' torque bounds, of the segments'
  masses.

The champion's *test perturbation* is its config's ``[robustness]`` (node noise of
``robustness.noise_variance``, ``robustness.trials`` replays); it is a **robust walker**
when at least ``robustness.robust_walkers`` of them walk (``champion_robustness``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from runner.config.schema_perturbation import Perturbation
from runner.evolution import trials
from runner.measure import gait

KINDS = {
    "noise": ("ctrnn.noise_variance", "node noise variance"),
    "push": ("perturbation.push_impulse", "push impulse (N s)"),
    "joint": ("perturbation.joint_angle_std", "initial joint angle s.d. (rad)"),
    "rate": ("perturbation.joint_rate_std", "initial joint rate s.d. (rad/s)"),
    "motor": ("perturbation.motor_jitter", "motor strength jitter (relative s.d.)"),
    "mass": ("perturbation.mass_jitter", "segment mass jitter (relative s.d.)"),
}


def at(cfg, kind: str, size: float):
    """``cfg`` with only the perturbation ``kind`` at ``size`` (the rest off)."""
    if kind not in KINDS:
        raise ValueError(f"unknown perturbation {kind!r}; valid: {', '.join(KINDS)}")
    pert = Perturbation(push_window=cfg.perturbation.push_window)
    noise = 0.0
    if kind == "noise":
        noise = float(size)
    else:
        pert = dataclasses.replace(pert, **{KINDS[kind][0].split(".")[1]: float(size)})
    return dataclasses.replace(
        cfg,
        ctrnn=dataclasses.replace(cfg.ctrnn, noise_variance=noise),
        perturbation=pert,
    )


def replay_gaits(cfg, champ, evaluator, n: int, seed: int) -> list[dict]:
    """The gaits (``runner.evolution.frames.gait_of``) of ``n`` replays of ``champ`` under
    held-out draws ``0 .. n-1`` of ``cfg``'s perturbations (seed ``seed``)."""
    from runner.evolution import frames  # deferred: imports Taichi

    draws = trials.heldout(cfg, evaluator.model, seed, n)
    out = []
    for lo in range(0, n, evaluator.capacity):
        part = draws.rows(slice(lo, min(lo + evaluator.capacity, n)))
        trajs = frames.frames_under(cfg, champ, evaluator, part)
        ended = evaluator.result()["ended"]
        for traj, e in zip(trajs, ended, strict=True):
            out.append(frames.gait_of(cfg, champ, evaluator, int(e), traj))
    return out


def summary(gaits: list[dict]) -> dict:
    """Walker count, gait classes, median time in the band and mean distance of replays."""
    classes = [g["gait_class"] for g in gaits]
    return {
        "trials": len(gaits),
        "walkers": classes.count("walker"),
        "classes": gait.counts(classes),
        "median_duration_s": float(np.median([g["duration_s"] for g in gaits])),
        "mean_distance_m": float(np.mean([g["distance_m"] for g in gaits])),
    }


def measure(cfg, champ, evaluator, sizes, n: int, seed: int) -> list[dict]:
    """One row per (kind, size) of ``sizes``: ``n`` held-out replays (``summary``)."""
    rows = []
    for kind, size in sizes:
        gaits = replay_gaits(at(cfg, kind, size), champ, evaluator, n, seed)
        rows.append({"perturbation": kind, "size": float(size), **summary(gaits)})
    evaluator.configure(cfg)
    return rows


def robust_count(measured: list[dict | None]) -> int | None:
    """Robust walkers among champions' ``champion_robustness`` results (None: not measured)."""
    done = [r for r in measured if r]
    return sum(r["robust"] for r in done) if done else None


def criterion(r) -> str:
    """One sentence saying what a robust walker is under the ``[robustness]`` table ``r``."""
    if r.trials == 0:
        return "Robustness not measured (robustness.trials = 0)."
    return (
        f"A champion is a robust walker when at least {r.robust_walkers} of {r.trials} "
        f"replays under held-out node noise of variance {r.noise_variance:g} are walkers "
        "(runner.measure.robustness)."
    )


def champion_robustness(cfg, champ, evaluator) -> dict | None:
    """The champion at its config's test perturbation (``[robustness]``): walkers of
    ``robustness.trials`` replays and whether it is a robust walker; None when
    ``robustness.trials = 0``."""
    r = cfg.robustness
    if r.trials == 0:
        return None
    (row,) = measure(cfg, champ, evaluator, [("noise", r.noise_variance)], r.trials, r.seed)
    return {
        "noise_variance": r.noise_variance,
        "trials": r.trials,
        "walkers": row["walkers"],
        "robust": row["walkers"] >= r.robust_walkers,
        "robust_walkers": r.robust_walkers,
        "median_duration_s": row["median_duration_s"],
    }
