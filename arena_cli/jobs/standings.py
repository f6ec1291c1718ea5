"""A tournament's tables: the tally of each pairing, the standings with their Bradley-Terry
ratings, pairings.csv, standings.csv, crosstable.csv (and crosstable.png) written from them,
and their readers (`read_standings`, `read_pairings`, `Crosstable`) for `arena report`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from arena_cli.base import atomic
from arena_cli.base.errors import RunDirError
from arena_cli.jobs.files import read_table
from arena_cli.jobs.results import MatchRecord
from arena_cli.jobs.settings import TournamentSettings
from arena_cli.stats import sprt

# how a pairing's matches ended, as pairings.csv and a duel's by-map.csv both write it: draws,
# timeouts, then the spawn pairs that scored 0, 0.5, 1, 1.5 and 2 points (the pentanomial)
OUTCOME_COLUMNS = ("draws", "timeouts", "pairs_0", "pairs_0.5", "pairs_1", "pairs_1.5", "pairs_2")
PAIRING_COLUMNS = (
    "map",
    "a",
    "b",
    "pairs",
    "matches",
    "a_score",
    "b_score",
    "a_2v1_rate",
    "b_2v1_rate",
    *OUTCOME_COLUMNS,
)
STANDING_COLUMNS = (
    "rank",
    "policy",
    "rating",
    "ci_low",
    "ci_high",
    "score",
    "matches",
    "2v1_rate",
    "los_next",
    "bound",
)


def score_of(outcome: str, team: str) -> float:
    """A match's score for the policy playing `team`: 1 win, 0 loss, 0.5 draw or timeout."""
    if outcome in ("draw", "timeout"):
        return 0.5
    return 1.0 if outcome == team else 0.0


def made_2v1(r: MatchRecord) -> tuple[bool, bool]:
    """(blue, red) made the match's 2 vs 1: under stag-hunt had it at the final step, under
    combat had the first one (alone, or at the same step as the other team)."""
    if r.first_2v1 is not None:
        return r.first_2v1 in ("blue", "both"), r.first_2v1 in ("red", "both")
    return r.blue_success, r.red_success


@dataclass
class PairingTally:
    """What the finished matches of one pairing on one map add up to."""

    map: str
    a: int
    b: int
    matches: int = 0
    a_points: float = 0.0
    a_success: int = 0
    b_success: int = 0
    draws: int = 0
    timeouts: int = 0
    score1: dict[int, float] = field(default_factory=dict)  # pair -> a's score, a blue
    score2: dict[int, float] = field(default_factory=dict)  # pair -> a's score, a red

    def add(self, swap: int, r: MatchRecord) -> None:
        a_team = "red" if swap else "blue"
        s = score_of(r.outcome, a_team)
        (self.score2 if swap else self.score1)[r.match] = s
        self.matches += 1
        self.a_points += s
        blue, red = made_2v1(r)
        self.a_success += red if swap else blue
        self.b_success += blue if swap else red
        self.draws += r.outcome == "draw"
        self.timeouts += r.outcome == "timeout"

    def complete_pairs(self) -> list[int]:
        return sorted(set(self.score1) & set(self.score2))

    def pentanomial(self) -> list[int]:
        pairs = self.complete_pairs()
        return sprt.pentanomial(
            [self.score1[p] for p in pairs], [self.score2[p] for p in pairs]
        ).tolist()


HeatMap = Callable[[list[str], list[list[float | None]]], bytes]
"""Draws crosstable.png from (the policies in standings order, their score shares): given by
the caller, since drawing is the output layer's (arena_cli.output.report_figures.heat_map)."""


def missing_intervals(tallies: list[PairingTally], full: bool) -> str | None:
    """Why standings.csv has no rating intervals and no LOS (None: it has them)."""
    from arena_cli.stats.ratings import MIN_BOOTSTRAP_PAIRS

    if not full:
        return "not computed: the tournament stopped before its end (resume it to compute them)"
    if too_few_pairs(tallies):
        return (
            f"n/a: fewer than {MIN_BOOTSTRAP_PAIRS} complete spawn pairs in a pairing on a "
            "map, and a bootstrap over so few gives no interval"
        )
    return None


def too_few_pairs(tallies: list[PairingTally]) -> bool:
    """Some pairing on some map has a complete pair, but too few to resample."""
    from arena_cli.stats.ratings import MIN_BOOTSTRAP_PAIRS

    return any(0 < len(t.complete_pairs()) < MIN_BOOTSTRAP_PAIRS for t in tallies)


@dataclass
class Standing:
    """One row of standings.csv: written by `standings` and read back by `read_standings`.

    `score` is points (1 a win, 0.5 a draw or a timeout) out of `matches`; `rate_2v1` (the
    column "2v1_rate") a fraction 0-1."""

    rank: int
    policy: str
    rating: float | None  # None: no complete spawn pair, so no rating
    ci_low: float | None  # None: no interval (too few pairs, a stopped tournament, a bound)
    ci_high: float | None
    score: float
    matches: int
    rate_2v1: float
    los_next: float | None = None
    bound: str = ""  # "lower" (won every match) or "upper" (lost every one): only a bound

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> Standing:
        def number(key: str) -> float | None:
            text = str(row.get(key, "")).strip()
            return None if text == "" else float(text)

        bound = str(row.get("bound", ""))
        if bound not in ("", "lower", "upper"):
            raise ValueError(f"bound {bound!r}")
        return cls(
            rank=int(float(row["rank"])),
            policy=str(row["policy"]),
            rating=number("rating"),
            ci_low=number("ci_low"),
            ci_high=number("ci_high"),
            score=float(row["score"]),
            matches=int(float(row["matches"])),
            rate_2v1=float(row["2v1_rate"]),
            los_next=number("los_next"),
            bound=bound,
        )


@dataclass
class _Fit:
    """Ratings of the policies with a complete spawn pair (`rated`: their spec indices)."""

    rated: list[int]
    elo: np.ndarray
    took: np.ndarray  # the score each took in those pairs
    games: np.ndarray  # the matches each played in them
    low: np.ndarray | None = None  # None: no bootstrap
    high: np.ndarray | None = None
    los: np.ndarray | None = None

    def bound(self, k: int | None) -> str:
        """A perfect or zero score: the prior, not the data, sets such a rating."""
        if k is None:
            return ""
        return "lower" if self.took[k] == self.games[k] else "upper" if self.took[k] == 0 else ""

    def interval(self, k: int | None) -> tuple[float | None, float | None]:
        """None without a bootstrap, and for a bound: its samples are the prior's too."""
        if k is None or self.low is None or self.high is None or self.bound(k):
            return None, None
        return float(self.low[k]), float(self.high[k])

    def los_over(self, k: int | None, other: int | None) -> float | None:
        if k is None or other is None or self.los is None:
            return None
        return float(self.los[k, other])


def _fit(settings: TournamentSettings, tallies: list[PairingTally], intervals: bool) -> _Fit:
    """Bradley-Terry on the complete pairs; the bootstrap too if `intervals`. A policy without
    a complete pair is left out: the prior alone would give it a rating and a tiny interval."""
    from arena_cli.stats.ratings import SpawnPairs, bradley_terry, rate, score_matrix

    groups, a, b, s1, s2 = [], [], [], [], []
    for g, t in enumerate(tallies):
        for p in t.complete_pairs():
            groups.append(g)
            a.append(t.a)
            b.append(t.b)
            s1.append(t.score1[p])
            s2.append(t.score2[p])
    rated = sorted(set(a) | set(b))
    index = {i: k for k, i in enumerate(rated)}
    pairs = SpawnPairs(
        np.array(groups),
        np.array([index[i] for i in a]),
        np.array([index[j] for j in b]),
        np.array(s1),
        np.array(s2),
    )
    n = len(rated)
    wins = score_matrix(n, pairs)
    fit = _Fit(rated, np.zeros(n), wins.sum(axis=1), (wins + wins.T).sum(axis=1))
    if not groups:
        return fit
    if intervals:
        r = rate(n, pairs, resamples=settings.bootstrap, seed=settings.seed)
        fit.elo, fit.low, fit.high, fit.los = r.elo, r.low, r.high, r.los
    else:
        fit.elo = bradley_terry(n, wins)
    return fit


def standings(
    settings: TournamentSettings, tallies: list[PairingTally], intervals: bool = True
) -> tuple[list[Standing], np.ndarray]:
    """The standings in rating order (the unrated last, by score), and the crosstable of score
    shares (NaN: not played).

    Intervals and LOS come from the bootstrap: only with `intervals`, and only when every
    pairing on every map has MIN_BOOTSTRAP_PAIRS complete pairs; a rating that is only a bound
    (a perfect or zero score: the prior sets it) has no interval either.
    """
    n = len(settings.specs)
    points, games = np.zeros((n, n)), np.zeros((n, n))
    success = np.zeros(n)
    for t in tallies:
        points[t.a, t.b] += t.a_points
        points[t.b, t.a] += t.matches - t.a_points
        games[t.a, t.b] += t.matches
        games[t.b, t.a] += t.matches
        success[t.a] += t.a_success
        success[t.b] += t.b_success
    played = games.sum(axis=1)
    score = points.sum(axis=1)
    fit = _fit(settings, tallies, intervals and not too_few_pairs(tallies))
    at = {i: k for k, i in enumerate(fit.rated)}
    order = sorted(
        range(n), key=lambda i: (i not in at, -fit.elo[at[i]] if i in at else 0.0, -score[i], i)
    )
    rows = []
    for rank, i in enumerate(order, start=1):
        k = at.get(i)
        nxt = at.get(order[rank]) if rank < n else None
        bound = fit.bound(k)
        rows.append(
            Standing(
                rank,
                settings.specs[i],
                None if k is None else float(fit.elo[k]),
                *fit.interval(k),
                float(score[i]),
                int(played[i]),
                float(success[i] / played[i]) if played[i] else 0.0,
                fit.los_over(k, nxt),
                bound,
            )
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        shares = np.where(games > 0, points / np.where(games > 0, games, 1), np.nan)
    return rows, shares


def pairing_rows(settings: TournamentSettings, tallies: list[PairingTally]) -> list[list[Any]]:
    """pairings.csv's rows, as written, from the tallies."""
    rows = []
    for t in tallies:
        pent = t.pentanomial()
        n = t.matches
        rows.append(
            [
                t.map,
                settings.specs[t.a],
                settings.specs[t.b],
                sum(pent),
                n,
                _f(t.a_points),
                _f(n - t.a_points),
                _f(t.a_success / n if n else 0.0),
                _f(t.b_success / n if n else 0.0),
                t.draws,
                t.timeouts,
                *pent,
            ]
        )
    return rows


def write_tables(
    out: Path,
    settings: TournamentSettings,
    tallies: list[PairingTally],
    full: bool = True,
    heat_map: HeatMap | None = None,
) -> list[Standing]:
    """pairings.csv, standings.csv, crosstable.csv and, if `full`, the rating intervals and
    (given a `heat_map`) crosstable.png; else the ratings alone, which is quick."""
    specs = settings.specs
    atomic.write_csv(out / "pairings.csv", PAIRING_COLUMNS, pairing_rows(settings, tallies))
    table, shares = standings(settings, tallies, full)
    atomic.write_csv(out / "standings.csv", STANDING_COLUMNS, [standing_row(s) for s in table])
    order = [specs.index(s.policy) for s in table]
    atomic.write_csv(
        out / "crosstable.csv",
        ("policy", *[specs[j] for j in order]),
        [
            [specs[i], *["" if np.isnan(shares[i, j]) else _f(100 * shares[i, j]) for j in order]]
            for i in order
        ],
    )
    if not full or heat_map is None:
        (out / "crosstable.png").unlink(missing_ok=True)  # an earlier attempt's: out of date
        return table
    png = heat_map(
        [specs[i] for i in order],
        [[None if np.isnan(shares[i, j]) else float(shares[i, j]) for j in order] for i in order],
    )
    atomic.write_bytes(out / "crosstable.png", png)
    return table


def standing_row(s: Standing) -> list[Any]:
    """A standing as standings.csv writes it."""
    return [
        s.rank,
        s.policy,
        _f(s.rating),
        _f(s.ci_low),
        _f(s.ci_high),
        _f(s.score),
        s.matches,
        _f(s.rate_2v1),
        _f(s.los_next),
        s.bound,
    ]


def _f(x: float | None) -> str:
    return "" if x is None else f"{x:.6g}"


# -- reading the tables back (`arena report`) ----------------------------------------------------

# the columns a reader needs: the rest (LOS, bound, pentanomial counts) came later
STANDINGS_READ = STANDING_COLUMNS[:8]
PAIRINGS_READ = PAIRING_COLUMNS[:11]


@dataclass(frozen=True)
class Pairing:
    """One pairing of two policies on one map. Scores and rates are fractions 0-1.

    `a_score` is a's share of the pairing's points (so a_score + b_score is 1 when every
    point is given out); it is what the crosstable shows when none is given.
    """

    map: str
    a: str
    b: str
    pairs: int
    matches: int
    a_score: float
    b_score: float
    a_2v1_rate: float
    b_2v1_rate: float
    draws: int
    timeouts: int

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> Pairing:
        """From a pairings.csv row as `write_tables` writes it.

        That file's a_score and b_score are points (a's and b's share of the pairing's
        `matches` points), so they are divided by `matches` here; the rates are fractions.
        """
        n = {k: int(float(row[k])) for k in ("pairs", "matches", "draws", "timeouts")}
        games = n["matches"]
        scores = {k: float(row[k]) / games if games else 0.0 for k in ("a_score", "b_score")}
        rates = {k: float(row[k]) for k in ("a_2v1_rate", "b_2v1_rate")}
        return cls(map=str(row["map"]), a=str(row["a"]), b=str(row["b"]), **scores, **rates, **n)


@dataclass(frozen=True)
class Crosstable:
    """score[i][j]: policy i's score share (0-1) against policy j; None where none was played."""

    policies: Sequence[str]
    score: Sequence[Sequence[float | None]]

    def __post_init__(self) -> None:
        n = len(self.policies)
        if len(self.score) != n or any(len(row) != n for row in self.score):
            raise ValueError(f"a crosstable of {n} policies needs an {n} x {n} score table")

    @classmethod
    def from_pairings(cls, pairings: Iterable[Pairing], policies: Sequence[str]) -> Crosstable:
        """Each pair's score share over all its pairings (every map), weighted by matches."""
        index = {p: i for i, p in enumerate(policies)}
        n = len(policies)
        points = [[0.0] * n for _ in range(n)]
        weight = [[0] * n for _ in range(n)]
        for p in pairings:
            if p.a not in index or p.b not in index or p.matches <= 0:
                continue
            i, j = index[p.a], index[p.b]
            points[i][j] += p.a_score * p.matches
            points[j][i] += p.b_score * p.matches
            weight[i][j] += p.matches
            weight[j][i] += p.matches
        score = [
            [points[i][j] / weight[i][j] if weight[i][j] else None for j in range(n)]
            for i in range(n)
        ]
        return cls(list(policies), score)


def read_rows(path: Path, header: tuple[str, ...], parse: Callable[[dict[str, str]], Any]) -> list:
    """Every row of a tournament table, parsed; RunDirError names the line that is not."""
    rows = []
    for k, row in enumerate(read_table(path, header), start=2):
        try:
            got = parse(row)
        except (KeyError, ValueError, TypeError):
            raise RunDirError(f"{path}, line {k}: not a row arena wrote") from None
        values = [v for v in vars(got).values() if isinstance(v, float)]
        if not all(math.isfinite(v) for v in values):
            raise RunDirError(f"{path}, line {k}: a number that is not finite")
        rows.append(got)
    return rows


def read_standings(path: Path) -> list[Standing]:
    """standings.csv's rows; RunDirError names the line that is not one arena wrote."""
    return read_rows(path, STANDINGS_READ, Standing.from_row)


def read_pairings(path: Path) -> list[Pairing]:
    """pairings.csv's rows (scores as fractions); RunDirError names a bad line."""
    return read_rows(path, PAIRINGS_READ, Pairing.from_row)
