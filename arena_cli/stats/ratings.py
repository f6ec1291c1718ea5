"""Bradley-Terry ratings of policies from colour-swapped spawn pairs, with bootstrap intervals.

Design (the model, the prior, the fit, the intervals and LOS): docs/tournaments.md#ratings
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit

from arena_cli.stats.sprt import MIN_INTERVAL_PAIRS, PAIR_SCORES, pair_cells

ELO_PER_NATURAL = 400.0 / math.log(10.0)  # Elo points per unit of natural log-odds
_MAX_NEWTON = 200  # Newton steps of a bootstrap fit (a handful are needed from a warm start)
_MAX_HALVINGS = 40  # halvings of a Newton step in its line search
_BATCH_VALUES = 2_000_000  # values in one block of bootstrap fits (~16 MB an array)
_MAX_STEP = 4.0  # longest Newton step of one rating, in natural log-odds (about 700 Elo)
PRIOR_GAMES = 0.01  # virtual drawn matches per policy against a rating-0 opponent
# Fewer spawn pairs than this in a group (one pairing on one map) and its resamples are too
# few and too alike to stand for its sampling error: one pair resamples only to itself, which
# gave zero-width intervals and LOS 100%. A tournament then reports no interval and no LOS.
MIN_BOOTSTRAP_PAIRS = MIN_INTERVAL_PAIRS
_GTOL = 1e-10  # gradient tolerance of the normalized objective (about 1e-6 Elo on real data)


@dataclass(frozen=True)
class SpawnPair:
    """One colour-swapped spawn pair: one spawn played with a on blue, then with a on red.

    ``group`` identifies the stratum the bootstrap resamples within (one pairing on one map);
    ``score1``/``score2`` are a's scores (0, 0.5 or 1) in the two matches.
    """

    group: int
    a: int
    b: int
    score1: float
    score2: float


@dataclass(frozen=True, eq=False)  # holds arrays: == would be ambiguous
class SpawnPairs:
    """A batch of spawn pairs as parallel 1-D arrays (see ``SpawnPair`` for the fields)."""

    group: np.ndarray
    a: np.ndarray
    b: np.ndarray
    score1: np.ndarray
    score2: np.ndarray

    def __post_init__(self) -> None:
        arrays = {
            "group": np.asarray(self.group, dtype=np.int64),
            "a": np.asarray(self.a, dtype=np.int64),
            "b": np.asarray(self.b, dtype=np.int64),
            "score1": np.asarray(self.score1, dtype=np.float64),
            "score2": np.asarray(self.score2, dtype=np.float64),
        }
        n = arrays["group"].shape
        for name, value in arrays.items():
            if value.ndim != 1 or value.shape != n:
                raise ValueError(f"SpawnPairs.{name} must be 1-D with the length of group")
            object.__setattr__(self, name, value)
        if np.any(self.a == self.b):
            raise ValueError("a spawn pair needs two different players")
        pair_cells(self.score1, self.score2)  # validates the scores

    @classmethod
    def from_records(cls, records: Iterable[SpawnPair]) -> SpawnPairs:
        rows = list(records)
        return cls(
            group=np.array([r.group for r in rows], dtype=np.int64),
            a=np.array([r.a for r in rows], dtype=np.int64),
            b=np.array([r.b for r in rows], dtype=np.int64),
            score1=np.array([r.score1 for r in rows], dtype=np.float64),
            score2=np.array([r.score2 for r in rows], dtype=np.float64),
        )

    def __len__(self) -> int:
        return int(self.group.shape[0])

    @property
    def pair_score(self) -> np.ndarray:
        """a's pair score, 0..2 in steps of 0.5."""
        return self.score1 + self.score2


@dataclass(frozen=True, eq=False)  # holds arrays: == would be ambiguous
class Ratings:
    """Point ratings with bootstrap percentile intervals and likelihoods of superiority."""

    elo: np.ndarray  # (P,) mean 0
    low: np.ndarray  # (P,) lower end of the interval
    high: np.ndarray  # (P,) upper end
    los: np.ndarray  # (P, P) los[i, j] = P(r_i > r_j) over the bootstrap samples
    samples: np.ndarray  # (resamples, P)
    level: float
    mle_exists: bool  # False: some ratings are set by the prior (a perfect or zero score)


def score_matrix(n_players: int, pairs: SpawnPairs) -> np.ndarray:
    """``wins[i, j]``: the score i took from its matches against j (each pair is 2 matches)."""
    _check_players(n_players, pairs)
    wins = np.zeros((n_players, n_players))
    s = pairs.pair_score
    np.add.at(wins, (pairs.a, pairs.b), s)
    np.add.at(wins, (pairs.b, pairs.a), 2.0 - s)
    return wins


def mle_exists(wins: np.ndarray) -> bool:
    """Whether the unregularized maximum likelihood ratings exist (are all finite).

    Ford's condition: the directed graph with an edge i -> j whenever i took some score from
    j is strongly connected. Otherwise a set of players outscored everyone else completely
    and their distance to the rest is set only by the prior.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    wins = np.asarray(wins, dtype=np.float64)
    if wins.shape[0] <= 1:
        return True
    n, _ = connected_components(csr_matrix(wins > 0), directed=True, connection="strong")
    return n == 1


def bradley_terry(
    n_players: int,
    wins: np.ndarray,
    prior: float = PRIOR_GAMES,
    initial: np.ndarray | None = None,
) -> np.ndarray:
    """Bradley-Terry ratings (Elo scale, mean 0) maximizing the regularized likelihood.

    ``wins[i, j]`` is the (possibly fractional) score i took from its matches against j; the
    diagonal must be 0. ``prior`` is the number of virtual drawn matches each player gets
    against a rating-0 opponent (docs/tournaments.md#the-prior); ``initial`` is an optional
    starting point in Elo.
    """
    wins = np.asarray(wins, dtype=np.float64)
    if wins.shape != (n_players, n_players):
        raise ValueError(f"wins must have shape ({n_players}, {n_players}), not {wins.shape}")
    if not np.all(np.isfinite(wins)) or np.any(wins < 0):
        raise ValueError("wins must be finite and non-negative")
    if np.any(np.diag(wins) != 0):
        raise ValueError("wins must have a zero diagonal (a player does not play itself)")
    if not prior > 0:
        raise ValueError("prior must be positive (it keeps perfect scores finite)")
    if n_players == 0:
        return np.zeros(0)
    x0 = np.zeros(n_players) if initial is None else np.asarray(initial, float) / ELO_PER_NATURAL
    theta = _fit(wins, prior, x0)
    elo = theta * ELO_PER_NATURAL
    return elo - elo.mean()


def bootstrap_ratings(
    n_players: int,
    pairs: SpawnPairs,
    resamples: int = 1000,
    seed: int = 0,
    prior: float = PRIOR_GAMES,
) -> np.ndarray:
    """Bootstrap samples of the ratings, shape (resamples, n_players), each row mean 0.

    Spawn pairs are resampled with replacement within each group (pairing x map), the group
    sizes kept; docs/tournaments.md#intervals-and-los says why a multinomial draw per group. The
    same data and seed give bit-identical samples.
    """
    if resamples < 1:
        raise ValueError("resamples must be at least 1")
    _check_players(n_players, pairs)
    ga, gb, n_g, counts = _groups(pairs)
    rng = np.random.default_rng(seed)
    # (resamples, groups, 5) pentanomial counts; p from the group's observed frequencies.
    drawn = rng.multinomial(n_g, counts / n_g[:, None], size=(resamples, len(n_g)))
    a_score = drawn @ PAIR_SCORES  # a's total score per resample and group
    b_score = 2.0 * n_g - a_score
    # All resamples' score matrices at once: flat index r * P * P + i * P + j.
    base = np.arange(resamples)[:, None] * (n_players * n_players)
    flat = np.bincount(
        np.concatenate(
            [(base + ga * n_players + gb).ravel(), (base + gb * n_players + ga).ravel()]
        ),
        weights=np.concatenate([a_score.ravel(), b_score.ravel()]),
        minlength=resamples * n_players * n_players,
    )
    wins = flat.reshape(resamples, n_players, n_players)
    # Every refit starts from the point estimate and runs as one batch of Newton steps: the
    # same optima as one fit at a time, without a thousand optimizer calls.
    start = bradley_terry(n_players, score_matrix(n_players, pairs), prior) / ELO_PER_NATURAL
    # in blocks: a fit holds about ten temporaries the size of its (rows, P, P) stack
    rows = max(1, _BATCH_VALUES // max(1, n_players * n_players))
    elo = np.concatenate(
        [_fit_batch(wins[i : i + rows], prior, start) for i in range(0, resamples, rows)]
    )
    elo *= ELO_PER_NATURAL
    return elo - elo.mean(axis=1, keepdims=True)


def percentile_intervals(samples: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Percentile-method bootstrap interval of each column of ``samples`` (resamples, P)."""
    if not 0 < level < 1:
        raise ValueError("level must be in (0, 1)")
    low, high = np.quantile(np.asarray(samples), [(1 - level) / 2, (1 + level) / 2], axis=0)
    return low, high


def likelihood_of_superiority(samples: np.ndarray) -> np.ndarray:
    """``los[i, j]``: fraction of bootstrap samples with r_i > r_j, ties counted half."""
    s = np.asarray(samples)
    diff = s[:, :, None] - s[:, None, :]
    return np.mean(diff > 0, axis=0) + 0.5 * np.mean(diff == 0, axis=0)


def rate(
    n_players: int,
    pairs: SpawnPairs,
    resamples: int = 1000,
    seed: int = 0,
    level: float = 0.95,
    prior: float = PRIOR_GAMES,
) -> Ratings:
    """Everything a standings table needs: ratings, intervals, LOS matrix, bootstrap samples."""
    wins = score_matrix(n_players, pairs)
    samples = bootstrap_ratings(n_players, pairs, resamples, seed, prior)
    low, high = percentile_intervals(samples, level)
    return Ratings(
        elo=bradley_terry(n_players, wins, prior),
        low=low,
        high=high,
        los=likelihood_of_superiority(samples),
        samples=samples,
        level=level,
        mle_exists=mle_exists(wins),
    )


def _check_players(n_players: int, pairs: SpawnPairs) -> None:
    if len(pairs) and (
        min(pairs.a.min(), pairs.b.min()) < 0 or max(pairs.a.max(), pairs.b.max()) >= n_players
    ):
        raise ValueError(f"player indices must lie in 0..{n_players - 1}")


def _groups(pairs: SpawnPairs) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per group: player a, player b, number of pairs, pentanomial counts from a's side.

    A group's orientation is that of its first pair; a pair listed the other way round is
    flipped (pair score 2 - s, i.e. cell 4 - k). A group must hold a single pairing.
    """
    if len(pairs) == 0:
        raise ValueError("no spawn pairs to resample")
    _, first, inverse = np.unique(pairs.group, return_index=True, return_inverse=True)
    ga, gb = pairs.a[first], pairs.b[first]
    straight = (pairs.a == ga[inverse]) & (pairs.b == gb[inverse])
    flipped = (pairs.a == gb[inverse]) & (pairs.b == ga[inverse])
    if not np.all(straight | flipped):
        raise ValueError("every pair in a group must be between the same two players")
    cells = pair_cells(pairs.score1, pairs.score2)
    cells = np.where(flipped, 4 - cells, cells)
    counts = np.bincount(inverse * 5 + cells, minlength=len(first) * 5).reshape(-1, 5)
    return ga, gb, counts.sum(axis=1), counts.astype(np.float64)


def _fit(wins: np.ndarray, prior: float, x0: np.ndarray) -> np.ndarray:
    """Maximize the regularized log-likelihood; returns theta in natural units."""
    games = wins + wins.T
    # Normalizing by the number of matches keeps the gradient tolerance meaningful for any
    # amount of data.
    scale = 1.0 / (wins.sum() + prior * len(wins))

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        d = theta[:, None] - theta[None, :]
        # -log sigma(x) = log(1 + exp(-x)), computed without overflow.
        f = np.sum(wins * np.logaddexp(0.0, -d)) + 0.5 * prior * np.sum(
            np.logaddexp(0.0, -theta) + np.logaddexp(0.0, theta)
        )
        g = wins * expit(-d)  # d/d(theta_j - theta_i) of each term
        grad = g.sum(axis=0) - g.sum(axis=1) + prior * (expit(theta) - 0.5)
        return f * scale, grad * scale

    def hessian(theta: np.ndarray) -> np.ndarray:
        p = expit(theta[:, None] - theta[None, :])
        c = games * p * (1.0 - p)
        h = -c
        q = expit(theta)
        h[np.diag_indices_from(h)] = c.sum(axis=1) + prior * q * (1.0 - q)
        return h * scale

    result = minimize(
        objective, x0, jac=True, hess=hessian, method="trust-exact", options={"gtol": _GTOL}
    )
    # trust-exact can stop with "a bad approximation caused failure to predict improvement"
    # once the remaining improvement is below float resolution: accept that if the gradient
    # is small, as it then is at the optimum for all practical purposes.
    if not result.success and np.max(np.abs(result.jac)) > 1e-7:
        raise RuntimeError(f"Bradley-Terry fit did not converge: {result.message}")
    return result.x


def _fit_batch(wins: np.ndarray, prior: float, x0: np.ndarray) -> np.ndarray:
    """`_fit` for a stack of score matrices (R, P, P) at once: Newton's method with a
    backtracking line search, row by row; the objective is strictly convex (the prior), so
    it converges to the one optimum from any start. Returns theta (R, P) in natural units."""
    r, n = wins.shape[0], wins.shape[1]
    games = wins + wins.transpose(0, 2, 1)
    scale = 1.0 / (wins.sum(axis=(1, 2)) + prior * n)
    theta = np.broadcast_to(x0, (r, n)).copy()
    diag = np.arange(n)

    def value(t: np.ndarray) -> np.ndarray:
        d = t[:, :, None] - t[:, None, :]
        ties = np.logaddexp(0.0, -t) + np.logaddexp(0.0, t)
        return (wins * np.logaddexp(0.0, -d)).sum(axis=(1, 2)) + 0.5 * prior * ties.sum(axis=1)

    f = value(theta)
    for _ in range(_MAX_NEWTON):
        d = theta[:, :, None] - theta[:, None, :]
        g = wins * expit(-d)
        grad = g.sum(axis=1) - g.sum(axis=2) + prior * (expit(theta) - 0.5)
        live = np.max(np.abs(grad), axis=1) * scale >= _GTOL
        if not live.any():
            break
        p = expit(d)
        c = games * p * (1.0 - p)
        hess = -c
        q = expit(theta)
        hess[:, diag, diag] = c.sum(axis=2) + prior * q * (1.0 - q)
        hess[:, diag, diag] += 1e-12  # never exactly singular, even where sigmoids saturate
        step = np.linalg.solve(hess, grad[:, :, None])[:, :, 0] * live[:, None]
        # a damped step: far from the optimum (a perfect score, a poor start) the curvature
        # is nearly flat and a full Newton step would fly off to where sigmoids saturate
        longest = np.abs(step).max(axis=1)
        step *= np.minimum(1.0, _MAX_STEP / np.maximum(longest, 1e-300))[:, None]
        slope = (grad * step).sum(axis=1)
        t = np.ones(r)
        for _ in range(_MAX_HALVINGS):
            trial = theta - t[:, None] * step
            f_trial = value(trial)
            # (the slack: near the optimum a full step changes f by less than its rounding)
            short = live & ~(f_trial <= f - 1e-4 * t * slope + 1e-12 * np.abs(f))  # NaN: short
            if not short.any():
                break
            t = np.where(short, t / 2, t)
        theta, f = trial, f_trial
    else:
        raise RuntimeError("Bradley-Terry bootstrap fits did not converge")
    return theta
