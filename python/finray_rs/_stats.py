"""The chi-square survival function, without scipy (numpy is the only runtime dependency).

``chi2_sf(x, k)`` = P(X >= x) for X ~ chi-square with k degrees of freedom = Q(k/2, x/2),
the regularised upper incomplete gamma function, by its series (x < a + 1) or Lentz's
continued fraction (Numerical Recipes §6.2); relative accuracy ~1e-14, and it underflows
gracefully to 0.0 for fits that are astronomically poor.
"""

from __future__ import annotations

import math

__all__ = ["chi2_sf"]


def _lower_series(a: float, x: float) -> float:
    """P(a, x) by its power series (converges fast for x < a + 1)."""
    term = total = 1.0 / a
    ap = a
    for _ in range(10_000):
        ap += 1.0
        term *= x / ap
        total += term
        if abs(term) < abs(total) * 1e-16:
            break
    return total * math.exp(-x + a * math.log(x) - math.lgamma(a))


def _upper_fraction(a: float, x: float) -> float:
    """Q(a, x) by its continued fraction (modified Lentz; converges fast for x > a + 1)."""
    tiny = 1e-300
    b = x + 1.0 - a
    c = 1.0 / tiny
    d = 1.0 / b
    h = d
    for i in range(1, 10_000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return math.exp(-x + a * math.log(x) - math.lgamma(a)) * h


def chi2_sf(x: float, k: int) -> float:
    """P(chi-square with ``k`` >= 1 degrees of freedom >= ``x``), x >= 0; 1.0 at x = 0."""
    if k < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {k}")
    if not x > 0:
        return 1.0
    if math.isinf(x):
        return 0.0
    a, y = 0.5 * k, 0.5 * x
    if y < a + 1.0:
        return max(0.0, 1.0 - _lower_series(a, y))
    return _upper_fraction(a, y)
