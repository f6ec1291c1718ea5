"""A tournament over several maps, map by map: standings-by-map.csv (each map's own
Bradley-Terry fit, beside the pooled standings.csv), each map's crosstable drawn on request
(crosstables/<map>.png), their reader, and the one line of per-map spread the terminal shows.

A tournament on one map writes none of these: its standings.csv is its only map's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arena_cli.base import atomic
from arena_cli.base.errors import RunDirError
from arena_cli.jobs.files import read_table
from arena_cli.jobs.settings import TournamentSettings
from arena_cli.jobs.standings import (
    STANDING_COLUMNS,
    STANDINGS_READ,
    HeatMap,
    PairingTally,
    Standing,
    read_rows,
    standing_row,
    standings,
)

STANDINGS_BY_MAP = "standings-by-map.csv"
STANDINGS_BY_MAP_COLUMNS = ("map", *STANDING_COLUMNS)
CROSSTABLES = "crosstables"  # the folder of the per-map heat maps


@dataclass(frozen=True)
class MapStanding:
    """One row of standings-by-map.csv: a policy's standing on one map, from that map's fit."""

    map: str
    standing: Standing


def several_maps(tallies: list[PairingTally]) -> list[str]:
    """The maps of the tallies in play order, or none when there is only one."""
    maps = list(dict.fromkeys(t.map for t in tallies))
    return maps if len(maps) > 1 else []


def map_standings(
    settings: TournamentSettings, tallies: list[PairingTally], intervals: bool
) -> list[MapStanding]:
    """Each map's standings, map by map in play order: the pooled fit's code run on one map's
    tallies, so a map's ratings, intervals and bounds follow the pooled rules."""
    fits = _fits(settings, tallies, intervals)
    return [MapStanding(label, s) for label, table, _ in fits for s in table]


def _fits(
    settings: TournamentSettings, tallies: list[PairingTally], intervals: bool
) -> list[tuple[str, list[Standing], np.ndarray]]:
    """(map, its standings, its score shares) for each map in play order, each fitted once."""
    return [
        (label, *standings(settings, [t for t in tallies if t.map == label], intervals))
        for label in several_maps(tallies)
    ]


def write_map_tables(
    out: Path,
    settings: TournamentSettings,
    tallies: list[PairingTally],
    pooled: list[Standing],
    full: bool,
    heat_map: HeatMap | None = None,
) -> tuple[list[MapStanding], list[str]]:
    """standings-by-map.csv and, given a `heat_map` and `full`, crosstables/<map>.png; (the
    rows, the files written, relative to `out`). Nothing for a tournament on one map."""
    fits = _fits(settings, tallies, full)
    if not fits:
        return [], []
    rows = [MapStanding(label, s) for label, table, _ in fits for s in table]
    atomic.write_csv(
        out / STANDINGS_BY_MAP,
        STANDINGS_BY_MAP_COLUMNS,
        ([r.map, *standing_row(r.standing)] for r in rows),
    )
    written = [STANDINGS_BY_MAP]
    pngs = [Path(CROSSTABLES) / f"{label}.png" for label, _, _ in fits]
    if not full or heat_map is None:
        for png in pngs:  # an earlier attempt's: out of date
            (out / png).unlink(missing_ok=True)
        return rows, written
    folder = out / CROSSTABLES
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        # arena never writes through a link in a job's folder
        raise RunDirError(f"{folder} is a link or a file, not a folder arena made")
    folder.mkdir(exist_ok=True)
    # every map's picture in the pooled standings' order, so that one policy keeps its row
    # from map to map
    order = [settings.specs.index(s.policy) for s in pooled]
    for (_, _, shares), png in zip(fits, pngs, strict=True):
        score = [[_share(shares[i, j]) for j in order] for i in order]
        atomic.write_bytes(out / png, heat_map([settings.specs[i] for i in order], score))
        written.append(png.as_posix())
    return rows, written


def _share(x: float) -> float | None:
    return None if np.isnan(x) else float(x)


def spread_line(
    rows: list[MapStanding], limit: int = 8, where: str = STANDINGS_BY_MAP
) -> str | None:
    """Each policy's worst and best map by its per-map rating, in one line (the first `limit`
    policies in the order of the rows' first map); None without rated rows. A rating that is
    only a bound (the policy won or lost every match on that map) is marked `*`, as the
    standings table marks it."""
    by_policy: dict[str, list[tuple[float, str, str]]] = {}
    for r in rows:
        s = r.standing
        if s.rating is not None:
            by_policy.setdefault(s.policy, []).append((s.rating, r.map, s.bound))
    if not by_policy:
        return None
    parts, bounds = [], False
    for policy, rated in list(by_policy.items())[:limit]:
        ends = min(rated), max(rated)
        bounds = bounds or any(bound for _, _, bound in ends)
        low, high = (f"{x:+.0f}{'*' if bound else ''} ({where})" for x, where, bound in ends)
        parts.append(f"{policy} {low} to {high}")
    more = len(by_policy) - limit
    tail = f"; {more} more" if more > 0 else ""
    note = " (*: won or lost every match on that map, so the rating is only a bound)"
    head = f"per map, worst to best (Elo, {where})"
    return head + ": " + "; ".join(parts) + tail + (note if bounds else "")


def read_map_standings(path: Path) -> list[MapStanding]:
    """standings-by-map.csv's rows; RunDirError names the line that is not one arena wrote."""
    columns = ("map", *STANDINGS_READ)
    checked = read_rows(path, columns, Standing.from_row)  # every number checked
    return [
        MapStanding(row["map"], s)
        for row, s in zip(read_table(path, columns), checked, strict=True)
    ]
