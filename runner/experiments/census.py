"""Oscillation census: how many random networks oscillate, per variant.

Mathayomchan & Beer (2002) found that 26.6% of 10,000 random center-crossing
CTRNNs oscillate against 1.2% of fully random ones (cited in Santos & Campo
2012, Sect. 2). We repeat that census and extend it to the adaptive variant
(Sect. 4), under both readings of Eq. 3/4 (``ctrnn.adaptation``).

Protocol (the replication of Beer 2006, Fig. 11; every number a ``[census]``
key): per setting (N neurons, tau range), ``n_networks`` networks with weights
and biases uniform in +-16 (``ctrnn.weight_range``/``bias_range``) and time
constants uniform in the setting's range; ``n_initial_states`` initial states
uniform in +-``initial_state_range``; ``transient`` network time units, then a
``window`` at ``ctrnn.dt``. A neuron is active when the summed |change of its
output| over the window exceeds ``activity_threshold``; a network oscillates
when some neuron is active from some initial state.

Variants: ``random`` (the drawn biases, fixed), ``center_crossing`` (Eq. 2),
``adaptive`` (biases start as ``adaptive_initial_bias`` says, then adapt) with
the configured rule, and ``adaptive_literal`` / ``adaptive_relax`` for both
readings side by side. All variants see the same networks and starts.
"""

from __future__ import annotations

import dataclasses

import numpy as np

import ctrnn
from runner.config.schema import Config, steps
from runner.evolution import genome
from runner.experiments import networks
from runner.see import figures

_CHUNK = 20_000  # networks x starts per launch: bounds memory, paces the progress line


# Census variant name -> (ctrnn variant, adaptation rule); "adaptive" is reported as a
# copy of the entry of the configured rule rather than simulated twice.
_VARIANTS = {
    "random": ("plain", "literal"),
    "center_crossing": ("center_crossing", "literal"),
    "adaptive_literal": ("adaptive", "literal"),
    "adaptive_relax": ("adaptive", "relax"),
}


def _draw(cfg: Config, k_setting: int, n: int, tau_range):
    c, g = cfg.census, networks.rng(cfg.experiment.seed, networks.STREAM_CENSUS, k_setting)
    weight, tau = networks.draw_weights_tau(g, c.n_networks, n, cfg.ctrnn.weight_range, tau_range)
    bias = g.uniform(-cfg.ctrnn.bias_range, cfg.ctrnn.bias_range, (c.n_networks, n))
    r = c.initial_state_range
    starts = g.uniform(-r, r, (c.n_networks, c.n_initial_states, n))
    return weight, tau, bias, starts


def _active(cfg, weight, tau, bias, starts, variant, rule) -> np.ndarray:
    """[n_networks, n_starts] bool: some neuron active, per network and start."""
    c = cfg.census
    n_nets, n_starts, n = starts.shape
    if variant == "adaptive" and c.adaptive_initial_bias == "center_crossing":
        bias = ctrnn.center_crossing_bias(weight)
    settings = dataclasses.replace(genome.settings_for(cfg, variant), adaptation_rule=rule)
    n_steps = steps(c.transient + c.window, cfg.ctrnn.dt)
    record = ctrnn.Record(window=0, summary_window=steps(c.window, cfg.ctrnn.dt))
    flat = starts.reshape(-1, n)
    net = np.repeat(np.arange(n_nets), n_starts)
    active = np.empty(len(flat), dtype=bool)
    for lo in range(0, len(flat), _CHUNK):
        idx = net[lo : lo + _CHUNK]
        params = ctrnn.Params(weight[idx], tau[idx], bias[idx])
        res = ctrnn.simulate(params, flat[lo : lo + _CHUNK], n_steps, settings, record=record)
        active[lo : lo + _CHUNK] = (res.summary.abs_diff_sum > c.activity_threshold).any(-1)
        yield len(idx)
    return active.reshape(n_nets, n_starts)


def run(cfg: Config, rundir, progress) -> dict:
    c = cfg.census
    total = len(c.settings) * len(_VARIANTS) * c.n_networks * c.n_initial_states
    settings_out, rows, data = [], [], {}
    with progress.task("census (network x start)", total) as task:
        for k, setting in enumerate(c.settings):
            n, tau_range = setting.n_neurons, setting.tau_range
            weight, tau, bias, starts = _draw(cfg, k, n, tau_range)
            fractions, start_fractions = {}, {}
            for name, (variant, rule) in _VARIANTS.items():
                gen = _active(cfg, weight, tau, bias, starts, variant, rule)
                while True:
                    try:
                        task.advance(next(gen))
                    except StopIteration as done:
                        active = done.value
                        break
                fractions[name] = float(active.any(axis=1).mean())
                start_fractions[name] = float(active.mean())
                data[f"setting{k}_{name}_active"] = active
                rows.append(
                    {
                        "n_neurons": n,
                        "tau_lo": tau_range[0],
                        "tau_hi": tau_range[1],
                        "variant": name,
                        "fraction_oscillating": fractions[name],
                        "fraction_of_starts": start_fractions[name],
                    }
                )
                progress.log(f"N={n} tau={list(tau_range)} {name}: {fractions[name]:.3f}")
            configured = f"adaptive_{cfg.ctrnn.adaptation}"
            fractions["adaptive"] = fractions[configured]
            start_fractions["adaptive"] = start_fractions[configured]
            settings_out.append(
                {
                    "n_neurons": n,
                    "tau_range": list(tau_range),
                    "n_networks": c.n_networks,
                    "fraction_oscillating": fractions,
                    "fraction_of_starts_oscillating": start_fractions,
                }
            )
    rundir.write_npz("active.npz", **data)
    rundir.write_csv("census.csv", rows)
    with progress.phase("figures"):
        figures.census(rundir, settings_out)
    return {
        "settings": settings_out,
        "paper": {
            "center_crossing": 0.266,
            "random": 0.012,
            "source": "Mathayomchan & Beer (2002), N = 5, tau in [0.5, 10]",
        },
    }
