"""CTRNN settings and the variant registry (Santos & Campo 2012, Sect. 3, 4 and 6).

``Settings`` is what every variant and both implementations take; the runner maps its
``[ctrnn]`` config table onto it (this package never imports ``runner``).

Variants (``VARIANTS``, keyed by name; the three strategies of Sect. 6 / Table 2):

- ``"plain"``: biases fixed at the values the caller gives (a conventional CTRNN, Eq. 1).
- ``"center_crossing"``: biases fixed at Eq. 2, computed from the weights; the caller's
  biases are ignored.
- ``"adaptive"``: biases start at the caller's values (random, or Eq. 2 via
  ``center_crossing_bias``) and are adapted every step by Eq. 3/4 with ``adaptation_rule``.
"""

import math
from dataclasses import dataclass

ADAPTATION_RULES = ("literal", "relax")
"""Bias update rules of the adaptive variant, with y = y(t+1) after noise:
``"literal"``: theta <- theta - coef * y (Eq. 3 as printed; Eq. 4 without noise and input);
``"relax"``: theta <- theta - coef * (theta + y) (relaxes theta toward -y)."""

RULE_LITERAL = 0
"""Kernel code of the "literal" rule: theta <- theta - coef * y(t+1) (Eq. 3 as printed)."""
RULE_RELAX = 1
"""Kernel code of the "relax" rule: theta <- theta - coef * (theta + y(t+1))."""
RULE_CODES = {"literal": RULE_LITERAL, "relax": RULE_RELAX}


@dataclass(frozen=True)
class Variant:
    """One CTRNN strategy: where the biases come from and whether they adapt."""

    name: str
    bias_from_weights: bool  # initial (and, if not adapting, fixed) biases from Eq. 2
    adapts: bool  # biases updated each step by Eq. 3/4
    description: str


VARIANTS: dict[str, Variant] = {
    "plain": Variant("plain", False, False, "fixed biases as given (Eq. 1)"),
    "center_crossing": Variant(
        "center_crossing", True, False, "fixed biases from the weights (Eq. 2)"
    ),
    "adaptive": Variant(
        "adaptive", False, True, "biases start as given, adapted each step (Eqs. 3/4)"
    ),
}


def _valid(names) -> str:
    return ", ".join(repr(n) for n in sorted(names))


def get_variant(name: str) -> Variant:
    """Look a variant up by name; an unknown name raises ``ValueError`` listing the valid ones."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise ValueError(
            f"unknown CTRNN variant {name!r}; valid variants: {_valid(VARIANTS)}"
        ) from None


@dataclass(frozen=True)
class Settings:
    """Integration, adaptation and noise settings shared by all variants and implementations."""

    dt: float = 0.1
    """Euler time step of Eq. 1, in network time units (the paper's 0.1, Sect. 6)."""
    variant: str = "plain"
    """Key of ``VARIANTS``: ``"plain"``, ``"center_crossing"`` or ``"adaptive"``."""
    adaptation_rule: str = "literal"
    """Bias update of the adaptive variant, one of ``ADAPTATION_RULES``."""
    coef: float = 0.01
    """Adaptation coefficient of Eqs. 3/4 (dimensionless, per step; Fig. 9 uses 0.005-0.1)."""
    bias_limit: float | None = None
    """Clip adapted biases to [-bias_limit, bias_limit]; ``None`` or 0 means no clipping."""
    noise_variance: float = 0.0
    """Variance of the Gaussian noise added to every node state each step (Fig. 2: 0.05, 0.1)."""
    noise_seed: int = 0
    """Seed of the counter-based noise hash (``ctrnn.noise``), reduced modulo 2**32."""

    def __post_init__(self):
        get_variant(self.variant)
        if self.adaptation_rule not in ADAPTATION_RULES:
            raise ValueError(
                f"unknown adaptation rule {self.adaptation_rule!r}; "
                f"valid rules: {_valid(ADAPTATION_RULES)}"
            )
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive finite number, got {self.dt!r}")
        if not (math.isfinite(self.noise_variance) and self.noise_variance >= 0):
            raise ValueError(f"noise_variance must be finite and >= 0, got {self.noise_variance!r}")
        if self.bias_limit is not None and not (self.bias_limit >= 0):
            raise ValueError(f"bias_limit must be >= 0 or None, got {self.bias_limit!r}")
        if not math.isfinite(self.coef):
            raise ValueError(f"coef must be finite, got {self.coef!r}")

    @property
    def spec(self) -> Variant:
        """The ``Variant`` named by ``variant``."""
        return VARIANTS[self.variant]

    @property
    def noise_std(self) -> float:
        """Standard deviation of the node noise, ``sqrt(noise_variance)``."""
        return math.sqrt(self.noise_variance)

    @property
    def clips(self) -> bool:
        """Whether adapted biases are clipped (``bias_limit`` set and non-zero)."""
        return bool(self.bias_limit)

    @property
    def seed_u32(self) -> int:
        """``noise_seed`` reduced modulo 2**32, as the hash uses it."""
        return int(self.noise_seed) & 0xFFFFFFFF

    def kernel_args(self) -> tuple:
        """``(dt, coef, bias_limit, noise_std, adapt, rule, seed)`` as the kernels take them.

        ``bias_limit`` 0 means no clipping; ``adapt`` is 1 for the adaptive variant; ``rule``
        is ``RULE_LITERAL`` or ``RULE_RELAX``; ``seed`` is reduced modulo 2**32.
        """
        return (
            float(self.dt),
            float(self.coef),
            float(self.bias_limit or 0.0),
            self.noise_std,
            int(self.spec.adapts),
            RULE_CODES[self.adaptation_rule],
            self.seed_u32,
        )
