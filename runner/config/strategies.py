"""The genome strategies of Table 2 (Sect. 6, 7.1): the registry every use of a strategy
name derives from.

Declared in the config package because ``evolution.strategies`` takes its default and
its valid values from it, and the config must not import the evolution;
``runner.evolution.genome`` lays out and decodes each strategy's genomes (where each
strategy's biases come from is said there).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Strategy:
    """One genome strategy of Table 2: everything that differs between strategies is
    here (``bias``: how a genome's biases are made, ``adapts``: whether they adapt at
    run time, Eq. 4), so no caller compares strategy names."""

    name: str
    ctrnn_variant: str  # "plain" | "center_crossing" | "adaptive" (ctrnn.VARIANTS)
    description: str
    bias: str  # "encoded" (genes) | "center_crossing" (Eq. 2) | "random_initial" (see decode)
    # A run's seed derives from this number (runner.evolution.evolve.run_seed): a new
    # strategy takes a new one, and none is ever renumbered (that changes every run).
    seed_code: int

    @property
    def adapts(self) -> bool:
        """Whether the network's biases adapt during an episode (Eq. 4)."""
        return self.ctrnn_variant == "adaptive"

    def n_genes(self, n_neurons: int) -> int:
        """Genome length: n^2 weights, n biases (random only), n time constants."""
        return n_neurons * n_neurons + (n_neurons if self.bias == "encoded" else 0) + n_neurons


_DECLARED = (  # Table 2's order: the default of evolution.strategies, the report's rows
    Strategy("random", "plain", "weights, biases, time constants encoded", "encoded", 1),
    Strategy(
        "center_crossing",
        "center_crossing",
        "weights, time constants; biases Eq. 2",
        "center_crossing",
        2,
    ),
    Strategy(
        "adaptive",
        "adaptive",
        "weights, time constants; random biases adapted (Eq. 4)",
        "random_initial",
        3,
    ),
)
STRATEGIES: dict[str, Strategy] = {s.name: s for s in _DECLARED}


def get_strategy(name: str) -> Strategy:
    """The strategy called ``name``; an unknown name raises ``ValueError`` listing the valid."""
    try:
        return STRATEGIES[name]
    except KeyError:
        valid = ", ".join(repr(k) for k in STRATEGIES)
        raise ValueError(f"unknown strategy {name!r}; valid strategies: {valid}") from None
