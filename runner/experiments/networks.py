"""Random networks and the choice of the illustrative network of Figs. 1 and 2.

Networks are drawn as in Sect. 6 and Mathayomchan & Beer (2002): weights
uniform in +-weight_range, time constants uniform in tau_range, biases uniform
in +-bias_range (plain) or by Eq. 2 (center-crossing, and the start of the
adaptive variant where the study says so). Every draw comes from its own
``numpy.random.Generator`` keyed by (experiment seed, purpose, index), so a
network does not depend on how many others were drawn with it.

The illustrative network (Sect. 4, Fig. 1) is found by a deterministic search
over candidate indices 0, 1, 2, ...: the first candidate whose center-crossing
version lands in at least ``fig1.min_attractors`` distinct attractors, mostly
fixed points, from ``fig1.search_starts`` starts, and whose adaptive version
oscillates on a single attractor from every one of them, is verified with the
full ``fig1.n_initial_states`` starts and taken.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import ctrnn
from runner.config.schema import Config, steps
from runner.evolution.genome import settings_for
from runner.measure import analysis

# Purposes keep the random streams of different draws apart.
STREAM_CANDIDATE = 1
STREAM_STARTS = 2
STREAM_NOISE = 3
STREAM_CENSUS = 4


def rng(seed: int, stream: int, index: int = 0) -> np.random.Generator:
    """The generator of draw ``index`` of purpose ``stream`` under experiment ``seed``."""
    return np.random.default_rng([seed, stream, index])


def draw_weights_tau(
    gen: np.random.Generator, n_nets: int, n: int, weight_range: float, tau_range
) -> tuple[np.ndarray, np.ndarray]:
    """Weights [n_nets, n, n] uniform in +-weight_range and taus [n_nets, n] in tau_range."""
    weight = gen.uniform(-weight_range, weight_range, (n_nets, n, n))
    tau = gen.uniform(tau_range[0], tau_range[1], (n_nets, n))
    return weight, tau


def candidate(cfg: Config, index: int) -> ctrnn.Params:
    """Candidate network ``index`` of the search (biases by Eq. 2)."""
    c = cfg.ctrnn
    weight, tau = draw_weights_tau(
        rng(cfg.experiment.seed, STREAM_CANDIDATE, index),
        1,
        c.n_neurons,
        c.weight_range,
        c.tau_range,
    )
    return ctrnn.Params(weight, tau, ctrnn.center_crossing_bias(weight))


def initial_states(cfg: Config, n_starts: int, n: int) -> np.ndarray:
    """[n_starts, n] initial states, uniform in +-fig1.initial_state_range."""
    r = cfg.fig1.initial_state_range
    return rng(cfg.experiment.seed, STREAM_STARTS).uniform(-r, r, (n_starts, n))


@dataclass(frozen=True)
class Screen:
    """What a batch of starts of one network does, per variant."""

    n_attractors: int
    fraction_oscillating: float


def _screen(params: ctrnn.Params, starts: np.ndarray, cfg: Config) -> dict[str, list[Screen]]:
    """Simulate every candidate of ``params`` from every start, both variants, and
    summarise each (network, variant) by attractor count and oscillating fraction."""
    n_nets, n_starts = params.n_nets, len(starts)
    batch = params.select(np.repeat(np.arange(n_nets), n_starts))
    y0 = np.tile(starts, (n_nets, 1))
    n_steps = steps(cfg.fig1.transient + cfg.fig1.window, cfg.ctrnn.dt)
    window = steps(cfg.fig1.window, cfg.ctrnn.dt)
    out = {}
    for variant in ("center_crossing", "adaptive"):
        res = ctrnn.simulate(
            batch,
            y0,
            n_steps,
            settings_for(cfg, variant),
            record=ctrnn.Record(window=0, summary_window=window),
        )
        lo = res.summary.out_min.reshape(n_nets, n_starts, -1)
        hi = res.summary.out_max.reshape(n_nets, n_starts, -1)
        screens = []
        for k in range(n_nets):
            # min/max over the window: a 2-point "trajectory" gives the same signature.
            traj = np.stack([lo[k], hi[k]], axis=-2)
            n_att, _ = analysis.count_attractors(traj)
            osc = analysis.classify(traj)
            screens.append(Screen(n_att, float(osc.mean())))
        out[variant] = screens
    return out


def _meets(cc: Screen, ad: Screen, min_attractors: int) -> bool:
    return (
        cc.n_attractors >= min_attractors
        and 0.0 < cc.fraction_oscillating <= 0.5
        and ad.fraction_oscillating == 1.0
        and ad.n_attractors == 1
    )


@dataclass(frozen=True)
class Choice:
    """The illustrative network and how it was found."""

    index: int
    params: ctrnn.Params
    criteria_met: bool
    candidates_tried: int


def choose_network(cfg: Config, progress, batch: int = 200) -> Choice:
    """The deterministic search of the module docstring."""
    f = cfg.fig1
    full_starts = initial_states(cfg, f.n_initial_states, cfg.ctrnn.n_neurons)
    screen_starts = full_starts[: f.search_starts]
    best = None  # (score, index): the fallback when no candidate meets the criteria
    with progress.task("network search", f.search_seeds) as task:
        for first in range(0, f.search_seeds, batch):
            idx = list(range(first, min(first + batch, f.search_seeds)))
            params = _stack([candidate(cfg, i) for i in idx])
            screens = _screen(params, screen_starts, cfg)
            for j, i in enumerate(idx):
                cc, ad = screens["center_crossing"][j], screens["adaptive"][j]
                score = (
                    ad.fraction_oscillating == 1.0,
                    min(cc.n_attractors, f.min_attractors),
                    -abs(cc.fraction_oscillating - 0.25),
                    -ad.n_attractors,
                )
                if best is None or score > best[0]:
                    best = (score, i)
                if not _meets(cc, ad, f.min_attractors):
                    continue
                full = _screen(params.select([j]), full_starts, cfg)
                if _meets(full["center_crossing"][0], full["adaptive"][0], f.min_attractors):
                    task.advance(j + 1)
                    return Choice(i, candidate(cfg, i), True, i + 1)
            task.advance(len(idx))
    return Choice(best[1], candidate(cfg, best[1]), False, f.search_seeds)


def _stack(params: list[ctrnn.Params]) -> ctrnn.Params:
    return ctrnn.Params(
        np.concatenate([p.weight for p in params]),
        np.concatenate([p.tau for p in params]),
        np.concatenate([p.bias for p in params]),
    )
