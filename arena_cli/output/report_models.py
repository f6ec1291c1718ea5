"""What a report shows: a run's (its settings, summary.csv's rows, a few replays) and a
tournament's (standings, pairings, the crosstable), read from the folder the job wrote.

Each file is read by its reader in jobs/, beside its writer: a run's by RunFolder and
read_summary, a tournament's by read_standings and read_pairings (jobs/standings.py).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from arena_cli.base.errors import ArenaError, ArenaWarning, RunDirError
from arena_cli.jobs.results import RoundSummary, read_summary
from arena_cli.jobs.rundir import read_info_json
from arena_cli.jobs.runfolder import RunFolder, RunInfo
from arena_cli.jobs.standings import (
    Crosstable,
    Pairing,
    Standing,
    read_pairings,
    read_standings,
)
from arena_cli.output.replay_facts import ReplayMatch, load_replay
from arena_cli.world.arena import Arena

# -- a run ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReplayPick:
    """A match shown with a player in a run report, under a heading that says why."""

    label: str  # e.g. "first match blue failed"
    match: ReplayMatch


@dataclass(frozen=True)
class RunReport:
    """Everything a run report shows; `arena` is needed only when there are replays."""

    info: RunInfo
    summary: Sequence[RoundSummary]  # rounds in order, then (optionally) the pooled `all`
    replays: Sequence[ReplayPick] = ()
    arena: Arena | None = None
    title: str | None = None  # default: "arena run: BLUE vs RED on MAP"
    # lines shown above the players: how they were made, or why one is missing
    replay_notes: Sequence[str] = ()


def pick_replays(matches: Sequence[ReplayMatch], limit: int = 3) -> list[ReplayPick]:
    """The first match each team failed in (no 2 vs 1), then the first draw: at most `limit`.

    `matches` in run order (round, then match). A timeout is a failure of both teams, so it
    may answer for both.
    """
    wanted: list[tuple[str, Callable[[ReplayMatch], bool]]] = [
        ("first match blue failed", lambda m: m.outcome in ("red", "timeout")),
        ("first match red failed", lambda m: m.outcome in ("blue", "timeout")),
        ("first draw", lambda m: m.outcome == "draw"),
    ]
    picks: list[ReplayPick] = []
    for label, test in wanted:
        found = next((m for m in matches if test(m)), None)
        if found is None:
            continue
        same = next((p for p in picks if p.match is found), None)
        if same is not None:  # one match, two reasons: one player, both headings
            picks[picks.index(same)] = ReplayPick(
                f"{same.label}; {label.removeprefix('first ')}", found
            )
        else:
            picks.append(ReplayPick(label, found))
    return picks[:limit]


def run_report(folder: RunFolder) -> RunReport:
    """The RunReport of a run folder: its settings, summary.csv and replays of the first
    failure of each team (and the first draw); a replay that cannot be made is left out with
    a warning and a note on the page."""
    summary = read_summary(folder.path / "summary.csv")
    # the same picks as pick_replays (the first failure of each team, then the first draw;
    # one player for one match under both headings), found in one pass over the rows
    index = folder.scan()
    wanted = {}
    for label, found in (
        ("first match blue failed", index.first_blue_fail),
        ("first match red failed", index.first_red_fail),
        ("first draw", index.first_draw),
    ):
        if found is not None:
            wanted.setdefault(found.index, (found, []))[1].append(label)
    notes: list[str] = []
    picks, arena, replayed = [], None, 0
    if wanted:
        try:
            arena = folder.arena()
        except ArenaError as exc:
            notes.append(f"No replays: {exc}.")
            warnings.warn(f"the report has no replays: {exc}", ArenaWarning, stacklevel=1)
    for k in wanted if arena is not None else []:  # in label order, as pick_replays
        found, labels = wanted[k]
        rec = found.record
        try:
            match, again = load_replay(folder, found, arena)
        except ArenaError as exc:
            notes.append(f"Round {rec.round} match {rec.match} is not shown: {exc}.")
            warnings.warn(
                f"round {rec.round} match {rec.match} is left out of the report: {exc}",
                ArenaWarning,
                stacklevel=1,
            )
            continue
        label = "; ".join([labels[0], *(x.removeprefix("first ") for x in labels[1:])])
        picks.append(ReplayPick(label, match))
        replayed += again
    if replayed:
        notes.insert(
            0,
            "This run has no trace.jsonl: the matches below were played again from their seeds "
            "with the run's settings, and each ends as matches.csv records it.",
        )
    return RunReport(folder.run_info(), summary, picks, arena, replay_notes=notes)


# -- a tournament (its files are read by jobs/standings.py) ------------------------------------


@dataclass(frozen=True)
class TournamentReport:
    """Everything a tournament report shows. Without a crosstable, it comes from the pairings."""

    standings: Sequence[Standing]
    pairings: Sequence[Pairing]
    crosstable: Crosstable | None = None
    settings: Sequence[tuple[str, str]] = ()  # key/value rows shown first (maps, seeds, ...)
    title: str = "arena tournament"
    combat: bool = False  # played under combat rules: a 2v1_rate is the first 2 vs 1's


def tournament_report(folder: Path) -> TournamentReport:
    """The TournamentReport of a tournament folder: standings.csv and pairings.csv (whose
    scores are points; Pairing.from_row turns them into fractions)."""
    from arena_cli.jobs.settings import TournamentSettings
    from arena_cli.jobs.tournament import check_tables

    where = str(folder / "tournament.json")
    info = read_info_json(folder, "tournament.json")
    s = TournamentSettings.from_json(info.get("settings"), where)
    standings = read_standings(folder / "standings.csv")
    pairings = read_pairings(folder / "pairings.csv")
    check_tables(folder, info, s)  # the tables are read back: an edited one would be drawn
    known = set(s.specs)
    names = [x.policy for x in standings] + [p for q in pairings for p in (q.a, q.b)]
    stranger = next((n for n in names if n not in known), None)
    if stranger is not None:
        raise RunDirError(f"{folder}: policy {stranger!r} is not one of {where}'s specs")
    rows = [
        ("format", s.format.value),
        ("policies", ", ".join(s.specs)),
        ("maps", ", ".join(s.maps)),
        ("colour-swapped pairs per pairing and map", str(s.pairs)),
        ("base seed", str(s.seed)),
        ("max steps", "each map's" if s.max_steps is None else str(s.max_steps)),
        ("observability", s.observability.value),
        *([("lidar settings", s.lidar)] if s.lidar else []),
        *([("rules", s.rules)] if s.rule_set.combat else []),
        ("bootstrap resamples", str(s.bootstrap)),
    ]
    for key in ("status", "matches_done", "arena_version", "started_utc", "finished_utc"):
        if info.get(key) not in (None, ""):
            rows.append((key.replace("_", " "), str(info[key])[:200]))
    title = f"arena tournament: {len(s.specs)} policies on {', '.join(s.maps)}"
    combat = s.rule_set.combat
    return TournamentReport(standings, pairings, settings=rows, title=title, combat=combat)
