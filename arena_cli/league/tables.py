"""A league's ratings from every stored match: the tallies of each pairing on each map, fitted
and bootstrapped by the code `arena tournament` uses (arena_cli.jobs.standings), so a
tournament's matches imported give its standings exactly; each map's standings; the rating
history as entrants arrived."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

from arena_cli.base.limits import MAX_MATCHES, MAX_STEPS
from arena_cli.base.rules import Rules
from arena_cli.jobs.map_standings import MapStanding, map_standings
from arena_cli.jobs.results import RecordError, check_combat
from arena_cli.jobs.settings import TournamentSettings
from arena_cli.jobs.standings import PairingTally, Standing, missing_intervals, standings
from arena_cli.league.settings import LeagueSettings
from arena_cli.league.store import Entrant, LeagueError, StoredMatch


@dataclass(frozen=True)
class LeagueTable:
    standings: list[Standing]
    by_map: list[MapStanding]
    intervals: str | None  # why there are none (None: there are)
    matches: int


@dataclass(frozen=True)
class MapName:
    name: str
    sha256: str


def map_labels(settings: LeagueSettings) -> list[str]:
    """Each map as the tables name it (the name; name@sha where two share a name)."""
    from arena_cli.jobs.runner import map_labels as labels

    return labels([MapName(n, s) for n, s in zip(settings.maps, settings.map_sha256, strict=True)])


def check_matches(
    settings: LeagueSettings, entrants: Sequence[Entrant], played: Sequence[StoredMatch], where: str
) -> None:
    """Every stored match names two entrants, one of the league's maps, a colour and an
    outcome; its pair has the league's seed, and is stored once a colour; its steps and
    successes fit its outcome (LeagueError with one line otherwise: a database edited by
    hand)."""
    ids = {e.id for e in entrants}
    n = len(settings.maps)
    seen: set[tuple[int, int, int, int, int]] = set()
    seeds: dict[int, int] = {}  # a pair's seed, made once (a SeedSequence a match is slow)
    for r in played:
        if r.pair not in seeds and 0 <= r.pair < MAX_MATCHES:
            seeds[r.pair] = settings.pair_seed(r.pair)
        key = (r.a, r.b, r.map, r.pair, r.swap)
        if (
            r.a not in ids
            or r.b not in ids
            or not r.a < r.b
            or not 0 <= r.map < n
            or r.swap not in (0, 1)
            or r.outcome not in ("blue", "red", "draw", "timeout")
            or not 0 <= r.pair < MAX_MATCHES
            or r.seed != seeds[r.pair]
            or not 0 <= r.steps <= MAX_STEPS
            or key in seen
            or not _combat_fits(r, settings.rule_set)
        ):
            raise LeagueError(f"league {where}: its match records are damaged (match {r.id})")
        seen.add(key)


def _combat_fits(r: StoredMatch, rules: Rules) -> bool:
    """A match's combat fields: none under stag-hunt (nor for a crash's loss), else health
    within the rules and a first 2 vs 1 that fits the steps."""
    if not rules.combat or r.failure is not None:
        none = r.health is None and r.first_2v1 is None and r.first_2v1_step is None
        # stag-hunt's successes: a 2 vs 1 at the end (a crash's loss is the crasher's)
        fits = r.failure is not None or (r.blue_success, r.red_success) == (
            r.outcome in ("blue", "draw"),
            r.outcome in ("red", "draw"),
        )
        return none and fits
    if r.health is None or r.first_2v1 is None or r.first_2v1_step is None:
        return False
    data = {
        "health": list(r.health),
        "first_2v1": r.first_2v1,
        "first_2v1_step": r.first_2v1_step,
        "outcome": r.outcome,
        "steps": r.steps,
    }
    try:  # a run's own check (each map's max_steps is not at hand here)
        check_combat(data, None, rules)
    except RecordError:
        return False
    return (r.blue_success, r.red_success) == (r.outcome == "blue", r.outcome == "red")


def as_tournament(settings: LeagueSettings, entrants: Sequence[Entrant]) -> TournamentSettings:
    """The tournament whose tables a league's are: its entrants (by name) on its maps."""
    return TournamentSettings(
        tuple(e.name for e in entrants),
        maps=settings.maps,
        seed=settings.seed,
        bootstrap=settings.bootstrap,
        rules=settings.rules,
    )


def tallies(
    settings: LeagueSettings, entrants: Sequence[Entrant], played: Sequence[StoredMatch]
) -> list[PairingTally]:
    """One tally per map and pairing of entrants (entrants in the order they came), map by
    map: a tournament's order, so the bootstrap draws the same."""
    index = {e.id: k for k, e in enumerate(entrants)}
    labels = map_labels(settings)
    pairings = list(combinations(range(len(entrants)), 2))
    at = {
        (m, p): k for k, (m, p) in enumerate((m, p) for m in range(len(labels)) for p in pairings)
    }
    out = [PairingTally(labels[m], a, b) for m in range(len(labels)) for a, b in pairings]
    for r in played:
        a, b = sorted((index[r.a], index[r.b]))
        swap = r.swap if index[r.a] < index[r.b] else 1 - r.swap
        out[at[(r.map, (a, b))]].add(swap, r.record())
    return out


def league_table(
    settings: LeagueSettings,
    entrants: Sequence[Entrant],
    played: Sequence[StoredMatch],
    intervals: bool = True,
) -> LeagueTable:
    """The pooled standings and each map's (several maps), from every stored match."""
    if not entrants:
        return LeagueTable([], [], "n/a: no entrants yet", 0)
    t = as_tournament(settings, entrants)
    tally = tallies(settings, entrants, played)
    rows, _ = standings(t, tally, intervals)
    by_map = map_standings(t, tally, intervals) if len(settings.maps) > 1 else []
    why = missing_intervals(tally, intervals) if played else "n/a: no matches yet"
    return LeagueTable(rows, by_map, why, len(played))


@dataclass(frozen=True)
class HistoryPoint:
    """The ratings (by entrant name) fitted on the matches stored before entrant `after`
    joined, or on all of them (`after` None: now)."""

    after: str | None
    matches: int
    ratings: dict[str, float]


def history(
    settings: LeagueSettings,
    entrants: Sequence[Entrant],
    played: Sequence[StoredMatch],
    finished: dict[int, float],
) -> list[HistoryPoint]:
    """The ratings as entrants arrived: before each entrant's arrival (from the third on,
    once some match was played), the fit of what had been played by then; and now. Point
    estimates only (no bootstrap)."""
    points = []
    for k, joined in [*((k, e) for k, e in enumerate(entrants) if k >= 2), (len(entrants), None)]:
        known = entrants[:k]
        ids = {e.id for e in known}
        upto = [
            r
            for r in played
            if r.a in ids
            and r.b in ids
            and (joined is None or finished.get(r.id, 0.0) <= joined.added)
        ]
        if not upto:
            continue  # nothing played yet: no ratings to draw
        rows = league_table(settings, known, upto, intervals=False).standings
        points.append(
            HistoryPoint(
                None if joined is None else joined.name,
                len(upto),
                {s.policy: s.rating for s in rows if s.rating is not None},
            )
        )
    return points
