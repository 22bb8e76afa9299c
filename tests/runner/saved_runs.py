"""Run directories with the files the CTRNN studies save, made up at toy size
(the figures and recordings read only these files)."""

from __future__ import annotations

import numpy as np

from runner.rundir import MANIFEST, RESULTS, RunDir, new_manifest


def _orbit(n_t: int, period: float, phase: float, radius: float) -> np.ndarray:
    t = np.arange(n_t) * 0.1
    a = 2 * np.pi * t / period + phase
    return (0.5 + radius * np.stack([np.cos(a), np.sin(a)], -1)).astype(np.float32)


def fig1_run(path, n_starts: int = 4, n_t: int = 300) -> RunDir:
    rd = RunDir.create(path)
    rd.write_json(MANIFEST, new_manifest(1, "fig1_initial_conditions", "fig1", ["test"]))
    cc = np.stack([_orbit(n_t, 10.0, k, 0.1 * (k % 2)) for k in range(n_starts)])
    ad = np.stack([_orbit(n_t, 12.0, k, 0.4) for k in range(n_starts)])
    rd.write_npz(
        "trajectories.npz",
        center_crossing_phase=cc,
        adaptive_phase=ad,
        time=np.arange(n_t) * 0.1,
        nodes=np.array([1, 4]),
        starts=np.zeros((n_starts, 6)),
    )
    rows = [
        {
            "variant": "center_crossing",
            "start": k,
            "oscillating": k % 2 == 1,
            "attractor": k % 3,
            "period": 10.0,
        }
        for k in range(n_starts)
    ] + [
        {"variant": "adaptive", "start": k, "oscillating": True, "attractor": 0, "period": 12.0}
        for k in range(n_starts)
    ]
    rd.write_csv("starts.csv", rows)
    return rd


def fig2_run(path, n_runs: int = 2, n_t: int = 200) -> RunDir:
    rd = RunDir.create(path)
    rd.write_json(MANIFEST, new_manifest(1, "fig2_noise", "fig2", ["test"]))
    variances = [0.0, 0.05]
    phase = np.stack(
        [np.stack([_orbit(n_t, 12.0, r, 0.4 - v) for r in range(n_runs)]) for v in variances]
    )
    rd.write_npz(
        "trajectories.npz",
        time=np.arange(n_t) * 0.1,
        phase=phase,
        node_output=phase[..., 0],
        variances=np.array(variances),
        nodes=np.array([0, 2]),
        starts=np.zeros((n_runs, 6)),
    )
    return rd


def census_run(path) -> RunDir:
    rd = RunDir.create(path)
    rd.write_json(MANIFEST, new_manifest(1, "oscillation_census", "census", ["test"]))
    fractions = {
        "random": 0.01,
        "center_crossing": 0.25,
        "adaptive_literal": 0.3,
        "adaptive_relax": 0.9,
        "adaptive": 0.9,
    }
    rd.write_json(
        RESULTS,
        {
            "settings": [
                {
                    "n_neurons": 5,
                    "tau_range": [0.5, 10.0],
                    "n_networks": 10,
                    "fraction_oscillating": fractions,
                }
            ]
        },
    )
    return rd


def evolution_run(path, n_runs: int = 3, n_gen: int = 6, replay: bool = True) -> RunDir:
    """An evolution study's files: generations.csv, champions.npz and (``replay``)
    one saved champion replay (a synthetic gait) in replays/."""
    from physics.model import build_model
    from runner.measure import trajectory
    from tests.runner.biped_synth import synthetic_walk

    rd = RunDir.create(path)
    rd.write_json(MANIFEST, new_manifest(1, "table2_strategies", "evo", ["test"]))
    rows, arrays = [], {}
    for k, strategy in enumerate(("random", "center_crossing", "adaptive")):
        for run in range(n_runs):
            best = (k + 1) * np.linspace(0.1, 1.0, n_gen) + 0.01 * run
            for g in range(n_gen):
                rows.append(
                    {
                        "strategy": strategy,
                        "run": run,
                        "seed": 100 + run,
                        "generation": g,
                        "best": best[g],
                        "mean": best[g] / 2,
                        "std": 0.1,
                        "failed": 0,
                    }
                )
            key = f"{strategy}_{run:03d}"
            arrays[f"{key}_final_genome"] = np.zeros((1, 42))
            arrays[f"{key}_generation_fitness"] = best
            arrays[f"{key}_seed"] = np.array(100 + run)
    rd.write_csv("generations.csv", rows)
    rd.write_npz("champions.npz", **arrays)
    if replay:
        model = build_model("simple")
        traj = synthetic_walk(model, n_steps=120)
        trajectory.save(rd, "replays/adaptive_000.npz", model, traj, fitness=1.5, slope_deg=0.0)
    return rd
