"""Fig. 1: robustness against initial conditions (Santos & Campo 2012, Sect. 4).

One network (chosen by the deterministic search of ``runner.experiments.networks``)
is started from ``fig1.n_initial_states`` random states, once center-crossing
(fixed biases, Eq. 2) and once adaptive (the same Eq. 2 biases as the start,
then Eq. 3/4 in run time). After ``fig1.transient`` network time units, the
``fig1.window`` that follows classifies each trajectory as a fixed point or an
oscillation (``runner.measure.analysis.classify``) and groups the trajectories by
attractor (``runner.measure.analysis.count_attractors``).

The paper: the center-crossing network lands in different attractors depending
on the start, mostly fixed points; the adaptive one reaches the same limit
cycle from every start.

Writes ``trajectories.npz`` (the two plotted nodes' outputs from t = 0, all
nodes over the window), ``starts.csv`` (per start and variant: class,
attractor, period), ``network.npz`` (the chosen network) and ``figures/fig1.png``.
"""

from __future__ import annotations

import numpy as np

import ctrnn
from runner.config.schema import Config, steps
from runner.evolution import genome
from runner.experiments import networks
from runner.measure import analysis
from runner.see import figures

VARIANTS = ("center_crossing", "adaptive")


def plotted_nodes(window_outputs: np.ndarray) -> list[int]:
    """The two nodes with the largest mean output range over the window (the
    pair the phase plots show). ``[n_starts, T, N] -> [i, j]``, sorted."""
    spread = analysis.output_range(window_outputs).mean(axis=0)
    return sorted(int(i) for i in np.argsort(-spread, kind="stable")[:2])


def simulate_starts(cfg: Config, params: ctrnn.Params, starts: np.ndarray, variant: str):
    """Trajectories of one network from each start: ``ctrnn.Result`` over
    ``[n_starts]`` copies of the network, every step recorded."""
    n_steps = steps(cfg.fig1.transient + cfg.fig1.window, cfg.ctrnn.dt)
    batch = params.select(np.zeros(len(starts), dtype=np.int64))
    return ctrnn.simulate(batch, starts, n_steps, genome.settings_for(cfg, variant))


def summarise(window: np.ndarray, dt: float) -> tuple[dict, list[dict]]:
    """Headline numbers and per-start rows from window outputs ``[n_starts, T, N]``."""
    oscillating = analysis.classify(window)
    n_att, labels = analysis.count_attractors(window)
    rows = []
    for k in range(len(window)):
        node = int(np.argmax(analysis.output_range(window[k])))
        period, _ = (
            analysis.dominant_period(window[k, :, node], dt)
            if oscillating[k]
            else (float("nan"), 0.0)
        )
        rows.append(
            {
                "start": k,
                "oscillating": bool(oscillating[k]),
                "attractor": int(labels[k]),
                "period": period,
            }
        )
    fixed_labels = {labels[k] for k in range(len(window)) if not oscillating[k]}
    head = {
        "n_initial_states": len(window),
        "fraction_limit_cycle": float(oscillating.mean()),
        "n_attractors": n_att,
        "n_fixed_point_attractors": len(fixed_labels),
        "n_oscillating_attractors": n_att - len(fixed_labels),
    }
    periods = [r["period"] for r in rows if r["oscillating"]]
    head["period_mean"] = float(np.mean(periods)) if periods else float("nan")
    return head, rows


def run(cfg: Config, rundir, progress) -> dict:
    f, dt = cfg.fig1, cfg.ctrnn.dt
    choice = networks.choose_network(cfg, progress)
    progress.log(
        f"network: candidate {choice.index} (criteria met: {choice.criteria_met}, "
        f"{choice.candidates_tried} tried)"
    )
    starts = networks.initial_states(cfg, f.n_initial_states, cfg.ctrnn.n_neurons)
    w = steps(f.window, dt)
    results, rows, data = {}, [], {}
    with progress.phase("simulate"):
        sims = {v: simulate_starts(cfg, choice.params, starts, v) for v in VARIANTS}
    nodes = plotted_nodes(sims["adaptive"].output[:, -w:])
    for v in VARIANTS:
        out = sims[v].output
        head, per_start = summarise(out[:, -w:], dt)
        results[v] = head
        rows += [{"variant": v, **r} for r in per_start]
        data[f"{v}_phase"] = out[:, :, nodes].astype(np.float32)
        data[f"{v}_window"] = out[:, -w:].astype(np.float32)
        data[f"{v}_final_bias"] = sims[v].final_bias
    data["time"] = sims["adaptive"].times * dt
    data["starts"] = starts
    data["nodes"] = np.array(nodes)
    rundir.write_npz("trajectories.npz", **data)
    rundir.write_npz(
        "network.npz",
        weight=choice.params.weight[0],
        tau=choice.params.tau[0],
        bias=choice.params.bias[0],
    )
    rundir.write_csv("starts.csv", rows)
    with progress.phase("figures"):
        figures.fig1(rundir, data, rows)
    results["network"] = {
        "candidate_index": choice.index,
        "criteria_met": choice.criteria_met,
        "candidates_tried": choice.candidates_tried,
        "selection": (
            f"first candidate with >= {f.min_attractors} center-crossing attractors, at most "
            f"half oscillating, and one oscillating adaptive attractor, from "
            f"{f.search_starts} then {f.n_initial_states} starts"
        ),
    }
    results["plotted_nodes"] = nodes
    return results
