"""`arena tournament`: many policies, every pairing played in colour-swapped spawn pairs on every
map, as a resumable FolderJob. Settings: `arena_cli.jobs.settings`; tables (standings, ratings,
crosstable): `arena_cli.jobs.standings`.

Rules: docs/rules.md#10-tournaments-and-duels; design: docs/tournaments.md#arena-tournament
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from arena_cli.base import atomic
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.engine.prepare import MapSource
from arena_cli.jobs.chunks import Chunk, Job, Matchup, paired_matchups
from arena_cli.jobs.map_standings import MapStanding, write_map_tables
from arena_cli.jobs.results import COMBAT_COLUMNS, MatchRecord
from arena_cli.jobs.runner import FolderJob, map_labels, pinned
from arena_cli.jobs.settings import Execution, TournamentSettings
from arena_cli.jobs.standings import (
    HeatMap,
    PairingTally,
    missing_intervals,
    write_tables,
)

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


def tournament_columns(rules: Rules = STAG_HUNT) -> tuple[str, ...]:
    """A tournament's (and a duel's) matches.csv columns: combat adds health and the first
    2 vs 1, as a run's do."""
    return (*MATCH_COLUMNS, *COMBAT_COLUMNS) if rules.combat else MATCH_COLUMNS


def pair_cells(r: MatchRecord, swap: int, blue: str, red: str) -> list[Any]:
    """A match's matches.csv cells from `pair` on (MATCH_COLUMNS[2:], and the combat ones):
    what a tournament's rows and a league's export share."""
    flags = [int(r.blue_success), int(r.red_success)]
    return [r.match, swap, r.seed, blue, red, r.outcome, r.steps, *flags, *r.combat_cells()]


TABLES = ("matches.csv", "pairings.csv", "standings.csv", "crosstable.csv")


class Tournament(FolderJob):
    info_name = "tournament.json"
    command = "arena tournament"
    settings_type = TournamentSettings
    heat_map: HeatMap | None = None  # None: no crosstable.png
    per_map_heat_maps = False  # True: crosstables/<map>.png too (several maps only)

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
        self.by_map: list[MapStanding] = []  # each map's standings, once written (several maps)
        matchups: list[Matchup] = []
        specs = settings.specs
        for source, shown in zip(sources, self.labels, strict=True):
            max_steps = settings.max_steps or source.spec().max_steps
            for a, b in settings.pairings():
                matchups += paired_matchups(
                    (specs[a], specs[a]),
                    (specs[b], specs[b]),
                    source,
                    shown,
                    max_steps,
                    settings.observability,
                    settings.rule_set,
                )
        job = Job(
            {s.sha256: s for s in sources},
            tuple(matchups),
            execution.policy_timeout,
            pinned(info.get("policies")),
        )
        self.setup(job, out, info, execution, settings.fingerprint())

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
                    pairing = f"{s.specs[t.a]} vs {s.specs[t.b]}"
                    matches.writerow([t.map, pairing, *pair_cells(r, swap, blue, red)])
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
            writer.writerow(tournament_columns(self.settings.rule_set))
            tallies = self.tallies(finished, writer)
        # a stopped tournament writes only what is quick: with many policies or resamples the
        # bootstrap and the heat map take many seconds, and a stop must take few
        full = not self.stopped
        standings = write_tables(out, self.settings, tallies, full, self.heat_map)
        drawn = full and self.heat_map is not None
        per_map = self.heat_map if self.per_map_heat_maps else None
        self.by_map, map_files = write_map_tables(
            out, self.settings, tallies, standings, full, per_map
        )
        self.info["files"] = [
            *TABLES,
            *map_files[:1],
            *(["crosstable.png"] if drawn else []),
            *map_files[1:],
        ]
        self.info.pop("intervals", None)
        why = missing_intervals(tallies, full)
        if why is not None:
            self.info["intervals"] = why
        return standings
