"""What a learner observes of a match: one of three views, each robot's computed from what
its team knows (its cells, the enemies' known cells, which are known and which seen).

- `positions`: 8 numbers, the (x, y) of itself, its ally, enemy 1 and enemy 2 scaled to
  [0, 1] by the map's size (the paper's Model 1 view): the same numbers mean other places
  on another map, so it cannot carry over.
- `tactical`: the planner's tactics as features, map-free: for each of its 5 moves, the
  path distance to each enemy after it and whether it brings the robot into each enemy's
  attack range; whether the ally attacks each enemy now; each enemy's known and seen flags.
- `grid:K`: an egocentric K x K window (K odd) of walls, its ally and the enemies, for
  convolutional policies.

Under combat rules `tactical` and `grid` also carry health (`View.health`): the tactical view
4 more numbers, the grid a fourth channel. `positions` keeps its 8 numbers under every rule.

The rules of each, and their layout: docs/rules.md#what-a-learner-observes
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from arena_cli.world.arena import Arena


class ViewKind(StrEnum):
    POSITIONS = "positions"
    TACTICAL = "tactical"
    GRID = "grid"


DEFAULT_GRID = 11  # a window reaching 5 cells each way: past a 2019 arena's attack range
MAX_GRID = 63
HORIZON = 64  # path steps at which a tactical distance reaches 1 (farther reads as far)
MOVES = 5
# per move 2 distances and 2 flags; ally's 2, known 2, seen 2; per move 2 free 2 vs 1 distances
TACTICAL_SIZE = MOVES * 4 + 6 + MOVES * 2
GRID_CHANNELS = 3  # walls (and off the map), the ally, the enemies
HEALTH_SIZE = 4  # this robot's, its ally's, enemy 1's, enemy 2's: a tactical view's last numbers


@dataclass(frozen=True)
class View:
    """A view kind and, for `grid`, its window's side (odd); `health`: it carries health
    (a view for combat rules: `for_rules`)."""

    kind: ViewKind = ViewKind.POSITIONS
    size: int = 0
    health: bool = False

    def for_rules(self, rules: Any) -> View:
        """This view as played under `rules` (Rules): tactical and grid views carry health
        under combat; positions never does."""
        combat = bool(rules.combat) and self.kind is not ViewKind.POSITIONS
        return View(self.kind, self.size, self.health or combat)

    @classmethod
    def parse(cls, text: object) -> View:
        """`positions`, `tactical`, `grid` or `grid:K`, the last three with `+health` after
        them for a view with health (as checkpoints trained under combat record it);
        ValueError with one line otherwise."""
        if isinstance(text, View):
            return text
        body, plus, extra = str(text).partition("+")
        if plus:
            if extra != "health":
                raise ValueError(
                    f"observation {str(text)[:40]!r}: only +health may follow a view's name"
                )
            plain = cls.parse(body)
            if plain.kind is ViewKind.POSITIONS:
                raise ValueError("observation positions carries no health: its 8 numbers stay")
            return View(plain.kind, plain.size, True)
        name, colon, arg = str(text).partition(":")
        kinds = ", ".join(k.value for k in ViewKind)
        try:
            kind = ViewKind(name)
        except ValueError:
            raise ValueError(
                f"observation must be one of {kinds} (or grid:K), got {str(text)[:40]!r}"
            ) from None
        if kind is not ViewKind.GRID:
            if colon:
                raise ValueError(f"observation {kind.value} takes no option, got {text!r}")
            return cls(kind)
        size = DEFAULT_GRID
        if colon:
            good = arg.isascii() and arg.isdigit()
            if not good or int(arg) % 2 == 0 or not 3 <= int(arg) <= MAX_GRID:
                raise ValueError(
                    f"observation grid:K needs an odd K from 3 to {MAX_GRID}, got {arg[:20]!r}"
                )
            size = int(arg)
        return cls(kind, size)

    def __str__(self) -> str:
        name = f"grid:{self.size}" if self.kind is ViewKind.GRID else self.kind.value
        return name + ("+health" if self.health else "")

    @property
    def robot_shape(self) -> tuple[int, ...]:
        """One robot's view."""
        if self.kind is ViewKind.POSITIONS:
            return (8,)
        extra = int(self.health)
        if self.kind is ViewKind.TACTICAL:
            return (TACTICAL_SIZE + HEALTH_SIZE * extra,)
        return (GRID_CHANNELS + extra, self.size, self.size)

    @property
    def robot_size(self) -> int:
        return math.prod(self.robot_shape)

    @property
    def team_shape(self) -> tuple[int, ...]:
        """Both robots' views, robot 1's first: one vector, or a grid's 2 x 3 channels."""
        shape = self.robot_shape
        return (2 * shape[0], *shape[1:])


POSITIONS = View()
MOVE_FEATURES = 6  # a tactical move's own numbers: 2 distances, 2 attack flags, 2 free distances


def move_features(view: View) -> np.ndarray | None:
    """(2 robots, 5 moves, MOVE_FEATURES) indices into a team view of what each move alone
    tells (its distances, attacks and free distances), for actors that score each move with
    one function of its own numbers; None for a view without per-move numbers."""
    if view.kind is not ViewKind.TACTICAL:
        return None
    per_move = np.arange(MOVES)[:, None] * 4 + np.arange(4)
    free = MOVES * 4 + 6 + np.arange(MOVES)[:, None] * 2 + np.arange(2)
    one = np.concatenate([per_move, free], axis=1)  # (5, 6) within a robot's view
    return np.stack([one, one + view.robot_size])


def layout(view: View) -> str:
    """One line on what each number of a robot's view means (stored in checkpoints)."""
    if view.kind is ViewKind.POSITIONS:
        return "x, y of: this robot, its ally, enemy 1, enemy 2; x / (W - 1), y / (H - 1)"
    health = "; then the health of this robot, its ally, enemy 1, enemy 2 / the start's"
    if view.kind is ViewKind.TACTICAL:
        return (
            f"for each move (stop, up, down, left, right): path steps to enemy 1, enemy 2 "
            f"after it / {HORIZON} (1: as far or farther, or never located), it attacks "
            "enemy 1, enemy 2; then the ally attacks enemy 1, enemy 2; enemy 1, 2 located; "
            "enemy 1, 2 seen now; for each move, path steps after it to a free 2 vs 1 on "
            f"enemy 1, enemy 2 (a cell attacking it and not the other, nor a located enemy's "
            f"cell) / {HORIZON}" + (health if view.health else "")
        )
    channels = "walls and off the map, the ally, the located enemies" + (
        ", each robot's health / the start's on its cell" if view.health else ""
    )
    return (
        f"{GRID_CHANNELS + int(view.health)} channels ({channels}) "
        f"of a {view.size} x {view.size} window: row i, column j is the cell "
        f"(x - {view.size // 2} + j, y - {view.size // 2} + i) of a robot at (x, y)"
    )


def robot_views(
    view: View,
    arena: Arena,
    own: np.ndarray,
    enemies: np.ndarray,
    known: np.ndarray | None = None,
    visible: np.ndarray | None = None,
    health: np.ndarray | None = None,
) -> np.ndarray:
    """(B, 2, *view.robot_shape) float32 in [0, 1]: each of our robots' view, robot 1's
    first, for (B, 2) own cells and (B, 2) enemy cells as known. `known` (B, 2): the enemy
    has been located (default: all); `visible` (B, 2): seen now (default: in either robot's
    vision, as `Observation.enemy_visible`). An enemy never located is at no distance and in
    no window: its distances read 1 and its flags 0. `health` (B, 4): our robots' and the
    enemies' health as fractions of the start's (default: all full), for a view with health."""
    own, enemies = np.asarray(own), np.asarray(enemies)
    if known is None:
        known = np.ones(enemies.shape, dtype=bool)
    if view.health:
        plain = robot_views(View(view.kind, view.size), arena, own, enemies, known, visible)
        return _with_health(view, arena, plain, own, enemies, known, health)
    if view.kind is ViewKind.POSITIONS:
        # each robot: itself, its ally, enemy 1, enemy 2
        cells = np.stack(
            [np.concatenate([own, enemies], 1), np.concatenate([own[:, ::-1], enemies], 1)], 1
        )
        return arena.unit_cells[cells].reshape(len(own), 2, 8)
    if view.kind is ViewKind.TACTICAL:
        if visible is None:
            visible = arena.vision[own[:, :, None], enemies[:, None, :]].any(axis=1)
        return _tactical(arena, own, enemies, known, visible)
    return _grid(arena, own, enemies, known, view.size)


def observed_views(view: View, obs: Any, rows: np.ndarray) -> np.ndarray:
    """(len(rows), 2, *robot_shape): `robot_views` of what an Observation tells a team, in
    its `rows` (the seen flags read only where the view uses them; health, for a view with
    it, as fractions of the start's, and all full when the Observation has none)."""
    tactical = view.kind is ViewKind.TACTICAL
    health = None
    if view.health and obs.own_health is not None:
        both = np.concatenate([obs.own_health[rows], obs.enemy_health[rows]], axis=1)
        health = both / float(obs.max_health)
    return robot_views(
        view,
        obs.arena,
        obs.own_cells[rows],
        obs.enemy_cells[rows],
        obs.enemy_known[rows],
        obs.enemy_visible[rows] if tactical else None,
        health,
    )


def _with_health(
    view: View,
    arena: Arena,
    plain: np.ndarray,
    own: np.ndarray,
    enemies: np.ndarray,
    known: np.ndarray,
    health: np.ndarray | None,
) -> np.ndarray:
    """A view with health from the same view without: (B, 4) fractions, ours then theirs."""
    b = len(own)
    h = np.ones((b, 4), dtype=np.float32) if health is None else np.asarray(health, np.float32)
    h = np.clip(h, 0.0, 1.0)
    if view.kind is ViewKind.TACTICAL:
        # each robot: itself, its ally, enemy 1, enemy 2
        mine = np.stack([h[:, [0, 1, 2, 3]], h[:, [1, 0, 2, 3]]], axis=1)
        return np.concatenate([plain, mine], axis=2).astype(np.float32)
    size, r = view.size, view.size // 2
    out = np.zeros((b, 2, GRID_CHANNELS + 1, size, size), dtype=np.float32)
    out[:, :, :GRID_CHANNELS] = plain
    xy = arena.cells[own]
    everyone = [(arena.cells[own[:, k]], np.ones(b, dtype=bool), h[:, k]) for k in range(2)]
    everyone += [(arena.cells[enemies[:, e]], known[:, e], h[:, 2 + e]) for e in range(2)]
    for cell, show, value in everyone:
        where = np.broadcast_to(cell[:, None, :], (b, 2, 2))
        dx = where[..., 0] - xy[..., 0] + r
        dy = where[..., 1] - xy[..., 1] + r
        inside = show[:, None] & (dx >= 0) & (dx < size) & (dy >= 0) & (dy < size)
        batch, robot = np.nonzero(inside)
        out[batch, robot, GRID_CHANNELS, dy[inside], dx[inside]] = value[batch]
    return out


_ATTACKS = 128  # the flag bit of a `_tables` code, beside its steps (at most HORIZON)
_STEPS_OF = (np.arange(256) % _ATTACKS).clip(max=HORIZON).astype(np.float32) / HORIZON
_ATTACK_OF = (np.arange(256) >= _ATTACKS).astype(np.float32)
_TABLES: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}  # by map: views share it
_MAX_TABLES = 64


def _tables(arena: Arena) -> tuple[np.ndarray, np.ndarray]:
    """(N, N, 5) uint8: [c, e, m] = the path steps (capped at HORIZON) from where move m
    leads from c to e, plus _ATTACKS if that cell attacks e: the tactical view's 20 numbers
    in one gather; and (N, N) uint8, the path steps capped at HORIZON (made once an arena)."""
    key = (arena.spec.sha256, repr(arena.spec.lidar))
    tables = _TABLES.get(key)
    if tables is None:
        after = arena.move  # (N, 5)
        steps = np.minimum(arena.path, HORIZON).astype(np.uint8)
        code = steps[after] | (arena.attack[after].astype(np.uint8) * _ATTACKS)  # (N, 5, N)
        tables = (np.ascontiguousarray(code.transpose(0, 2, 1)), steps)
        if len(_TABLES) >= _MAX_TABLES:
            _TABLES.pop(next(iter(_TABLES)))
        _TABLES[key] = tables
    return tables


def _tactical(
    arena: Arena, own: np.ndarray, enemies: np.ndarray, known: np.ndarray, visible: np.ndarray
) -> np.ndarray:
    b = len(own)
    moves, steps = _tables(arena)
    code = moves[own[:, :, None], enemies[:, None, :]]  # (B, 2 robots, 2 e, 5)
    code = np.where(known[:, None, :, None], code, HORIZON)  # never located: far, unattacked
    code = code.transpose(0, 1, 3, 2)  # (B, 2 robots, 5 moves, 2 enemies)
    per_move = np.concatenate([_STEPS_OF[code], _ATTACK_OF[code]], axis=3).reshape(b, 2, MOVES * 4)
    ally = own[:, ::-1]
    ally_attacks = arena.attack[ally[:, :, None], enemies[:, None, :]] & known[:, None, :]
    flags = np.broadcast_to(np.concatenate([known, visible], axis=1)[:, None, :], (b, 2, 4))
    free = _free_steps(arena, steps, own, enemies, known)
    return np.concatenate([per_move, ally_attacks, flags, free], axis=2).astype(np.float32)


def _free_steps(
    arena: Arena, steps: np.ndarray, own: np.ndarray, enemies: np.ndarray, known: np.ndarray
) -> np.ndarray:
    """(B, 2 robots, 10): for each move, the path steps / HORIZON (capped at 1) from where it
    leads to the nearest free cell of enemy 1, of enemy 2: a cell that attacks it and not the
    other enemy, nor a located enemy's own cell (the paper's goal: the stag in range, the hare
    out of it). An enemy never located has no free cell (1); one whose partner was never
    located has every cell that attacks it. No free cell reads 1."""
    b = len(own)
    attack = arena.attack
    stag = attack[enemies]  # (B, 2, N): the cells that attack each enemy
    hare = stag[:, ::-1] & known[:, ::-1, None]
    free = stag & ~hare & known[:, :, None]
    rows = np.arange(b)
    # a located enemy's own cell is not free; one enemy at a time, so that an unknown enemy's
    # placeholder on the same cell cannot write its "free" over the located one's
    for j in range(2):
        free[rows, :, enemies[:, j]] &= ~known[:, j, None]
    # far = 255 where a cell is not free, so one min finds the nearest free cell
    far = np.where(free, np.uint8(0), np.uint8(255))  # (B, 2 enemies, N)
    after = steps[arena.move[own]]  # (B, 2 robots, 5 moves, N)
    out = np.empty((b, 2, MOVES, 2), dtype=np.uint8)
    for e in range(2):
        out[..., e] = (after | far[:, None, None, e, :]).min(axis=3)
    return _STEPS_OF[out].reshape(b, 2, MOVES * 2)  # 255 (none) reads 1


def _grid(
    arena: Arena, own: np.ndarray, enemies: np.ndarray, known: np.ndarray, size: int
) -> np.ndarray:
    b, r = len(own), size // 2
    walls = _padded_walls(arena, r)
    xy = arena.cells[own]  # (B, 2, 2)
    span = np.arange(size)
    # window row i, column j of a robot at (x, y) is the map's (x - r + j, y - r + i)
    rows = xy[:, :, 1, None, None] + span[:, None]
    cols = xy[:, :, 0, None, None] + span[None, :]
    out = np.zeros((b, 2, GRID_CHANNELS, size, size), dtype=np.float32)
    out[:, :, 0] = walls[rows, cols]
    _mark(out, 1, xy, arena.cells[own[:, ::-1]], np.ones((b, 2), dtype=bool), r)
    for e in range(2):
        where = np.broadcast_to(arena.cells[enemies[:, e]][:, None, :], (b, 2, 2))
        _mark(out, 2, xy, where, np.repeat(known[:, e : e + 1], 2, axis=1), r)
    return out


def _mark(
    out: np.ndarray, channel: int, centre: np.ndarray, xy: np.ndarray, show: np.ndarray, r: int
) -> None:
    """Set `channel` where (B, 2, 2) cells `xy` fall inside each robot's window, if `show`."""
    dx = xy[..., 0] - centre[..., 0] + r
    dy = xy[..., 1] - centre[..., 1] + r
    size = out.shape[-1]
    inside = show & (dx >= 0) & (dx < size) & (dy >= 0) & (dy < size)
    batch, robot = np.nonzero(inside)
    out[batch, robot, channel, dy[inside], dx[inside]] = 1.0


def _padded_walls(arena: Arena, r: int) -> np.ndarray:
    """The map's walls with `r` rings of wall around (off the map reads as wall)."""
    return np.pad(arena.spec.walls, r, constant_values=True)
