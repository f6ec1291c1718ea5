"""The pentanomial GSPRT: bounds, the log-likelihood ratio, Elo estimates and error rates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize

from arena_cli.stats.sprt import (
    EPSILON,
    NORMALIZED,
    SprtResult,
    elo_estimate,
    elo_from_score,
    expected_score,
    llr,
    llr_batch,
    pair_cells,
    pentanomial,
    sprt,
    sprt_bounds,
)

counts5 = st.lists(st.integers(0, 400), min_size=5, max_size=5).map(np.array)
elos = st.floats(-300, 300)


def test_bounds_formula():
    assert sprt_bounds(0.05, 0.05) == (math.log(0.05 / 0.95), math.log(0.95 / 0.05))
    lower, upper = sprt_bounds(0.05, 0.10)
    assert lower == pytest.approx(math.log(0.10 / 0.95))  # -2.251
    assert upper == pytest.approx(math.log(0.90 / 0.05))  # 2.890
    for bad in [(0.0, 0.05), (0.05, 1.0), (0.6, 0.5)]:
        with pytest.raises(ValueError):
            sprt_bounds(*bad)


def test_logistic_elo():
    assert expected_score(0) == 0.5
    assert expected_score(400) == pytest.approx(10 / 11)
    assert elo_from_score(10 / 11) == pytest.approx(400)
    assert elo_from_score(1.0) == math.inf and elo_from_score(0.0) == -math.inf
    np.testing.assert_allclose(elo_from_score(expected_score(np.array([-250.0, 3.0]))), [-250, 3])


def test_pentanomial_counts_pair_scores():
    s1 = [0, 0.5, 1, 1, 0.5, 1, 0]
    s2 = [0, 0, 0, 0.5, 0.5, 1, 1]
    np.testing.assert_array_equal(pair_cells(s1, s2), [0, 1, 2, 3, 2, 4, 2])
    np.testing.assert_array_equal(pentanomial(s1, s2), [1, 1, 3, 1, 1])
    with pytest.raises(ValueError):
        pentanomial([0.3], [0])


@settings(max_examples=50, deadline=None)
@given(counts=counts5, elo=elos)
def test_llr_is_zero_when_hypotheses_coincide(counts, elo):
    assert llr(counts, elo, elo) == 0.0


@settings(max_examples=50, deadline=None)
@given(counts=counts5, e0=elos, e1=elos)
def test_llr_antisymmetric_and_mirror_symmetric(counts, e0, e1):
    value = llr(counts, e0, e1)
    assert llr(counts, e1, e0) == pytest.approx(-value, rel=1e-7, abs=1e-7)
    # The opponent's view: pair scores mirrored (cell k -> 4 - k) and Elo negated.
    assert llr(counts[::-1], -e0, -e1) == pytest.approx(value, rel=1e-7, abs=1e-7)


def test_llr_matches_an_independent_constrained_fit():
    # Maximize the multinomial likelihood under each constraint E[a] = s directly (SLSQP)
    # and compare with the closed form p_k = p^_k / (1 + theta (a_k - s)).
    counts = np.array([7, 19, 45, 24, 5])
    phat = counts / counts.sum()

    def profile(s: float) -> float:
        res = minimize(
            lambda p: -phat @ np.log(p),
            phat,
            method="SLSQP",
            bounds=[(1e-12, 1)] * 5,
            constraints=[
                {"type": "eq", "fun": lambda p: p.sum() - 1},
                {"type": "eq", "fun": lambda p, s=s: p @ NORMALIZED - s},
            ],
            options={"ftol": 1e-15, "maxiter": 500},
        )
        return counts.sum() * (phat @ np.log(res.x))

    s0, s1 = expected_score(-10), expected_score(25)
    assert llr(counts, -10, 25) == pytest.approx(profile(s1) - profile(s0), rel=1e-5)


def test_llr_agrees_with_the_normal_approximation_on_large_samples():
    # Van den Bergh's approximation LLR ~ N (s1 - s0) (2 mu - s0 - s1) / (2 var).
    counts = np.array([600, 1900, 4400, 2200, 900])
    phat = counts / counts.sum()
    mu = phat @ NORMALIZED
    var = phat @ (NORMALIZED - mu) ** 2
    s0, s1 = expected_score(0), expected_score(10)
    approx = counts.sum() * (s1 - s0) * (2 * mu - s0 - s1) / (2 * var)
    assert llr(counts, 0, 10) == pytest.approx(approx, rel=0.02)


def test_llr_grows_with_evidence():
    base = np.array([6, 18, 44, 22, 10])  # mean above s(20)
    values = [llr(k * base, 0, 20) for k in (1, 2, 4, 8)]
    assert values[0] > 0
    np.testing.assert_allclose(values, [values[0] * k for k in (1, 2, 4, 8)], rtol=1e-9)
    # More of the best pair score is more evidence for H1.
    more = [llr(base + [0, 0, 0, 0, j], 0, 20) for j in range(0, 40, 5)]
    assert np.all(np.diff(more) > 0)


def test_batch_equals_one_at_a_time():
    batch = np.array([[1, 2, 3, 4, 5], [0, 0, 9, 0, 0], [5, 0, 0, 0, 0], [3, 8, 20, 9, 4]])
    np.testing.assert_allclose(
        llr_batch(batch, -5, 15), [llr(row, -5, 15) for row in batch], rtol=0, atol=0
    )
    assert llr_batch(batch.reshape(2, 2, 5), 0, 20).shape == (2, 2)


def test_empty_cells_are_regularized_like_fishtest():
    counts = np.array([0, 10, 30, 14, 0])
    value = llr(counts, 0, 20)
    assert math.isfinite(value)
    assert value == llr(np.where(counts == 0, EPSILON, counts), 0, 20)


def test_no_data_is_no_evidence():
    assert llr(np.zeros(5), 0, 20) == 0.0
    assert sprt(np.zeros(5), 0, 20).verdict is None


def looks(chunk: np.ndarray, elo0: float, elo1: float, max_pairs: int) -> tuple[str | None, int]:
    """Play the same chunk of pairs repeatedly, looking after each; return verdict and pairs."""
    total = np.zeros(5)
    while total.sum() < max_pairs:
        total += chunk
        result = sprt(total, elo0, elo1)
        if result.verdict is not None:
            return result.verdict, int(total.sum())
    return None, int(total.sum())


def test_self_play_accepts_h0_quickly():
    # A policy against itself: every pair is one win each way (or two draws), pair score 1.
    chunk = np.array([0, 0, 50, 0, 0])
    verdict, pairs = looks(chunk, 0, 20, max_pairs=300)
    assert verdict == "H0" and pairs <= 300
    result = sprt(chunk, 0, 20)
    assert math.isfinite(result.llr) and result.llr < -2.5  # about -2.95 after 50 pairs
    assert math.isfinite(llr([0, 0, 10**7, 0, 0], 0, 20))  # stays finite however long


def test_strong_player_accepts_h1():
    verdict, pairs = looks(np.array([0, 1, 4, 15, 30]), 0, 20, max_pairs=300)
    assert verdict == "H1" and pairs <= 100
    verdict, _ = looks(np.array([0, 0, 0, 0, 50]), 0, 20, max_pairs=300)
    assert verdict == "H1"
    # And a clearly weaker one accepts H0.
    verdict, _ = looks(np.array([30, 15, 4, 1, 0]), 0, 20, max_pairs=300)
    assert verdict == "H0"


def test_result_record():
    result = sprt([6, 18, 44, 22, 10], 0, 20, alpha=0.05, beta=0.1)
    assert isinstance(result, SprtResult)
    assert (result.lower, result.upper) == sprt_bounds(0.05, 0.1)
    assert result.lower < result.llr < result.upper and result.verdict is None
    with pytest.raises(ValueError):
        sprt([1, 1, 1, 1, 1], 20, 0)


def test_elo_estimate_by_hand():
    counts = np.array([5, 10, 20, 10, 5])  # symmetric: mean 1/2, Elo 0
    # var = (2 * 5 * 0.25 + 2 * 10 * 0.0625) / 50 = 0.075; se = sqrt(0.075 / 50) = 0.038730
    half = 1.959963984540054 * math.sqrt(0.075 / 50)
    high = 400 * math.log10((0.5 + half) / (0.5 - half))  # 53.2 Elo
    est = elo_estimate(counts)
    assert est.elo == pytest.approx(0.0, abs=1e-9)
    assert est.high == pytest.approx(high) and est.low == pytest.approx(-high)
    assert high == pytest.approx(53.2, abs=0.05)
    elo, low, high = elo_estimate([2, 8, 20, 14, 6])
    assert low < elo < high and elo > 0


def test_elo_estimate_degenerate():
    est = elo_estimate([0, 0, 300, 0, 0])  # self-play: no spread at all
    assert est.elo == pytest.approx(0.0, abs=1e-9) and est.high - est.low < 1
    est = elo_estimate([0, 0, 0, 0, 100])  # all wins: huge, finite estimate; open interval
    assert 1000 < est.elo < math.inf and est.high == math.inf
    assert elo_estimate(np.zeros(5)) == (0.0, -math.inf, math.inf)


def test_elo_estimate_gives_no_interval_under_ten_pairs():
    # one drawn pair gave +-34 Elo, four +-8.5: the regularized spread of so few says nothing
    assert elo_estimate([0, 0, 1, 0, 0]) == pytest.approx((0.0, -math.inf, math.inf))
    low, high = elo_estimate([0, 1, 7, 1, 0])[1:]
    assert (low, high) == (-math.inf, math.inf)
    low, high = elo_estimate([0, 1, 8, 1, 0])[1:]
    assert -math.inf < low < 0 < high < math.inf


# --- error rates of the sequential test, simulated ----------------------------------------


def with_mean(shape: np.ndarray, s: float) -> np.ndarray:
    """The exponential tilt p_k ~ shape_k exp(lam a_k) of a pentanomial shape with mean s."""

    def mean_minus_s(lam: float) -> float:
        w = shape * np.exp(lam * NORMALIZED)
        return w @ NORMALIZED / w.sum() - s

    w = shape * np.exp(brentq(mean_minus_s, -50, 50, xtol=1e-15) * NORMALIZED)
    return w / w.sum()


def simulate(
    p: np.ndarray, elo0: float, elo1: float, alpha: float, beta: float, tests: int, seed: int
) -> tuple[float, float, float, float]:
    """Run ``tests`` sequential tests at once on pairs drawn from ``p``, looking every 50 pairs.

    Returns the fractions accepting H1, accepting H0, still undecided after 20,000 pairs,
    and the mean number of pairs of the decided tests.
    """
    k, max_looks = 50, 400
    rng = np.random.default_rng(seed)
    lower, upper = sprt_bounds(alpha, beta)
    counts = np.zeros((tests, 5))
    verdict = np.zeros(tests, dtype=np.int8)  # +1 H1, -1 H0, 0 undecided
    stopped = np.zeros(tests)
    active = np.arange(tests)
    for look in range(1, max_looks + 1):
        counts[active] += rng.multinomial(k, p, size=active.size)
        value = llr_batch(counts[active], elo0, elo1)
        verdict[active[value >= upper]] = 1
        verdict[active[value <= lower]] = -1
        done = verdict[active] != 0
        stopped[active[done]] = look * k
        active = active[~done]
        if active.size == 0:
            break
    decided = verdict != 0
    return (
        float(np.mean(verdict == 1)),
        float(np.mean(verdict == -1)),
        float(np.mean(~decided)),
        float(stopped[decided].mean()),
    )


# Realistic spreads over all five cells: many split pairs and some clean sweeps either way.
SHAPES = {
    "symmetric": np.array([0.08, 0.20, 0.44, 0.20, 0.08]),
    "skewed": np.array([0.04, 0.12, 0.50, 0.24, 0.10]),
}
TESTS = 10_000
# One-sided Monte Carlo allowance: 3 standard errors of a rate at the nominal level.
SLACK = 3 * math.sqrt(0.05 * 0.95 / TESTS)  # 0.0065 for alpha = 0.05; 0.009 for 0.10


@pytest.mark.parametrize(
    ("shape", "elo0", "elo1", "alpha", "beta"),
    [("symmetric", 0.0, 20.0, 0.05, 0.05), ("skewed", -5.0, 15.0, 0.05, 0.10)],
)
def test_simulated_error_rates_are_within_alpha_and_beta(shape, elo0, elo1, alpha, beta):
    # Under H0 (true mean exactly s(elo0)) accepting H1 is the type I error ...
    p0 = with_mean(SHAPES[shape], expected_score(elo0))
    assert p0 @ NORMALIZED == pytest.approx(expected_score(elo0), abs=1e-12)
    h1_at_0, h0_at_0, undecided0, _ = simulate(p0, elo0, elo1, alpha, beta, TESTS, seed=1)
    assert h1_at_0 <= alpha + SLACK
    # ... and under H1 (true mean exactly s(elo1)) accepting H0 is the type II error.
    p1 = with_mean(SHAPES[shape], expected_score(elo1))
    h1_at_1, h0_at_1, undecided1, _ = simulate(p1, elo0, elo1, alpha, beta, TESTS, seed=2)
    slack_beta = 3 * math.sqrt(beta * (1 - beta) / TESTS)
    assert h0_at_1 <= beta + slack_beta
    # Every test ended well before the cap, so the rates are not flattered by undecided runs.
    assert undecided0 == 0 and undecided1 == 0
    # Looking only every 50 pairs overshoots the bounds, which makes the test conservative,
    # but not absurdly so: it does make mistakes at a rate of the order of alpha and beta.
    assert h1_at_0 > alpha / 4 and h0_at_1 > beta / 4
