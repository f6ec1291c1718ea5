"""Generalized sequential probability ratio test (GSPRT) on pentanomial pair-score counts.

Design: docs/tournaments.md#the-test; the Elo estimate: docs/tournaments.md#the-elo-estimate
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

PAIR_SCORES = np.array([0.0, 0.5, 1.0, 1.5, 2.0])  # pair score of each pentanomial cell
NORMALIZED = PAIR_SCORES / 2.0  # a_k: normalized pair score, the mean per-match score
EPSILON = 1e-3  # pairs put in an empty cell (fishtest's regularization)
# fewer pairs give no interval (it is the whole line): the regularized spread of one or two
# pairs says nothing, and one drawn pair came out as +-34 Elo; a tournament's bootstrap needs
# as many
MIN_INTERVAL_PAIRS = 10
_BISECTIONS = 200  # a cap; the loop stops once every bracket is closed (about 50 steps)


@dataclass(frozen=True)
class SprtResult:
    """The state of a test after one look: its LLR, the bounds, and the decision if any."""

    llr: float
    lower: float
    upper: float
    verdict: Literal["H0", "H1"] | None  # None: continue playing


class EloEstimate(NamedTuple):
    """Logistic Elo difference and its confidence interval."""

    elo: float
    low: float
    high: float


def expected_score(elo: ArrayLike) -> np.ndarray | float:
    """Expected per-match score at a logistic Elo difference: 1 / (1 + 10**(-elo/400))."""
    result = 1.0 / (1.0 + np.power(10.0, -np.asarray(elo, dtype=np.float64) / 400.0))
    return float(result) if np.ndim(result) == 0 else result


def elo_from_score(score: ArrayLike) -> np.ndarray | float:
    """Inverse of ``expected_score``; scores 0 and 1 give -inf and +inf."""
    s = np.asarray(score, dtype=np.float64)
    with np.errstate(divide="ignore"):
        result = 400.0 * (np.log10(s) - np.log10(1.0 - s))
    return float(result) if np.ndim(result) == 0 else result


def sprt_bounds(alpha: float, beta: float) -> tuple[float, float]:
    """Wald's (lower, upper) LLR bounds: (log(beta/(1-alpha)), log((1-beta)/alpha))."""
    if not (0 < alpha < 1 and 0 < beta < 1 and alpha + beta < 1):
        raise ValueError("alpha and beta must lie in (0, 1) with alpha + beta < 1")
    return math.log(beta / (1 - alpha)), math.log((1 - beta) / alpha)


def pair_cells(score1: ArrayLike, score2: ArrayLike) -> np.ndarray:
    """Pentanomial cell (0..4) of each pair, from the two match scores (each 0, 0.5 or 1)."""
    s1 = np.asarray(score1, dtype=np.float64)
    s2 = np.asarray(score2, dtype=np.float64)
    if s1.shape != s2.shape:
        raise ValueError("score1 and score2 must have the same shape")
    for s in (s1, s2):
        if not np.all(np.isin(s, (0.0, 0.5, 1.0))):
            raise ValueError("a match score must be 0, 0.5 or 1")
    return np.rint(2.0 * (s1 + s2)).astype(np.int64)


def pentanomial(score1: ArrayLike, score2: ArrayLike) -> np.ndarray:
    """Counts of pairs with pair score 0, 0.5, 1, 1.5, 2 (index 0..4)."""
    return np.bincount(pair_cells(score1, score2).ravel(), minlength=5)


def llr_batch(pentanomials: ArrayLike, elo0: float, elo1: float) -> np.ndarray:
    """The GSPRT log-likelihood ratio of H1 (elo1) against H0 (elo0) for each pentanomial.

    ``pentanomials`` has shape (..., 5); the result has shape (...). The formula:
    docs/tournaments.md#the-test. A row without any pair gives 0.
    """
    counts = _counts(pentanomials)
    n_real = counts.sum(axis=-1)
    reg = np.where(counts == 0, EPSILON, counts)
    n = reg.sum(axis=-1)
    phat = reg / n[..., None]
    s0, s1 = float(expected_score(elo0)), float(expected_score(elo1))
    g0 = _profile(phat, s0)
    # The same computation for both hypotheses when they coincide, hence exactly 0.
    g1 = g0 if s1 == s0 else _profile(phat, s1)
    return np.where(n_real > 0, n * (g0 - g1), 0.0)


def llr(pentanomial: ArrayLike, elo0: float, elo1: float) -> float:
    """The GSPRT log-likelihood ratio of H1 (elo1) against H0 (elo0) for one pentanomial."""
    p = np.asarray(pentanomial)
    if p.shape != (5,):
        raise ValueError("a pentanomial has 5 counts")
    return float(llr_batch(p, elo0, elo1))


def sprt(
    pentanomial: ArrayLike,
    elo0: float,
    elo1: float,
    alpha: float = 0.05,
    beta: float = 0.05,
) -> SprtResult:
    """One look at the data: LLR, Wald's bounds and the verdict (None: keep playing)."""
    if not elo0 < elo1:
        raise ValueError("elo0 must be below elo1")
    lower, upper = sprt_bounds(alpha, beta)
    value = llr(pentanomial, elo0, elo1)
    verdict: Literal["H0", "H1"] | None = None
    if value >= upper:
        verdict = "H1"
    elif value <= lower:
        verdict = "H0"
    return SprtResult(value, lower, upper, verdict)


def elo_estimate(pentanomial: ArrayLike, level: float = 0.95) -> EloEstimate:
    """Logistic Elo difference and its ``level`` normal-approximation interval, the whole
    line under MIN_INTERVAL_PAIRS pairs (docs/tournaments.md#the-elo-estimate)."""
    from scipy.stats import norm

    counts = _counts(pentanomial)
    if counts.shape != (5,):
        raise ValueError("a pentanomial has 5 counts")
    reg = np.where(counts == 0, EPSILON, counts)
    n = reg.sum()
    phat = reg / n
    mu = float(phat @ NORMALIZED)
    var = float(phat @ (NORMALIZED - mu) ** 2)
    half = float(norm.ppf((1 + level) / 2)) * math.sqrt(var / n)
    low, high = max(0.0, mu - half), min(1.0, mu + half)
    if counts.sum() < MIN_INTERVAL_PAIRS:
        low, high = 0.0, 1.0
    return EloEstimate(
        float(elo_from_score(mu)), float(elo_from_score(low)), float(elo_from_score(high))
    )


def _counts(pentanomials: ArrayLike) -> np.ndarray:
    counts = np.asarray(pentanomials, dtype=np.float64)
    if counts.ndim == 0 or counts.shape[-1] != 5:
        raise ValueError("pentanomial counts must have a last axis of length 5")
    if not np.all(np.isfinite(counts)) or np.any(counts < 0):
        raise ValueError("pentanomial counts must be finite and non-negative")
    return counts


def _profile(phat: np.ndarray, s: float) -> np.ndarray:
    """max over theta of sum_k phat_k log(1 + theta (a_k - s)), for each row of phat.

    The maximizer is the root of the secular equation; its left side f(theta) is strictly
    decreasing on the open interval where all 1 + theta (a_k - s) > 0, and goes from +inf to
    -inf there because the end cells (a = 0 and a = 1) have positive mass after
    regularization. So bisection on that interval always converges.
    """
    d = NORMALIZED - s  # (5,)
    lo_end, hi_end = -1.0 / (1.0 - s), 1.0 / s
    lo = np.full(phat.shape[:-1], lo_end)
    hi = np.full(phat.shape[:-1], hi_end)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        # An absolute 1e-15 on theta is far below what the LLR can resolve (the profile is
        # flat at its maximum, so theta's error enters squared); adjacent doubles are the
        # end of the road where |theta| is large.
        if np.all((hi - lo <= 1e-15) | (mid == lo) | (mid == hi)):
            break
        f = np.sum(phat * d / (1.0 + mid[..., None] * d), axis=-1)
        positive = f > 0
        lo = np.where(positive, mid, lo)
        hi = np.where(positive, hi, mid)
    # Stay strictly inside the interval, where every 1 + theta d is positive: an end that
    # never moved is the pole itself.
    theta = np.where(lo == lo_end, hi, np.where(hi == hi_end, lo, 0.5 * (lo + hi)))
    return np.sum(phat * np.log1p(theta[..., None] * d), axis=-1)
