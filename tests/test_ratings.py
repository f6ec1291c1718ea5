"""Bradley-Terry ratings, the stratified bootstrap, percentile intervals and LOS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from arena_cli.stats.ratings import (
    ELO_PER_NATURAL,
    PRIOR_GAMES,
    SpawnPair,
    SpawnPairs,
    _fit_batch,
    bootstrap_ratings,
    bradley_terry,
    likelihood_of_superiority,
    mle_exists,
    percentile_intervals,
    rate,
    score_matrix,
)

ELO_3_TO_1 = 400 * math.log10(3)  # 190.85: the rating gap at which the odds are 3 to 1


def tournament(
    strengths: list[float], pairs_per_group: int, maps: int, seed: int, draw: float = 0.1
) -> SpawnPairs:
    """Synthetic round robin: every pairing on every map, matches drawn from the logistic model.

    A match is a draw with probability ``draw`` (less for very uneven pairings); otherwise the
    expected score is split into wins and losses so that the mean score is exactly the
    logistic expectation.
    """
    rng = np.random.default_rng(seed)
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("group", "a", "b", "score1", "score2")}
    group = 0
    for i in range(len(strengths)):
        for j in range(i + 1, len(strengths)):
            s = 1 / (1 + 10 ** (-(strengths[i] - strengths[j]) / 400))
            d = min(draw, 2 * min(s, 1 - s))  # fewer draws where one side nearly always wins
            p = [(1 - s) - d / 2, d, s - d / 2]  # loss, draw, win
            for _ in range(maps):
                rows["group"].append(np.full(pairs_per_group, group))
                rows["a"].append(np.full(pairs_per_group, i))
                rows["b"].append(np.full(pairs_per_group, j))
                for key in ("score1", "score2"):
                    rows[key].append(rng.choice([0.0, 0.5, 1.0], size=pairs_per_group, p=p))
                group += 1
    return SpawnPairs(**{k: np.concatenate(v) for k, v in rows.items()})


# --- Bradley-Terry point estimates -------------------------------------------------------


def test_two_players_three_of_four_by_hand():
    # L = 3 log s + log(1 - s) is maximal at s = 3/4: odds 3, a gap of 400 log10(3) Elo.
    wins = np.array([[0.0, 3.0], [1.0, 0.0]])
    exact = bradley_terry(2, wins, prior=1e-9)
    np.testing.assert_allclose(exact, [ELO_3_TO_1 / 2, -ELO_3_TO_1 / 2], atol=1e-4)
    assert exact[0] == pytest.approx(95.42, abs=0.005)
    # The default prior (0.01 virtual draws each) pulls each rating in by 0.155 Elo on these
    # 4 matches: the documented tolerance is 0.2 Elo.
    default = bradley_terry(2, wins)
    np.testing.assert_allclose(default, [95.42, -95.42], atol=0.2)
    assert abs(default[0]) < abs(exact[0])


def test_three_players_consistent_odds_by_hand():
    # Data exactly proportional to the model with gaps of 190.85 Elo (odds 3 and 9) satisfy
    # the likelihood equations sum_j n_ij s_ij = sum_j w_ij, so they are the MLE.
    wins = np.array([[0.0, 3.0, 9.0], [1.0, 0.0, 3.0], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(
        bradley_terry(3, wins, prior=1e-9), [ELO_3_TO_1, 0.0, -ELO_3_TO_1], atol=1e-4
    )


def test_half_points_count_as_half_a_win_each_way():
    # 2 wins, 2 draws, 0 losses is a score of 3 of 4, the same as 3 wins and 1 loss.
    pairs = SpawnPairs.from_records([SpawnPair(0, 0, 1, 1.0, 0.5), SpawnPair(0, 0, 1, 0.5, 1.0)])
    wins = score_matrix(2, pairs)
    np.testing.assert_array_equal(wins, [[0.0, 3.0], [1.0, 0.0]])
    np.testing.assert_allclose(bradley_terry(2, wins, prior=1e-9)[0], ELO_3_TO_1 / 2, atol=1e-4)


def test_symmetric_cycle_is_all_zero():
    # A beats B, B beats C, C beats A, all 2 to 1: nobody is stronger.
    wins = np.array([[0.0, 2.0, 1.0], [1.0, 0.0, 2.0], [2.0, 1.0, 0.0]])
    np.testing.assert_allclose(bradley_terry(3, wins), 0.0, atol=1e-9)


def test_perfect_score_is_finite_and_flagged():
    wins = np.full((4, 4), 50.0)
    np.fill_diagonal(wins, 0.0)
    wins[0, 1:], wins[1:, 0] = 100.0, 0.0  # player 0 wins every match
    r = bradley_terry(4, wins)
    assert np.all(np.isfinite(r))
    assert r[0] > 1000  # far above, by an amount the prior decides
    np.testing.assert_allclose(r[1:], r[1], atol=1e-6)
    assert not mle_exists(wins)
    wins[1, 0] = 1.0
    assert mle_exists(wins)


def test_pull_of_the_prior_is_negligible_on_real_amounts_of_data():
    wins = np.array([[0.0, 150.0], [50.0, 0.0]])  # 200 matches, 3 to 1
    np.testing.assert_allclose(bradley_terry(2, wins)[0], ELO_3_TO_1 / 2, atol=0.01)


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        bradley_terry(2, np.zeros((3, 3)))
    with pytest.raises(ValueError):
        bradley_terry(2, np.array([[1.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError):
        bradley_terry(2, np.array([[0.0, -1.0], [0.0, 0.0]]))
    with pytest.raises(ValueError):
        bradley_terry(2, np.array([[0.0, 1.0], [1.0, 0.0]]), prior=0.0)


# Random score matrices in half points, zeros and perfect scores included.
score_matrices = st.integers(2, 6).flatmap(
    lambda n: st.lists(st.integers(0, 12), min_size=n * n, max_size=n * n).map(
        lambda v, n=n: _zero_diagonal(np.array(v, dtype=float).reshape(n, n) / 2)
    )
)


def _zero_diagonal(w: np.ndarray) -> np.ndarray:
    np.fill_diagonal(w, 0.0)
    return w


@settings(max_examples=60, deadline=None)
@given(wins=score_matrices, data=st.data())
def test_relabelling_players_permutes_ratings(wins, data):
    n = len(wins)
    perm = np.array(data.draw(st.permutations(range(n))))
    r = bradley_terry(n, wins)
    # New player k is old player perm[k].
    permuted = bradley_terry(n, wins[np.ix_(perm, perm)])
    np.testing.assert_allclose(permuted, r[perm], atol=1e-3)


@settings(max_examples=60, deadline=None)
@given(wins=score_matrices)
def test_mean_zero_and_likelihood_equations(wins):
    n = len(wins)
    r = bradley_terry(n, wins)
    assert abs(r.mean()) < 1e-9
    # At the optimum each player's expected score equals its actual score, up to the prior's
    # pull, which is prior * (sigma(theta_i) - 1/2), at most prior / 2 in size.
    p = 1 / (1 + np.exp(-(r[:, None] - r[None, :]) / ELO_PER_NATURAL))
    expected = ((wins + wins.T) * p).sum(axis=1)
    np.testing.assert_allclose(expected, wins.sum(axis=1), atol=PRIOR_GAMES / 2 + 1e-6)


@settings(max_examples=30, deadline=None)
@given(wins=score_matrices)
def test_swapping_every_result_negates_ratings(wins):
    np.testing.assert_allclose(
        bradley_terry(len(wins), wins.T), -bradley_terry(len(wins), wins), atol=1e-3
    )


@settings(max_examples=30, deadline=None)
@given(stack=st.lists(score_matrices, min_size=1, max_size=6), start=st.integers(0, 2))
# found by hypothesis: a perfect score started the wrong way round took a full Newton step to
# where the sigmoids saturate, and the next Hessian was singular (LinAlgError)
@example(stack=[np.array([[0.0, 5.0], [0.0, 0.0]]), np.array([[0.0, 0.5], [5.5, 0.0]])], start=2)
def test_the_batched_bootstrap_fit_finds_each_matrix_own_optimum(stack, start):
    """The bootstrap fits all resamples in one batch of Newton steps; each row must be the
    rating that fitting its score matrix alone gives (perfect and zero scores included)."""
    n = len(stack[0])
    stack = [w for w in stack if len(w) == n]
    wins = np.stack(stack)
    x0 = [np.zeros(n), bradley_terry(n, stack[0]) / ELO_PER_NATURAL, np.linspace(-3, 3, n)][start]
    batch = _fit_batch(wins, PRIOR_GAMES, x0) * ELO_PER_NATURAL
    batch -= batch.mean(axis=1, keepdims=True)
    for row, w in zip(batch, stack, strict=True):
        # both stop at the same gradient tolerance, which leaves a few hundredths of an Elo
        # in the flat direction of a near-perfect score
        np.testing.assert_allclose(row, bradley_terry(n, w), atol=0.1)


# --- bootstrap, intervals, LOS --------------------------------------------------------------


@pytest.fixture(scope="module")
def five():
    """Five policies 100 Elo apart, 10 pairings x 2 maps x 40 pairs."""
    return tournament([200, 100, 0, -100, -200], pairs_per_group=40, maps=2, seed=7)


def test_bootstrap_is_deterministic_under_a_seed(five):
    a = bootstrap_ratings(5, five, resamples=100, seed=3)
    b = bootstrap_ratings(5, five, resamples=100, seed=3)
    c = bootstrap_ratings(5, five, resamples=100, seed=4)
    assert a.shape == (100, 5)
    assert np.array_equal(a, b)  # bit-identical
    assert not np.allclose(a, c)
    np.testing.assert_allclose(a.mean(axis=1), 0.0, atol=1e-9)


def test_rate_gives_sensible_standings(five):
    result = rate(5, five, resamples=300, seed=1)
    assert result.mle_exists
    assert np.all(result.low <= result.elo) and np.all(result.elo <= result.high)
    assert np.all(result.high - result.low > 10)  # 320 matches per player is not exact
    assert list(np.argsort(-result.elo)) == [0, 1, 2, 3, 4]
    # Each estimate within 4 standard errors (about 12 Elo here) of the truth.
    np.testing.assert_allclose(result.elo, [200, 100, 0, -100, -200], atol=50)
    assert result.los[0, 4] > 0.99
    np.testing.assert_allclose(result.los + result.los.T, 1.0)
    np.testing.assert_allclose(np.diag(result.los), 0.5)


def test_los_of_equal_players_is_near_one_half():
    # Balanced data (the pair scores of B mirror those of A), not random data: for truly equal
    # players the LOS of one random data set is itself uniform on [0, 1].
    scores = [(0.0, 0.0)] * 10 + [(0.5, 0.0)] * 20 + [(1.0, 0.0)] * 40 + [(1.0, 0.5)] * 20
    scores += [(1.0, 1.0)] * 10
    pairs = SpawnPairs.from_records(SpawnPair(0, 0, 1, s1, s2) for s1, s2 in scores)
    los = likelihood_of_superiority(bootstrap_ratings(2, pairs, resamples=1000, seed=0))
    assert los[0, 1] == pytest.approx(0.5, abs=0.06)  # bootstrap noise: sd 0.016
    # Every pair a draw both ways: every sample is exactly 0, and ties count half.
    draws = SpawnPairs.from_records([SpawnPair(0, 0, 1, 0.5, 0.5)] * 10)
    assert likelihood_of_superiority(bootstrap_ratings(2, draws, 50, 0))[0, 1] == 0.5


def test_los_counts_ties_half():
    samples = np.array([[1.0, 0.0], [0.0, 0.0], [-1.0, 0.0], [2.0, 0.0]])
    assert likelihood_of_superiority(samples)[0, 1] == pytest.approx((2 + 0.5) / 4)


def test_percentile_intervals():
    samples = np.arange(1001, dtype=float)[:, None] * [1.0, -1.0]
    low, high = percentile_intervals(samples, 0.95)
    np.testing.assert_allclose(low, [25.0, -975.0])
    np.testing.assert_allclose(high, [975.0, -25.0])


def test_bootstrap_resamples_pairs_not_matches():
    # Matches within a pair are perfectly correlated here (pair scores only 0 or 2), so the
    # spread must be that of 100 pairs, not of 200 independent matches: 3 to 1 in pairs.
    scores = np.array([1.0] * 75 + [0.0] * 25)
    pairs = SpawnPairs(np.zeros(100), np.zeros(100), np.ones(100), scores, scores)
    samples = bootstrap_ratings(2, pairs, resamples=1000, seed=5)
    gap = samples[:, 0] - samples[:, 1]
    # Delta method: f = 0.75, per-pair sd of the score fraction sqrt(f (1 - f)), n = 100.
    f = 0.75
    se = ELO_PER_NATURAL * math.sqrt(f * (1 - f) / 100) / (f * (1 - f))
    assert gap.std() == pytest.approx(se, rel=0.1)  # 40 Elo; resampling matches would give 28
    assert np.median(gap) == pytest.approx(ELO_3_TO_1, abs=10)


def test_bootstrap_stays_within_groups():
    # Two maps with opposite results: resampling within each map keeps each map's 50 pairs,
    # so the total score barely moves (only within-map spread, which is zero here).
    n = 50
    pairs = SpawnPairs(
        group=np.r_[np.zeros(n), np.ones(n)],
        a=np.zeros(2 * n),
        b=np.ones(2 * n),
        score1=np.r_[np.ones(n), np.zeros(n)],
        score2=np.r_[np.ones(n), np.zeros(n)],
    )
    samples = bootstrap_ratings(2, pairs, resamples=50, seed=0)
    np.testing.assert_allclose(samples, 0.0, atol=1e-6)


def test_groups_accept_either_orientation_and_reject_mixed_pairings():
    straight = SpawnPairs.from_records([SpawnPair(0, 0, 1, 1.0, 0.5), SpawnPair(0, 0, 1, 1, 1)])
    mixed = SpawnPairs.from_records([SpawnPair(0, 0, 1, 1.0, 0.5), SpawnPair(0, 1, 0, 0, 0)])
    np.testing.assert_array_equal(score_matrix(2, straight), score_matrix(2, mixed))
    # Same orientation (the first pair's), same counts, so the very same draws.
    assert np.array_equal(bootstrap_ratings(2, straight, 20, 0), bootstrap_ratings(2, mixed, 20, 0))
    bad = SpawnPairs.from_records([SpawnPair(0, 0, 1, 1.0, 0.5), SpawnPair(0, 0, 2, 0, 0)])
    with pytest.raises(ValueError, match="same two players"):
        bootstrap_ratings(3, bad, 10, 0)


def test_spawn_pairs_validate():
    with pytest.raises(ValueError):
        SpawnPairs.from_records([SpawnPair(0, 1, 1, 1.0, 0.0)])
    with pytest.raises(ValueError):
        SpawnPairs.from_records([SpawnPair(0, 0, 1, 0.7, 0.0)])
    with pytest.raises(ValueError):
        score_matrix(2, SpawnPairs.from_records([SpawnPair(0, 0, 2, 1.0, 0.0)]))


def test_bootstrap_fits_in_blocks_give_the_same_samples(five, monkeypatch):
    whole = bootstrap_ratings(5, five, resamples=60, seed=2)
    monkeypatch.setattr("arena_cli.stats.ratings._BATCH_VALUES", 7 * 25)  # blocks of 7 resamples
    assert np.array_equal(bootstrap_ratings(5, five, resamples=60, seed=2), whole)
