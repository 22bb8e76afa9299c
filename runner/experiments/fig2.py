"""Fig. 2: robustness of the adaptive network against Gaussian node noise (Sect. 4).

The network of Fig. 1 (the same deterministic search, so the same network for
the same seed and ``[fig1]`` settings), adaptive, is run ``fig2.runs_per_variance``
times per noise variance in ``fig2.variances`` (0 is the reference), each run
from its own initial state (the first starts of Fig. 1) with its own noise
stream (``ctrnn.noise``, keyed by the run). After ``fig2.transient``, the
``fig2.window`` gives the period (spectral peak) and amplitude (peak to peak)
of the plotted node. A run keeps the limit cycle when its period lies within
``fig2.period_tolerance`` of the noise-free period and its amplitude is at
least half the noise-free one.

The paper: even with variance 0.1, the adaptation keeps the limit cycle.
"""

from __future__ import annotations

import numpy as np

import ctrnn
from runner.config.schema import Config, steps
from runner.evolution import genome
from runner.experiments import fig1, networks
from runner.measure import analysis
from runner.see import figures


def _runs(cfg: Config, params: ctrnn.Params, starts: np.ndarray, k_var: int, variance: float):
    """One variance: every run in one launch; run r has noise key net_id = r."""
    n_runs = len(starts)
    batch = ctrnn.Params(
        np.repeat(params.weight, n_runs, axis=0),
        np.repeat(params.tau, n_runs, axis=0),
        np.repeat(params.bias, n_runs, axis=0),
        net_id=np.arange(n_runs),
    )
    seed = int(networks.rng(cfg.experiment.seed, networks.STREAM_NOISE, k_var).integers(2**32))
    settings = genome.settings_for(cfg, "adaptive", variance, seed)
    n_steps = steps(cfg.fig2.transient + cfg.fig2.window, cfg.ctrnn.dt)
    return ctrnn.simulate(batch, starts, n_steps, settings)


def run(cfg: Config, rundir, progress) -> dict:
    f, dt = cfg.fig2, cfg.ctrnn.dt
    choice = networks.choose_network(cfg, progress)
    progress.log(f"network: candidate {choice.index} (criteria met: {choice.criteria_met})")
    n_fig1 = max(cfg.fig1.n_initial_states, f.runs_per_variance)
    starts = networks.initial_states(cfg, n_fig1, cfg.ctrnn.n_neurons)[: f.runs_per_variance]
    w = steps(f.window, dt)
    with progress.phase("simulate"):
        reference = _runs(cfg, choice.params, starts[:1], 0, 0.0).output
        outs = [_runs(cfg, choice.params, starts, k, v).output for k, v in enumerate(f.variances)]
    nodes = fig1.plotted_nodes(reference[:, -w:])
    node = nodes[0]
    ref_period, _ = analysis.dominant_period(reference[0, -w:, node], dt)
    ref_amp = analysis.amplitude(reference[0, -w:, node])
    rows, noise = [], []
    for variance, out in zip(f.variances, outs, strict=True):
        periods, amps, kept = [], [], []
        for r in range(f.runs_per_variance):
            period, share = analysis.dominant_period(out[r, -w:, node], dt)
            amp = analysis.amplitude(out[r, -w:, node])
            keeps = bool(
                np.isfinite(period)
                and abs(period - ref_period) <= f.period_tolerance * ref_period
                and amp >= 0.5 * ref_amp
            )
            periods.append(period)
            amps.append(amp)
            kept.append(keeps)
            rows.append(
                {
                    "variance": variance,
                    "run": r,
                    "period": period,
                    "amplitude": amp,
                    "spectral_share": share,
                    "limit_cycle": keeps,
                }
            )
        noise.append(
            {
                "variance": variance,
                "runs": f.runs_per_variance,
                "fraction_limit_cycle": float(np.mean(kept)),
                "period_mean": float(np.nanmean(periods)) if np.isfinite(periods).any() else None,
                "period_std": float(np.nanstd(periods)) if np.isfinite(periods).any() else None,
                "amplitude_mean": float(np.mean(amps)),
            }
        )
    data = {
        "time": np.arange(reference.shape[1]) * dt,
        "phase": np.stack([o[:, :, nodes] for o in outs]).astype(np.float32),
        "node_output": np.stack([o[:, :, node] for o in outs]).astype(np.float32),
        "variances": np.array(f.variances),
        "nodes": np.array(nodes),
        "starts": starts,
    }
    rundir.write_npz("trajectories.npz", **data)
    rundir.write_csv("runs.csv", rows)
    with progress.phase("figures"):
        figures.fig2(rundir, data, list(f.variances))
    return {
        "noise": noise,
        "reference": {"period": ref_period, "amplitude": ref_amp, "node": node},
        "network": {"candidate_index": choice.index, "criteria_met": choice.criteria_met},
        "plotted_nodes": nodes,
    }
