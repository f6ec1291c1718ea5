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
from arena_cli.jobs.map_standings import STANDINGS_BY_MAP, MapStanding, write_map_tables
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
    own_files = (*TABLES, "crosstable.png", STANDINGS_BY_MAP)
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


def tournament_rows(path: Path, rules: Rules) -> tuple[list[list[str]], dict[str, int]]:
    """A tournament's matches.csv read back: its rows after the header (checked), and each
    map's longest match (`results.longest`, what stands in for a map's max_steps where the
    map is not read); RunDirError with one line if it is not such a file."""
    from arena_cli.base.errors import RunDirError
    from arena_cli.base.limits import MAX_MATCHES_CSV_BYTES
    from arena_cli.jobs.results import longest

    columns = tournament_columns(rules)
    try:
        if path.stat().st_size > MAX_MATCHES_CSV_BYTES:
            limit = f"{MAX_MATCHES_CSV_BYTES:,}"
            raise RunDirError(f"{path}: over {limit} bytes, not a file arena wrote")
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle)
            if tuple(next(reader, ())) != columns:
                raise RunDirError(f"{path}: its header is not a tournament's matches.csv")
            rows = list(reader)
    except FileNotFoundError:
        raise RunDirError(f"{path} is missing: this folder's results were never written") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RunDirError(f"{path}: not readable ({type(exc).__name__})") from None
    at = columns.index("steps")
    return rows, longest((row[0], row[at]) for row in rows if len(row) == len(columns))


def recorded_tallies(
    folder: Path, info: dict[str, Any], settings: TournamentSettings
) -> list[PairingTally]:
    """A tournament folder's matches.csv folded into its tallies again, every row checked
    against the settings and the rules (its map, its pairing and colours, its record, each
    pair and colour once); RunDirError names the first line that is not one arena wrote.
    The maps are not read (a folder drawn elsewhere has none): their labels come from
    tournament.json's records, and without --max-steps each map's longest match stands in
    for its max_steps (`results.longest`)."""
    from types import SimpleNamespace

    from arena_cli.base.errors import RunDirError
    from arena_cli.jobs.results import RecordError, match_columns
    from arena_cli.jobs.runner import check_map_records

    where = str(folder / "tournament.json")
    records = info.get("maps")
    if not isinstance(records, list) or not all(
        isinstance(m, dict) and isinstance(m.get("name"), str) and isinstance(m.get("sha256"), str)
        for m in records
    ):
        raise RunDirError(f"{where}: no record of the maps it was played on")
    if len(records) != len(settings.map_names):
        raise RunDirError(f"{where}: its map records do not fit its settings")
    check_map_records(settings.map_names, records, info.get("cwd"), where)
    labels = map_labels([SimpleNamespace(name=m["name"], sha256=m["sha256"]) for m in records])
    specs, rules = settings.specs, settings.rule_set
    tallies = [PairingTally(label, a, b) for label in labels for a, b in settings.pairings()]
    index = {(t.map, f"{specs[t.a]} vs {specs[t.b]}"): t for t in tallies}
    columns, record_columns = tournament_columns(rules), match_columns(rules)
    path = folder / "matches.csv"
    rows, steps = tournament_rows(path, rules)
    seen: set[tuple[str, str, str, str]] = set()
    for n, row in enumerate(rows, start=2):
        bad = RunDirError(f"{path}, line {n}: not a match row this tournament wrote")
        r = dict(zip(columns, row, strict=False))
        t = index.get((r.get("map", ""), r.get("pairing", "")))
        if len(row) != len(columns) or t is None or r["swap"] not in ("0", "1"):
            raise bad
        swap = int(r["swap"])
        colours = (specs[t.b], specs[t.a]) if swap else (specs[t.a], specs[t.b])
        key = (t.map, r["pairing"], r["pair"], r["swap"])
        if (r["blue"], r["red"]) != colours or key in seen:
            raise bad
        seen.add(key)
        cells = ["0", r["pair"], *(r[c] for c in record_columns[2:])]
        try:
            record = MatchRecord.from_row(cells, settings.max_steps or steps.get(t.map, 1), rules)
        except RecordError as exc:
            raise RunDirError(f"{path}, line {n}: {exc}") from None
        t.add(swap, record)
    return tallies


def check_tables(folder: Path, info: dict[str, Any], settings: TournamentSettings) -> None:
    """RunDirError unless pairings.csv, and standings.csv's points and matches, are what the
    folder's matches.csv adds up to (`recorded_tallies`)."""
    import math

    from arena_cli.base.errors import RunDirError
    from arena_cli.jobs.files import read_table
    from arena_cli.jobs.standings import PAIRING_COLUMNS, STANDING_COLUMNS, pairing_rows

    tallies = recorded_tallies(folder, info, settings)
    edited = "not what matches.csv adds up to (was either edited?): play it again"
    made = [[str(x) for x in row] for row in pairing_rows(settings, tallies)]
    table = read_table(folder / "pairings.csv", PAIRING_COLUMNS)
    given = [[row[c] for c in PAIRING_COLUMNS] for row in table]
    if made != given:
        pairs = zip(made, given, strict=False)
        k = next((i for i, (x, y) in enumerate(pairs) if x != y), min(len(made), len(given)))
        raise RunDirError(f"{folder / 'pairings.csv'}, line {k + 2}: {edited}")
    points = dict.fromkeys(settings.specs, 0.0)
    games = dict.fromkeys(settings.specs, 0)
    for t in tallies:
        a, b = settings.specs[t.a], settings.specs[t.b]
        points[a] += t.a_points
        points[b] += t.matches - t.a_points
        games[a] += t.matches
        games[b] += t.matches
    rows = read_table(folder / "standings.csv", STANDING_COLUMNS)
    if sorted(row["policy"] for row in rows) != sorted(settings.specs):
        raise RunDirError(f"{folder / 'standings.csv'}: not a row for each policy once: {edited}")
    for k, row in enumerate(rows, start=2):
        spec = row["policy"]
        try:
            ok = row["matches"] == str(games[spec]) and math.isclose(
                float(row["score"]), points[spec], rel_tol=1e-5, abs_tol=1e-9
            )
        except (KeyError, ValueError):
            ok = False
        if not ok:
            raise RunDirError(f"{folder / 'standings.csv'}, line {k}: {edited}")
