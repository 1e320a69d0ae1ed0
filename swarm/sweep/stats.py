"""Uncertainty of a sweep's figures: score intervals on proportions, bootstrap intervals on
quantiles, and the comparison of two cells.

Every proportion (P(settled), a winding number's share, the share of runs closer than a
threshold) carries its Wilson score interval: unlike the normal approximation it stays inside
[0, 1] and keeps close to its nominal coverage at 0 or n successes and for small n. Quantiles
(median and p90 settling time, median closest approach) carry percentile bootstrap intervals
from a generator the caller seeds, so a sweep's summary is the same every time it is computed.
A difference of two proportions carries Newcombe's hybrid score interval (built from the two
Wilson intervals) and the two-sided p-value of Fisher's exact test.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

LEVEL = 0.95
Z = 1.959963984540054  # the standard normal's 97.5 % quantile: two-sided 95 %
Z_POWER = 0.8416212335729143  # its 80 % quantile: the power asked of "runs that would resolve"
BOOTSTRAP_RESAMPLES = 2000


def wilson(k: int, n: int, z: float = Z) -> tuple[float, float] | None:
    """The Wilson score interval of k successes in n trials (None for n = 0)."""
    if n <= 0:
        return None
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # k = 0 and k = n give the bounds 0 and 1 exactly; rounding must not move them.
    return (0.0 if k == 0 else centre - half, 1.0 if k == n else centre + half)


def halfwidth(k: int, n: int) -> float:
    """Half the width of the Wilson interval (inf before any run)."""
    ci = wilson(k, n)
    return math.inf if ci is None else (ci[1] - ci[0]) / 2


def bootstrap_quantile(values: Sequence[float], q: float, rng: np.random.Generator,
                       resamples: int = BOOTSTRAP_RESAMPLES) -> tuple[float, float] | None:
    """The percentile bootstrap interval of the q-quantile of `values` (None if empty); the
    values are sorted first, so the interval does not depend on the order rows were written."""
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return None
    picks = x[rng.integers(0, x.size, size=(resamples, x.size))]
    est = np.quantile(picks, q, axis=1)
    alpha = (1 - LEVEL) / 2
    return float(np.quantile(est, alpha)), float(np.quantile(est, 1 - alpha))


def bootstrap_difference(a: Sequence[float], b: Sequence[float], q: float,
                         rng: np.random.Generator, resamples: int = BOOTSTRAP_RESAMPLES
                         ) -> tuple[float, float] | None:
    """The percentile bootstrap interval of quantile(b) - quantile(a), resampled apart."""
    xa, xb = np.sort(np.asarray(a, dtype=float)), np.sort(np.asarray(b, dtype=float))
    if xa.size == 0 or xb.size == 0:
        return None
    ea = np.quantile(xa[rng.integers(0, xa.size, size=(resamples, xa.size))], q, axis=1)
    eb = np.quantile(xb[rng.integers(0, xb.size, size=(resamples, xb.size))], q, axis=1)
    alpha = (1 - LEVEL) / 2
    return float(np.quantile(eb - ea, alpha)), float(np.quantile(eb - ea, 1 - alpha))


def newcombe(k1: int, n1: int, k2: int, n2: int) -> tuple[float, float] | None:
    """Newcombe's hybrid score interval of p2 - p1 (method 10 of Newcombe 1998)."""
    w1, w2 = wilson(k1, n1), wilson(k2, n2)
    if w1 is None or w2 is None:
        return None
    p1, p2 = k1 / n1, k2 / n2
    (l1, u1), (l2, u2) = w1, w2
    d = p2 - p1
    return (d - math.sqrt((p2 - l2) ** 2 + (u1 - p1) ** 2),
            d + math.sqrt((u2 - p2) ** 2 + (p1 - l1) ** 2))


def fisher_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided p-value of Fisher's exact test of the 2 x 2 table."""
    from scipy.stats import fisher_exact

    return float(fisher_exact(np.array([[k1, n1 - k1], [k2, n2 - k2]])).pvalue)


def runs_to_resolve(p1: float, p2: float) -> int | None:
    """Runs per cell at which a two-sided 5 % test finds p1 != p2 with 80 % power (the normal
    approximation's sample size); None when they are equal."""
    if p1 == p2:
        return None
    bar = (p1 + p2) / 2
    root = Z * math.sqrt(2 * bar * (1 - bar)) + Z_POWER * math.sqrt(
        p1 * (1 - p1) + p2 * (1 - p2))
    return math.ceil(root * root / (p1 - p2) ** 2)
