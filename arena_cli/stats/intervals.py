"""Interval and test statistics for success rates."""

from __future__ import annotations

import math

Z95 = 1.959963984540054  # two-sided 95% normal quantile


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95% by default)."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def mcnemar_one_sided(losses: int, gains: int) -> float:
    """Exact one-sided McNemar p-value for "got worse": P(X >= losses), X ~ Bin(n, 1/2).

    `losses`: paired matches that succeeded before and fail now; `gains`: the reverse.
    """
    n = losses + gains
    if n == 0 or losses == 0:
        return 1.0
    from scipy.stats import binom

    return float(binom.sf(losses - 1, n, 0.5))


def holm(pvalues: list[float]) -> list[float]:
    """Holm step-down adjusted p-values (compare each with the level)."""
    order = sorted(range(len(pvalues)), key=lambda i: pvalues[i])
    adjusted = [1.0] * len(pvalues)
    running = 0.0
    m = len(pvalues)
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def paired_difference_ci(losses: int, gains: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95% interval of (current rate - baseline rate) from paired outcomes (Wald, paired)."""
    if n == 0:
        return -1.0, 1.0
    d = (gains - losses) / n
    var = ((gains + losses) - (gains - losses) ** 2 / n) / (n * n)
    half = z * math.sqrt(max(var, 0.0))
    return max(-1.0, d - half), min(1.0, d + half)
