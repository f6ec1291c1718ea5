"""A match to watch, and what each of its frames shows besides positions: every attack between
enemies, every 2 vs 1 (who has it on whom), the caption. The GIF and the HTML player draw the
same picture from these facts, computed once from the arena's attack table.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from arena_cli.base.codes import OUTCOME_LABELS, ROBOT_TEAMS, ROBOTS, TEAMS, Team
from arena_cli.engine.combat import live_attacks
from arena_cli.engine.lockstep import caught
from arena_cli.world.arena import Arena

if TYPE_CHECKING:
    from arena_cli.jobs.runfolder import Found, RunFolder

ROBOT_NAMES = tuple(f"{name[:-1]} {name[-1]}" for name in ROBOTS)  # "blue 1", as captions say
ROBOT_NUMBERS = tuple(int(name[-1]) for name in ROBOTS)  # 1 or 2: the robot's number in its team
# [i, j]: robots i and j are enemies
_ENEMIES = np.array([[a is not b for b in ROBOT_TEAMS] for a in ROBOT_TEAMS])


@dataclass(frozen=True, eq=False)  # eq=False: arrays have no single truth value
class ReplayMatch:
    """One match to watch: its positions and what to call it.

    `positions` is (steps + 1, 4, 2) int (x, y), spawn first, robots blue1, blue2, red1, red2
    (what `BatchResult.positions` and a trace.jsonl line hold). `outcome` is the engine's.
    """

    positions: np.ndarray
    outcome: str
    blue: str  # the blue policy's spec
    red: str
    title: str = ""  # e.g. "icra2019 · round 0 · match 3 · seed 123"
    # combat rules: (steps + 1, 4) health, and the health a robot starts with
    healths: np.ndarray | None = None
    max_health: int | None = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.int64)
        if pos.ndim != 3 or pos.shape[1:] != (len(ROBOTS), 2) or len(pos) == 0:
            raise ValueError(
                f"positions must have shape (steps + 1, 4, 2), got {np.shape(self.positions)}"
            )
        if self.healths is not None:
            hp = np.asarray(self.healths, dtype=np.int64)
            if hp.shape != (len(pos), len(ROBOTS)) or not self.max_health:
                raise ValueError("healths must have shape (steps + 1, 4), with a max_health")
            object.__setattr__(self, "healths", hp)
        if self.outcome not in OUTCOME_LABELS:
            shown = ", ".join(OUTCOME_LABELS)
            raise ValueError(f"outcome must be one of {shown}, got {self.outcome!r}")
        object.__setattr__(self, "positions", pos)

    @property
    def steps(self) -> int:
        return len(self.positions) - 1

    @classmethod
    def from_trace(
        cls, entry: Mapping[str, Any], blue: str, red: str, *, map_name: str = ""
    ) -> ReplayMatch:
        """A match from one parsed trace.jsonl line (round, match, seed, outcome, positions)."""
        parts = [map_name] if map_name else []
        for key in ("round", "match", "seed"):
            if key in entry:
                parts.append(f"{key} {entry[key]}")
        return cls(entry["positions"], entry["outcome"], blue, red, " · ".join(parts))


def load_replay(folder: RunFolder, found: Found, arena: Arena) -> tuple[ReplayMatch, bool]:
    """A run's match to watch: from trace.jsonl, or replayed from its seed (then True)."""
    positions, healths, replayed = folder.load_match(found, arena)
    rec, s = found.record, folder.settings
    title = folder.match_title(rec, found.map)
    full = s.rule_set.health if healths is not None else None
    return ReplayMatch(positions, rec.outcome, s.blue, s.red, title, healths, full), replayed


@dataclass(frozen=True)
class Catch:
    """A 2 vs 1: both robots of `team` attack the enemy robot `target` (index 0-3)."""

    team: str
    target: int

    @property
    def attackers(self) -> tuple[int, int]:
        return Team(self.team).members


@dataclass(frozen=True, eq=False)
class MatchFacts:
    """What each frame shows besides positions, from the arena's attack table."""

    attacks: np.ndarray  # (steps + 1, 4, 4) bool: [t, i, j] robot i attacks enemy robot j
    catches: tuple[tuple[Catch, ...], ...]  # per frame: every 2 vs 1 that holds there

    def attack_pairs(self, step: int) -> list[tuple[int, int]]:
        """(blue robot, red robot) pairs joined by an attack line (either way) at `step`."""
        a = self.attacks[step]
        return [(i, j) for i in Team.BLUE.members for j in Team.RED.members if a[i, j] or a[j, i]]


def match_facts(arena: Arena, match: ReplayMatch) -> MatchFacts:
    """Attacks and 2 vs 1s of every frame; checks that every position is a free cell."""
    pos = match.positions
    xs, ys = pos[..., 0], pos[..., 1]
    inside = (xs >= 0) & (xs < arena.width) & (ys >= 0) & (ys < arena.height)
    free = np.zeros_like(inside)
    free[inside] = ~arena.spec.walls[ys[inside], xs[inside]]
    if not free.all():
        t, robot = (int(v) for v in np.argwhere(~free)[0])
        where = "a wall" if inside[t, robot] else f"outside the {arena.width}x{arena.height} map"
        raise ValueError(
            f"{ROBOT_NAMES[robot]} at step {t} is at {tuple(pos[t, robot].tolist())}, {where} "
            f"of {arena.spec.name}: these positions are not from this map"
        )
    ids = arena.ids(pos)  # (T + 1, 4)
    attacks = arena.attack[ids[:, :, None], ids[:, None, :]] & _ENEMIES
    if match.healths is None:
        on = caught(arena.attack, ids)
    else:  # combat rules: a robot that is out attacks nobody and is attacked by nobody
        attacks = live_attacks(attacks, match.healths)
        on = np.zeros(ids.shape, dtype=bool)
        for robot, team in enumerate(ROBOT_TEAMS):
            first, second = team.other.members
            on[:, robot] = attacks[:, first, robot] & attacks[:, second, robot]
    # a frame's 2 vs 1s in one order: blue's (on red 1, then red 2), then red's
    order = [(team.value, e) for team in TEAMS for e in team.other.members]
    catches: list[tuple[Catch, ...]] = [()] * len(on)
    for t in np.flatnonzero(on.any(axis=1)).tolist():
        catches[t] = tuple(Catch(team, e) for team, e in order if on[t, e])
    return MatchFacts(attacks, tuple(catches))


def outcome_text(match: ReplayMatch, facts: MatchFacts) -> str:
    """The final frame's verdict, e.g. "blue wins: 2 vs 1 on red 2" (combat: "blue wins: red
    is out", "red wins on health, 2,950 to 1,200")."""
    if match.healths is not None:
        return combat_text(match)
    final = facts.catches[-1]

    def on(team: str) -> str:
        caught = [ROBOT_NAMES[c.target] for c in final if c.team == team]
        return f"{team} 2 vs 1 on {' and '.join(caught)}" if caught else f"{team} 2 vs 1"

    if match.outcome == "blue":
        return f"blue wins: {on('blue').removeprefix('blue ')}"
    if match.outcome == "red":
        return f"red wins: {on('red').removeprefix('red ')}"
    if match.outcome == "draw":
        return f"draw: {on('blue')}, {on('red')}"
    return f"timeout: no 2 vs 1 in {match.steps} steps"


def combat_text(match: ReplayMatch) -> str:
    """A combat match's verdict: its (checked) outcome, told with its last health."""
    assert match.healths is not None
    last = match.healths[-1]
    blue, red = int(last[:2].sum()), int(last[2:].sum())
    if match.outcome == "draw":
        return "draw: both teams are out" if blue == 0 else f"draw on health, {blue:,} each"
    winner, loser = ("blue", "red") if match.outcome == "blue" else ("red", "blue")
    if min(blue, red) == 0:
        return f"{winner} wins: {loser} is out"
    return f"{winner} wins on health, {max(blue, red):,} to {min(blue, red):,}"


def caption_lines(match: ReplayMatch, facts: MatchFacts, step: int) -> tuple[str, str, str]:
    """(title, "blue: A  vs  red: B", status) for a frame; the player shows the same text."""
    status = f"step {step} / {match.steps}"
    if step == match.steps:
        status += f" · {outcome_text(match, facts)}"
    return match.title, f"blue: {match.blue}  vs  red: {match.red}", status
