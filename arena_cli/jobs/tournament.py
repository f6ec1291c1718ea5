"""`arena tournament`: many policies, every pairing played in colour-swapped spawn pairs.

Pairings: round-robin (every unordered pair of distinct specs, in the order given) or gauntlet
(the first spec against each of the others), on every map. For each pairing and map, `pairs`
spawns come from the match seeds of `arena run` (round 0, match p); each spawn is played
twice from the same four cells and the same match seed: A blue / B red, then B blue / A red,
so colour and spawn luck cancel within a pair. Every pairing meets the same spawns.

A match scores 1 for the policy that alone reaches its 2 vs 1, 0 for the other, 0.5 each for
a draw or a timeout; a pair's score (0 to 2) is the sum of its two matches. Ratings are
Bradley-Terry on the match scores (`arena_cli.stats.ratings`), on the Elo scale, centred on 0, with
95% intervals from a bootstrap over spawn pairs seeded by the tournament's seed.

The tournament is a FolderJob: resumable, the same files for any workers and backend.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, field, fields
from enum import StrEnum
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from arena_cli.base import atomic
from arena_cli.base.codes import Observability
from arena_cli.base.errors import UsageError
from arena_cli.base.limits import MAX_MATCHES, MAX_SEED, MAX_STEPS, MAX_TOTAL_MATCHES
from arena_cli.engine.prepare import MapSource, describe_specs, read_map
from arena_cli.jobs.backends import check_backend
from arena_cli.jobs.chunks import Chunk, Job, Matchup
from arena_cli.jobs.results import MatchRecord
from arena_cli.jobs.rundir import RunDir
from arena_cli.jobs.runner import (
    FolderJob,
    check_new_folder,
    check_resumable,
    new_info,
    pinned,
    recorded_maps,
    recorded_policies,
    reopened,
    start_folder,
    working_directory,
)
from arena_cli.jobs.settings import (
    BATCH,
    MAX_BATCH,
    Execution,
    canonical_lidar,
    check_int,
    check_lidar,
    fingerprint_of,
    without_unset_lidar,
)
from arena_cli.stats import sprt
from arena_cli.world.mapfile import DEFAULT_MAP

MATCH_COLUMNS = (
    "map",
    "pairing",
    "pair",
    "swap",
    "seed",
    "blue",
    "red",
    "outcome",
    "steps",
    "blue_success",
    "red_success",
)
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
    "draws",
    "timeouts",
    "pairs_0",
    "pairs_0.5",
    "pairs_1",
    "pairs_1.5",
    "pairs_2",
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
BOOTSTRAP = 1000
TABLES = ("matches.csv", "pairings.csv", "standings.csv", "crosstable.csv")


class Format(StrEnum):
    ROUND_ROBIN = "round-robin"
    GAUNTLET = "gauntlet"


@dataclass(frozen=True)
class TournamentSettings:
    """Everything that decides a tournament's results."""

    specs: tuple[str, ...]
    format: Format = Format.ROUND_ROBIN
    maps: tuple[str, ...] = (DEFAULT_MAP,)
    pairs: int = 100
    seed: int = 0
    max_steps: int | None = None  # None: each map's own
    observability: Observability = Observability.FULL
    lidar: str = ""  # `--lidar`: settings over each map's (lidar observability)
    batch: int = BATCH
    bootstrap: int = BOOTSTRAP  # resamples for the rating intervals

    def __post_init__(self) -> None:
        object.__setattr__(self, "lidar", canonical_lidar(self.lidar))
        for name, kind in (("format", Format), ("observability", Observability)):
            value = getattr(self, name)
            if not isinstance(value, kind):
                try:
                    object.__setattr__(self, name, kind(value))
                except ValueError:
                    choices = ", ".join(k.value for k in kind)
                    raise UsageError(f"--{name} must be one of {choices}, got {value!r}") from None
        for name in ("specs", "maps"):
            value = getattr(self, name)
            if isinstance(value, list):
                object.__setattr__(self, name, tuple(value))

    def check(self) -> None:
        for name in ("specs", "maps"):
            value = getattr(self, name)
            if not isinstance(value, tuple) or not all(isinstance(v, str) and v for v in value):
                raise UsageError(f"{name} must be a list of non-empty texts")
        if len(self.specs) < 2:
            raise UsageError("a tournament needs at least two policy specs")
        for name, values in (("policy spec", self.specs), ("--map", self.maps)):
            seen = [v for i, v in enumerate(values) if v in values[:i]]
            if seen:
                raise UsageError(f"{name} {seen[0]!r} is given twice; give each once")
        if not self.maps:
            raise UsageError("a tournament needs at least one --map")
        check_int("--pairs", self.pairs, 1, MAX_MATCHES)
        check_int("--seed", self.seed, 0, MAX_SEED)
        if self.max_steps is not None:
            check_int("--max-steps", self.max_steps, 1, MAX_STEPS)
        check_int("--batch", self.batch, 1, MAX_BATCH)
        check_int("--bootstrap", self.bootstrap, 1, 100_000)
        check_lidar(self.lidar, self.observability)
        if 2 * self.pairs * len(self.pairings()) * len(self.maps) > MAX_TOTAL_MATCHES:
            raise UsageError(f"this tournament would play over {MAX_TOTAL_MATCHES:,} matches")

    def pairings(self) -> list[tuple[int, int]]:
        n = len(self.specs)
        if self.format is Format.GAUNTLET:
            return [(0, j) for j in range(1, n)]
        return list(combinations(range(n), 2))

    @property
    def total(self) -> int:
        return 2 * self.pairs * len(self.pairings()) * len(self.maps)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data.update(
            format=self.format.value,
            observability=self.observability.value,
            specs=list(self.specs),
            maps=list(self.maps),
        )
        return without_unset_lidar(data)

    def fingerprint(self) -> str:
        return fingerprint_of(self.to_json())

    @classmethod
    def from_json(cls, data: Any, where: str) -> TournamentSettings:
        if not isinstance(data, dict):
            raise UsageError(f"{where}: settings must be a mapping")
        names = [f.name for f in fields(cls)]
        unknown = sorted(str(k) for k in data if k not in names)
        if unknown or "specs" not in data:
            raise UsageError(
                f"{where}: unknown setting {unknown[0]!r}"
                if unknown
                else f"{where}: missing setting 'specs'"
            )
        try:
            for name in ("specs", "maps"):
                if name in data and not isinstance(data[name], list):
                    raise UsageError(f"{name} must be a list of non-empty texts")
            settings = cls(**data)
            settings.check()
        except (UsageError, TypeError) as exc:
            raise UsageError(f"{where}: {exc}") from None
        return settings


def score_of(outcome: str, team: str) -> float:
    """A match's score for the policy playing `team`: 1 win, 0 loss, 0.5 draw or timeout."""
    if outcome in ("draw", "timeout"):
        return 0.5
    return 1.0 if outcome == team else 0.0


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
        self.a_success += r.red_success if swap else r.blue_success
        self.b_success += r.blue_success if swap else r.red_success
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
the caller, since drawing is the output layer's (arena_cli.output.report.heat_map)."""


class Tournament(FolderJob):
    info_name = "tournament.json"
    command = "arena tournament"
    heat_map: HeatMap | None = None  # None: no crosstable.png

    def __init__(
        self,
        settings: TournamentSettings,
        execution: Execution,
        out: Path,
        sources: list[MapSource],
        info: dict[str, Any],
    ) -> None:
        self.settings, self.sources = settings, sources
        self.labels = map_labels(sources)
        matchups = []
        for source, shown in zip(sources, self.labels, strict=True):
            max_steps = settings.max_steps or source.spec().max_steps
            for a, b in settings.pairings():
                for swap in (0, 1):
                    blue, red = (
                        (settings.specs[b], settings.specs[a])
                        if swap
                        else (settings.specs[a], settings.specs[b])
                    )
                    label = f"{settings.specs[a]} vs {settings.specs[b]} on {shown}" + (
                        ", colours swapped" if swap else ""
                    )
                    matchups.append(
                        Matchup(
                            blue,
                            red,
                            source.sha256,
                            max_steps,
                            settings.observability,
                            label=label,
                            paired=True,
                        )
                    )
        job = Job(
            {s.sha256: s for s in sources},
            tuple(matchups),
            execution.policy_timeout,
            pinned(info.get("policies")),
        )
        super().__init__(job, out, info, execution, settings.fingerprint())

    @classmethod
    def start(
        cls, settings: TournamentSettings, execution: Execution, out: Path | None, argv: list[str]
    ) -> Tournament:
        settings.check()
        execution.check()
        check_backend(execution)
        sources = [read_map(name, settings.lidar) for name in settings.maps]
        check_distinct_maps(sources, settings.maps)
        policies = describe_specs(list(settings.specs), sources, execution.policy_timeout)
        out = Path(out) if out is not None else default_out(settings)
        check_new_folder(out, cls.command)
        info = new_info(
            argv,
            settings,
            execution,
            maps=[s.describe() for s in sources],
            policies={spec: policies[spec] for spec in settings.specs},
        )
        start_folder(out, info, cls.info_name)
        return cls(settings, execution, out, sources, info)

    @classmethod
    def resume(cls, out: Path, execution: Execution) -> Tournament:
        execution.check()
        info = RunDir(out).read_info(cls.info_name)
        where = str(Path(out) / cls.info_name)
        settings = TournamentSettings.from_json(info.get("settings"), where)
        check_resumable(info, where, settings.fingerprint(), out)
        with working_directory(info.get("cwd")):
            sources = recorded_maps(info, where, list(settings.maps), settings.lidar)
            recorded_policies(
                info, where, {s: s for s in settings.specs}, sources, execution.policy_timeout
            )
        return cls(settings, execution, Path(out), sources, reopened(info, execution))

    def plan(self) -> Iterator[Chunk]:
        """Map by map, pairing by pairing, pair range by pair range: A blue, then B blue."""
        s = self.settings
        n = len(s.pairings())
        for m in range(len(self.sources)):
            for j in range(n):
                for start in range(0, s.pairs, s.batch):
                    for swap in (0, 1):
                        k = (m * n + j) * 2 + swap
                        yield Chunk(k, 0, start, min(start + s.batch, s.pairs), s.seed)

    def n_chunks(self) -> int:
        s = self.settings
        return 2 * len(s.pairings()) * len(self.sources) * -(-s.pairs // s.batch)

    def total(self) -> int:
        return self.settings.total

    def where(self, chunk: Chunk) -> str:
        m = self.job.matchups[chunk.matchup]
        return f"{m.label}, pairs {chunk.start}-{chunk.stop - 1}"

    def tallies(
        self, finished: Iterable[tuple[Chunk, list[MatchRecord]]], matches: Any = None
    ) -> list[PairingTally]:
        """Fold the finished chunks into one tally per (map, pairing); write matches.csv rows
        to `matches` (a csv writer) on the way, in (map, pairing, pair, swap) order."""
        s = self.settings
        pairings = s.pairings()
        tallies = [PairingTally(label, a, b) for label in self.labels for a, b in pairings]
        held: list[tuple[int, MatchRecord]] = []  # a pair range: colour 0, then colour 1
        held_range: tuple[int, int] | None = None

        def flush() -> None:
            if matches is not None:
                for swap, r in sorted(held, key=lambda x: (x[1].match, x[0])):
                    t = tallies[held_range[0]]  # type: ignore[index]
                    blue, red = (
                        (s.specs[t.b], s.specs[t.a]) if swap else (s.specs[t.a], s.specs[t.b])
                    )
                    matches.writerow(
                        [
                            t.map,
                            f"{s.specs[t.a]} vs {s.specs[t.b]}",
                            r.match,
                            swap,
                            r.seed,
                            blue,
                            red,
                            r.outcome,
                            r.steps,
                            int(r.blue_success),
                            int(r.red_success),
                        ]
                    )
            held.clear()

        for chunk, records in finished:
            group, swap = divmod(chunk.matchup, 2)
            if held_range != (group, chunk.start):
                flush()
                held_range = (group, chunk.start)
            for r in records:
                tallies[group].add(swap, r)
                held.append((swap, r))
        flush()
        return tallies

    def write_outputs(self, finished: Iterable[tuple[Chunk, list[MatchRecord]]]) -> Any:
        out = self.dir.path
        with atomic.open_text(out / "matches.csv") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(MATCH_COLUMNS)
            tallies = self.tallies(finished, writer)
        # a stopped tournament writes only what is quick: with many policies or resamples the
        # bootstrap and the heat map take many seconds, and a stop must take few
        full = not self.stopped
        standings = write_tables(out, self.settings, tallies, full, self.heat_map)
        drawn = full and self.heat_map is not None
        self.info["files"] = [*TABLES, *(["crosstable.png"] if drawn else [])]
        self.info.pop("intervals", None)
        why = missing_intervals(tallies, full)
        if why is not None:
            self.info["intervals"] = why
        return standings


def map_labels(sources: list[MapSource]) -> list[str]:
    """Each map as the files name it: its name; where maps share a name, the name and the first
    8 hex digits of its sha256 (`name@1a2b3c4d`), so that their rows can be told apart."""
    names = [s.name for s in sources]
    return [f"{s.name}@{s.sha256[:8]}" if names.count(s.name) > 1 else s.name for s in sources]


def check_distinct_maps(sources: list[MapSource], given: tuple[str, ...]) -> None:
    """Refuse one map given twice under two spellings (its name and its path, two paths): it
    would be played twice and counted twice in the ratings."""
    first: dict[str, str] = {}
    for source, name in zip(sources, given, strict=True):
        if source.sha256 in first:
            raise UsageError(
                f"--map {name} is the same map as --map {first[source.sha256]} (the same "
                f"sha256, {source.sha256[:12]}...); give it once"
            )
        first[source.sha256] = name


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


def default_out(settings: TournamentSettings) -> Path:
    from arena_cli.jobs.run import default_out as stamped

    return stamped(f"tournament-{len(settings.specs)}-policies")


@dataclass
class Standing:
    rank: int
    policy: str
    rating: float | None  # None: no complete spawn pair, so no rating
    ci_low: float | None  # None: no interval (too few pairs, a stopped tournament, a bound)
    ci_high: float | None
    score: float
    matches: int
    rate_2v1: float
    los_next: float | None
    bound: str = ""  # "lower" (won every match) or "upper" (lost every one): only a bound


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
    rows = []
    for t in tallies:
        pent = t.pentanomial()
        n = t.matches
        rows.append(
            [
                t.map,
                specs[t.a],
                specs[t.b],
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
    atomic.write_csv(out / "pairings.csv", PAIRING_COLUMNS, rows)
    table, shares = standings(settings, tallies, full)
    atomic.write_csv(
        out / "standings.csv",
        STANDING_COLUMNS,
        [
            [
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
            for s in table
        ],
    )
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


def _f(x: float | None) -> str:
    return "" if x is None else f"{x:.6g}"
