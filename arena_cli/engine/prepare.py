"""Preparing a run: the one path from map names and policy specs to checked inputs.

`arena run` (start and resume), `arena check`, `arena tournament` and `arena duel` all
prepare their maps and policies here, in the main process, so a bad map or spec fails before
anything is written. What workers need travels as `MapSource`s (the map file's bytes) and
specs; each worker rebuilds the arena once (`MapSource.arena`, cached by content hash) and
makes a fresh policy object for every chunk it plays.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from arena_cli.base.errors import ArenaWarning, UsageError
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import match_spawn
from arena_cli.engine.registry import describe_policy, make_policy
from arena_cli.world.arena import Arena, build_arena, cached_arena
from arena_cli.world.lidar_options import Overrides, check_for_map, merged, parse_option
from arena_cli.world.mapfile import (
    MapSpec,
    map_bytes,
    parse_map,
    shipped_maps,
)


@dataclass(frozen=True)
class MapSource:
    """A map file's bytes and where they came from: all a worker needs to rebuild the arena."""

    raw: bytes = field(repr=False)
    source: str  # the path as resolved, for messages
    path: str  # absolute path, so a run resumes from any working directory
    sha256: str
    name: str
    lidar: Overrides = ()  # the map file's lidar settings with `--lidar` laid over them

    def spec(self) -> MapSpec:
        return self.arena().spec

    def arena(self) -> Arena:
        """The arena, built once per process and map content (and lidar settings)."""
        cached = cached_arena(self.sha256, self.lidar)
        if cached is not None:
            return cached
        return build_arena(replace(parse_map(self.raw, self.source), lidar=self.lidar))

    def describe(self) -> dict[str, Any]:
        shipped = next(
            (n for n, p in shipped_maps().items() if str(p.resolve()) == self.path), None
        )
        return {"name": self.name, "source": self.path, "shipped": shipped, "sha256": self.sha256}


def read_map(name_or_path: str, lidar: str = "", spawn: bool = True) -> MapSource:
    """Find, read and validate a map (MapError with one line), and check a spawn exists.

    `lidar`: `--lidar` text, laid over the map file's own lidar settings (UsageError if bad).
    `spawn` False: no spawn check (it builds the arena), for a map read back whose sha256
    the caller compares with one that passed it.
    """
    raw, where, found = map_bytes(name_or_path)
    spec = parse_map(raw, where)
    try:
        overrides = merged(spec.lidar, parse_option(lidar))
        check_for_map(overrides, spec.free_cells, spec.cell_size_m)
    except ValueError as exc:
        raise UsageError(f"{spec.source}: {exc}" if not lidar else str(exc)) from None
    source = MapSource(raw, spec.source, found, spec.sha256, spec.name, overrides)
    # the spec just parsed builds the arena (MapSource.arena() then finds it cached); a map on
    # which no spawn avoids a 2 vs 1 fails here, before any file is written
    if spawn:
        match_spawn(build_arena(replace(spec, lidar=overrides)), match_seed(0, 0, 0))
    return source


def read_map_at(path: str, where: str, lidar: str = "") -> MapSource:
    """A map recorded by absolute path in a run's files (for resume), read to be compared with
    its recorded sha256 (so with no spawn check of its own: the map recorded passed one)."""
    return read_map(path if Path(path).is_file() else where, lidar, spawn=False)


def describe_specs(
    specs: list[str], maps: list[MapSource], timeout: float | None
) -> dict[str, dict[str, Any]]:
    """Make each policy once (a bad spec fails here, with its own line) and describe it.

    A policy that records the map it was trained on (`map_sha256`, as checkpoints do) gets a
    warning when it is played on another map.
    """
    described = {}
    for spec in dict.fromkeys(specs):
        info = describe_policy(spec, make_policy(spec, timeout), timeout)
        trained_on = info.get("map_sha256")
        for m in maps:
            if isinstance(trained_on, str) and trained_on != m.sha256:
                warnings.warn(
                    f"policy {spec} was trained on map {info.get('map_name', '?')}, not on "
                    f"{m.name}: expect it to play worse here",
                    ArenaWarning,
                    stacklevel=2,
                )
        described[spec] = info
    return described
