"""Looking for enemies a team has not located: where they could be, and where to head.

Under `fused`, `lidar` and `camera` an enemy the team has never located is unknown (the
observation's `enemy_known` is False; its cell is only a placeholder). `EnemySearch` keeps, per
match and per enemy, the cells that enemy could be on: at the start its team's spawn zone (the
map file is public; the whole map when it has none), then every step those cells and their
neighbours (an enemy moves at most one cell a step), less the cells one of our robots sees now
(had it been there, we would have seen it). The search target is the possible cell nearest to
our team; a policy plans towards it as if the enemy stood there. A belief that runs empty (the
enemy slipped through a blind spot) starts again from every cell we do not see. Once located,
an enemy stays known under every observability, so its belief is not kept up after that.
"""

from __future__ import annotations

import numpy as np

from arena_cli.base.codes import Team
from arena_cli.engine.policy import Observation
from arena_cli.world.arena import Arena


class EnemySearch:
    def __init__(self, arena: Arena, team: Team | str, n: int) -> None:
        self.arena, self.team = arena, Team(team)
        zone = arena.spec.red_spawn if self.team is Team.BLUE else arena.spec.blue_spawn
        start = np.zeros(arena.n_cells, dtype=bool)
        if len(zone):
            start[arena.ids(zone)] = True
        else:
            start[:] = True
        self.start = start
        self.possible = np.repeat(start[None, None, :], n, axis=0).repeat(2, axis=1)
        self.fresh = np.ones(n, dtype=bool)  # no step seen yet: no move to allow for

    def reset_rows(self, rows: np.ndarray) -> None:
        self.possible[rows] = self.start
        self.fresh[rows] = True

    def targets(self, obs: Observation, rows: np.ndarray) -> np.ndarray:
        """(M, 2) enemy cells to plan against for matches `rows`: the known cells, and for an
        unknown enemy its search target. Call once a step (it advances the beliefs).

        Only the matches with an enemy still unknown are searched: every observability keeps
        a located enemy known (at its last seen or estimated cell), so a match whose enemies
        are both located never needs its beliefs again."""
        enemies = obs.enemy_cells[rows]
        known = obs.enemy_known[rows]
        searching = ~known.all(axis=1)
        if not searching.any():
            self.fresh[rows] = False
            return enemies
        sub, known = rows[searching], known[searching]
        arena = self.arena
        own = obs.own_cells[sub]
        possible = self.possible[sub]
        moved = ~self.fresh[sub]
        if moved.any():  # one step since the last look: anywhere one move away
            possible[moved] = possible[moved][..., arena.move].any(axis=-1)
        seen = arena.vision[own].any(axis=1)  # (M, N): cells our robots see now
        possible &= ~seen[:, None, :]
        empty = ~possible.any(axis=-1)
        if empty.any():
            m, k = np.nonzero(empty)
            possible[m, k] = ~seen[m]
        self.possible[sub] = possible
        self.fresh[rows] = False
        # nearest possible cell to either of our robots, by path
        reach = arena.path[own].min(axis=1).astype(np.float64)  # (M, N)
        cost = np.where(possible, reach[:, None, :], np.inf)  # (M, 2, N)
        first = cost.argmin(axis=-1)
        # two unknown enemies: the second is looked for away from the first (not on one cell)
        both = ~known.any(axis=1)
        if both.any():
            m = np.flatnonzero(both)
            near = arena.attack[first[m, 0]]  # (|m|, N)
            alt = np.where(possible[m, 1] & ~near, reach[m], np.inf)
            ok = np.isfinite(alt).any(axis=1)
            first[m[ok], 1] = alt[ok].argmin(axis=1)
        out = enemies.copy()
        out[searching] = np.where(known, enemies[searching], first)
        return out
