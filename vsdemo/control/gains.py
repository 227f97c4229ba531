"""Gains: the lambda of v = -lambda L-hat^+ e, constant or adaptive."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ConstantGain:
    """lambda(x) = value (1/s)."""

    value: float

    def __call__(self, x: float) -> float:
        return self.value


@dataclass(frozen=True)
class AdaptiveGain:
    """ViSP's vpAdaptiveGain: a large gain near convergence, a small one far from it.

        lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf

    with ``l0 = at_zero`` (lambda at x = 0), ``linf = at_infinity`` (lambda as
    x -> infinity) and ``l0' = slope_at_zero`` (minus the slope at 0); x is the
    infinity norm of L-hat^+ e.

    >>> g = AdaptiveGain(4.0, 0.4, 30.0)
    >>> round(g(0.0), 3), round(g(0.05), 3), round(g(1.0), 3)
    (4.0, 2.773, 0.401)
    """

    at_zero: float = 4.0
    at_infinity: float = 0.4
    slope_at_zero: float = 30.0

    def __call__(self, x: float) -> float:
        span = self.at_zero - self.at_infinity
        return span * math.exp(-self.slope_at_zero * x / span) + self.at_infinity
