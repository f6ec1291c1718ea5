"""A finished tournament's matches stored in a league: its policies become entrants (one
already there with the same spec and fingerprint is reused), each pairing's pairs on each
map one block. Everything read from the folder is checked first; nothing is stored unless
all of it is good, and a block the league already holds is left as it is."""

from __future__ import annotations

import contextlib
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from arena_cli.base.errors import RunDirError, UsageError
from arena_cli.base.limits import MAX_MATCHES, MAX_STEPS
from arena_cli.base.rules import Rules
from arena_cli.jobs.results import MatchRecord, RecordError, parse_combat_cells
from arena_cli.jobs.settings import TournamentSettings
from arena_cli.jobs.tournament import tournament_columns, tournament_rows
from arena_cli.league.settings import LeagueSettings, fingerprint, free_name
from arena_cli.league.store import LeagueError, Store, StoredMatch

OUTCOMES = ("blue", "red", "draw", "timeout")
MAX_IMPORT_BYTES = 2**30


def import_tournament(store: Store, settings: LeagueSettings, folder: Path) -> tuple[int, int]:
    """(matches stored, pairings on maps left because the league had some of them)."""
    info, t = _read_info(folder)
    where = f"{folder}/tournament.json"
    for name, mine, theirs in (
        ("seed", settings.seed, t.seed),
        ("max_steps", settings.max_steps, t.max_steps),
        ("observability", str(settings.observability), str(t.observability)),
        ("lidar", settings.lidar, t.lidar),
        ("rules", settings.rules, t.rules),
    ):
        if mine != theirs:
            raise LeagueError(
                f"{where}: its {name} is {theirs}, the league's {mine}: only a tournament "
                "played under the league's rules can be imported"
            )
    labels, index = _maps(info, settings, where)
    steps = _max_steps(settings, labels, index)
    rows = _read_matches(folder / "matches.csv", labels, settings, steps)
    new, known = _entrants(store, info, t, where)
    specs = set(t.specs)
    groups: dict[tuple[str, str, int], list[tuple[str, StoredMatch]]] = defaultdict(list)
    seen: set[tuple[str, str, int, int, str]] = set()
    order = {spec: k for k, spec in enumerate(t.specs)}
    for r in rows:
        blue, red = r["blue"], r["red"]
        if blue not in specs or red not in specs or blue == red:
            raise LeagueError(f"{folder}/matches.csv: a match of a policy the tournament lacks")
        a, b = sorted((blue, red), key=order.__getitem__)
        m = index[r["map"]]
        key = (a, b, m, r["pair"], blue)
        if key in seen:
            raise LeagueError(f"{folder}/matches.csv: pair {r['pair']} of {a} vs {b} twice")
        seen.add(key)
        match = StoredMatch(
            0,
            0,
            m,
            r["pair"],
            0,
            r["seed"],
            r["outcome"],
            r["steps"],
            r["blue_success"],
            r["red_success"],
            None,
            health=r.get("health"),
            first_2v1=r.get("first_2v1"),
            first_2v1_step=r.get("first_2v1_step"),
        )
        groups[(a, b, m)].append((blue, match))
    for (a, b, _), played in groups.items():
        pairs = sorted({r.pair for _, r in played})
        if pairs != list(range(len(pairs))) or len(played) != 2 * len(pairs):
            raise LeagueError(
                f"{folder}/matches.csv: {a} vs {b}'s pairs on a map are not 0..N-1 in both colours"
            )
        played.sort(key=lambda x: (x[1].pair, x[0] != a))
    return store.import_blocks(new, known, groups, _finished(info))


def _finished(info: dict[str, Any]) -> float:
    """When the tournament finished (its finished_utc), in seconds since the epoch; the
    import's own time when it does not say."""
    import time
    from datetime import datetime

    text = info.get("finished_utc")
    if isinstance(text, str):
        with contextlib.suppress(ValueError):
            return datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()
    return time.time()


def _read_info(folder: Path) -> tuple[dict[str, Any], TournamentSettings]:
    path = folder / "tournament.json"
    if not path.is_file():
        raise LeagueError(f"{folder}: not a tournament's folder (no tournament.json)")
    try:
        info = json.loads(path.read_bytes()[:MAX_IMPORT_BYTES])
    except (OSError, ValueError, RecursionError) as exc:
        raise LeagueError(f"{path}: not readable JSON ({type(exc).__name__})") from None
    if not isinstance(info, dict):
        raise LeagueError(f"{path}: not a tournament's record")
    if info.get("status") != "complete":
        raise LeagueError(
            f"{path}: the tournament is not complete (status {str(info.get('status'))[:20]}); "
            "finish it with arena tournament --resume first"
        )
    try:
        t = TournamentSettings.from_json(info.get("settings"), str(path))
    except UsageError as exc:
        raise LeagueError(str(exc)) from None
    if info.get("settings_sha256") != t.fingerprint():
        raise LeagueError(
            f"{path}: its settings were edited since the tournament was played (their sha256 "
            "differs); only a tournament's own record can be imported"
        )
    return info, t


def _maps(
    info: dict[str, Any], settings: LeagueSettings, where: str
) -> tuple[list[str], dict[str, int]]:
    """The tournament's map labels, and each one's index among the league's maps."""
    from arena_cli.jobs.runner import map_labels
    from arena_cli.league.tables import MapName

    maps = info.get("maps")
    if not isinstance(maps, list) or not all(
        isinstance(m, dict) and isinstance(m.get("sha256"), str) and isinstance(m.get("name"), str)
        for m in maps
    ):
        raise LeagueError(f"{where}: its maps record is damaged")
    labels = map_labels([MapName(m["name"], m["sha256"]) for m in maps])
    index = {}
    for label, m in zip(labels, maps, strict=True):
        if m["sha256"] not in settings.map_sha256:
            raise LeagueError(
                f"{where}: map {m['name']} is not one of the league's (its layout differs)"
            )
        index[label] = settings.map_sha256.index(m["sha256"])
    return labels, index


def _max_steps(
    settings: LeagueSettings, labels: list[str], index: dict[str, int]
) -> dict[str, int]:
    """Each map's max_steps, by its label, under combat: what a match decided on health
    lasted (read from the league's maps, each checked against its layout); under stag-hunt
    none: there each map's longest match stands in (`results.longest`), as the maps need
    not be at hand to import a tournament."""
    if not settings.rule_set.combat:
        return {}
    if settings.max_steps is not None:
        return dict.fromkeys(labels, settings.max_steps)
    from arena_cli.league.play import league_maps  # each checked against the league's layout

    sources = league_maps(settings)
    return {label: sources[index[label]].spec().max_steps for label in labels}


def _read_matches(
    path: Path, labels: list[str], settings: LeagueSettings, steps: dict[str, int]
) -> list[dict[str, Any]]:
    rules = settings.rule_set  # parsed once, not once a row
    columns = tournament_columns(rules)
    try:
        read, seen = tournament_rows(path, rules)
    except RunDirError as exc:
        raise LeagueError(str(exc)) from None
    if not rules.combat:  # the maps are not read: each one's longest match stands in
        steps = {label: settings.max_steps or n for label, n in seen.items()}
    return [
        _match(row, path, n, labels, settings, steps, rules, columns)
        for n, row in enumerate(read, start=2)
    ]


def _match(
    row: list[str],
    path: Path,
    n: int,
    labels: list[str],
    settings: LeagueSettings,
    steps: dict[str, int],
    rules: Rules,
    columns: tuple[str, ...],
) -> dict[str, Any]:
    bad = LeagueError(f"{path}, line {n}: not a match row a tournament writes")
    if len(row) != len(columns):
        raise bad
    r = dict(zip(columns, row, strict=True))
    try:
        out = {
            "map": r["map"],
            "blue": r["blue"],
            "red": r["red"],
            "pair": int(r["pair"]),
            "seed": int(r["seed"]),
            "outcome": r["outcome"],
            "steps": int(r["steps"]),
            "blue_success": r["blue_success"] == "1",
            "red_success": r["red_success"] == "1",
        }
        if out["map"] not in steps:
            raise bad
        out.update(_checked(r, out, rules, steps[out["map"]]))
    except (ValueError, RecordError):
        raise bad from None
    if (
        out["map"] not in labels
        or out["outcome"] not in OUTCOMES
        or r["blue_success"] not in ("0", "1")
        or r["red_success"] not in ("0", "1")
        or not 0 <= out["pair"] < MAX_MATCHES
        or not 0 <= out["steps"] <= MAX_STEPS
    ):
        raise bad
    if out["seed"] != settings.pair_seed(out["pair"]):
        raise LeagueError(f"{path}, line {n}: its seed is not the league's for pair {out['pair']}")
    return out


def _checked(
    r: dict[str, str], out: dict[str, Any], rules: Rules, max_steps: int
) -> dict[str, Any]:
    """A row checked as a run's record is (RecordError: an outcome its successes or steps do
    not fit, a timeout before max_steps), and under combat its health and first 2 vs 1."""
    cells = parse_combat_cells(r) if rules.combat else {}
    data = {"round": 0, "match": out["pair"], **{k: out[k] for k in ("seed", "outcome")}}
    data |= {"steps": out["steps"], "blue_success": out["blue_success"]}
    data |= {"red_success": out["red_success"], **cells}
    MatchRecord.from_json(data, max_steps, rules=rules)
    return {**cells, "health": tuple(cells["health"])} if rules.combat else {}


def _entrants(
    store: Store, info: dict[str, Any], t: TournamentSettings, where: str
) -> tuple[list[tuple[str, str, str, dict[str, Any]]], dict[str, int]]:
    """Each of the tournament's specs as an entrant: the league's own with the same spec and
    fingerprint (spec -> its id), or a new one to add (name, spec, fingerprint, described)."""
    policies = info.get("policies")
    arena = info.get("arena_version")
    if not isinstance(policies, dict) or not isinstance(arena, str):
        raise LeagueError(f"{where}: its policies record is damaged")
    entrants = store.entrants()
    taken = [e.name for e in entrants]
    new, known = [], {}
    for spec in t.specs:
        described = policies.get(spec)
        if not isinstance(described, dict):
            raise LeagueError(f"{where}: no record of policy {spec[:60]}")
        print_ = fingerprint(described, arena)
        same = next((e for e in entrants if e.spec == spec and e.fingerprint == print_), None)
        if same is not None:
            known[spec] = same.id
            continue
        name = free_name(spec, taken)
        taken.append(name)
        new.append((name, spec, print_, described))
    return new, known
