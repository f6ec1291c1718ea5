"""`astar`: the paper's variant A*. Both robots walk into attack range of one enemy (the stag)
while keeping a safe distance from the other (the hare); replanned every step, with one-step
tactics near contact. Options: `astar:safe=R,stag=reach|isolated|nearest,look=0|1`.

Design (the options, the plan, the tactics, the fast path): docs/policies.md#the-variant-a-astar
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from arena_cli.base.errors import SpecError
from arena_cli.engine.minimax import near
from arena_cli.engine.policy import BasePolicy, Observation, parse_options
from arena_cli.engine.search import EnemySearch
from arena_cli.engine.tactics import best, keys
from arena_cli.world.arena import Arena
from arena_cli.world.goals import StagRule, choose_stag, stag_and_hare

SWITCH_MARGIN = 2  # steps by which another enemy must beat the current stag to take over
# steps an enemy robot must have stood still before it is believed to stay: long enough that
# a team lying in wait does not draw a lone robot of ours into its range
STILL = 32
UNREACHABLE = 1 << 40


def plan(
    arena: Arena,
    start: int,
    stag: int,
    hare: int,
    safe: float,
    blocked: Iterable[int] = (),
) -> list[int]:
    """A* path (cell ids, start first) to the nearest cell attacking `stag`; [start] if none.

    Entering a cell closer than `safe` to `hare` costs a penalty above any path's length, so
    paths are ranked first by danger cells entered, then by length.
    """
    return search(arena, start, stag, hare, safe, blocked)[0]


def search(
    arena: Arena,
    start: int,
    stag: int,
    hare: int,
    safe: float,
    blocked: Iterable[int] = (),
) -> tuple[list[int], int]:
    """`plan`'s path and its cost (steps, plus the penalty for each danger cell entered);
    the cost is UNREACHABLE when no goal cell can be reached."""
    start, stag, hare = int(start), int(stag), int(hare)
    h = arena.goal_path[stag].tolist()  # plain lists: this loop runs cell by cell
    hard = {stag, hare, *(int(b) for b in blocked)} - {start}
    if h[start] == 0:
        return [start], 0
    penalty = arena.n_cells + 1
    step = ((arena.dist[hare] < safe) * penalty + 1).tolist() if safe > 0 else None
    neighbours = arena.neighbours
    best = {start: 0}
    came: dict[int, int] = {}
    heap = [(h[start], h[start], start)]
    while heap:
        f, hc, cell = heapq.heappop(heap)
        g = best[cell]
        if f - hc > g:  # a stale entry
            continue
        if hc == 0:
            path = [cell]
            while path[-1] != start:
                path.append(came[path[-1]])
            return path[::-1], g
        for nxt in neighbours[cell]:
            if nxt in hard:
                continue
            cost = g + (step[nxt] if step is not None else 1)
            if cost < best.get(nxt, 1 << 62):
                best[nxt], came[nxt] = cost, cell
                hn = h[nxt]
                heapq.heappush(heap, (cost + hn, hn, nxt))
    return [start], UNREACHABLE


class AStarPolicy(BasePolicy):
    """the paper's variant A*: both robots to attack range of the stag, clear of the hare"""

    help = "variant A*: both robots into attack range of one enemy, clear of the other"

    def __init__(self, arg: str | None = None) -> None:
        super().__init__(arg)
        opts = parse_options(arg, {"safe": float, "stag": StagRule, "look": int}, "astar")
        self.safe_option = opts.get("safe")
        if self.safe_option is not None and not (0 <= self.safe_option < float("inf")):
            raise SpecError(f"policy astar: safe must be a number >= 0, got {self.safe_option}")
        self.stag_rule = opts.get("stag", StagRule.REACH)
        # the one-step tactics; plain A* (safe=0) plays without them unless asked
        self.look = opts.get("look", 0 if self.safe_option == 0 else 1)
        if self.look not in (0, 1):
            raise SpecError(f"policy astar: look must be 0 or 1, got {self.look}")

    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(arena, team, rngs)
        self.safe = arena.spec.attack_range + 1 if self.safe_option is None else self.safe_option
        arena.goal_path  # noqa: B018 - build the table once, before the first step
        n = len(rngs)
        self.stag = np.full(n, -1, dtype=np.int64)
        self.seen = np.full((n, 2), -1, dtype=np.int64)  # the enemies' cells last step
        self.still = np.zeros((n, 2), dtype=np.int64)  # steps each has stood still
        self.came = np.full((n, 2), -1, dtype=np.int64)  # our robots' cells one step ago
        self.blocked = np.zeros((n, 2), dtype=np.int64)  # steps a move was tried and blocked
        self.heading = np.zeros((n, 2), dtype=np.int64)  # and their actions then
        self.search = EnemySearch(arena, team, n)  # enemies not located yet

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        self.search.reset_rows(rows)
        self.stag[rows] = -1  # a new match: no stag chosen yet
        self.seen[rows] = -1
        self.still[rows] = 0
        self.came[rows], self.heading[rows] = -1, 0
        self.blocked[rows] = 0

    def describe(self) -> dict[str, Any]:
        return {"safe": self.safe_option, "stag": self.stag_rule.value, "look": self.look}

    def act(self, obs: Observation) -> np.ndarray:
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if len(rows) == 0:
            return actions
        # an enemy not located yet is planned against where the search would look for it
        own, enemies = obs.own_cells[rows], self.search.targets(obs, rows)
        index = self.choose_stag(own, enemies, self.stag[rows])
        # under combat rules an enemy that is out is a wreck: the other is the stag, and a
        # wreck, which attacks nobody, is no hare to keep clear of
        out = obs.enemy_out[rows]
        index = np.where(out[:, 0], 1, np.where(out[:, 1], 0, index))
        self.stag[rows] = index
        stag, hare = stag_and_hare(enemies, index)
        safe = np.where(out.any(axis=1), 0.0, self.safe)  # (M,)
        # A robot already in range holds its cell, so its ally must plan around it.
        holds = self.arena.goal_path[stag[:, None], own] == 0  # (M, 2)
        came, heading = self.came[rows], self.heading[rows]
        first = self.next_cells(
            own[:, 0],
            stag,
            hare,
            enemies,
            np.where(holds[:, 1], own[:, 1], -1),
            came[:, 0],
            heading[:, 0],
            safe,
        )
        second = self.next_cells(
            own[:, 1], stag, hare, enemies, first, came[:, 1], heading[:, 1], safe
        )
        # A robot holding its goal cell makes room when its ally cannot move towards its own
        # (a dead-end corridor): without this, both wait for ever.
        if holds.any():
            for holder, ally, nxt, ally_next in ((1, 0, second, first), (0, 1, first, second)):
                stuck = ~holds[:, ally] & (ally_next == own[:, ally])
                rows_ = np.flatnonzero(holds[:, holder] & stuck)
                if len(rows_):
                    r = rows_
                    nxt[r] = self.make_room(
                        own[r, holder], own[r, ally], stag[r], hare[r], enemies[r], safe[r]
                    )
        plan = np.stack([self.action_to(own[:, 0], first), self.action_to(own[:, 1], second)], 1)
        if self.look:
            # with an enemy out, none can make a 2 vs 1 on us: no reply to look out for
            two = ~out.any(axis=1)
            plan[two] = self.tactics(rows[two], own[two], enemies[two], stag[two], plan[two])
        actions[rows] = plan
        self.came[rows], self.heading[rows] = own, plan
        return actions

    def choose_stag(self, own: np.ndarray, enemies: np.ndarray, previous: np.ndarray) -> np.ndarray:
        """The stag by the rule (goals.choose_stag); a switch away from the current stag only
        if the other enemy is cheaper by SWITCH_MARGIN in the planner's own costs.

        Straight reach makes the current stag look worse while a robot walks round the hare's
        zone, and its choice would flip back and forth; the danger-aware cost of the plan falls
        by one with every step along it, so it does not.
        """
        index = choose_stag(self.arena, own, enemies, self.stag_rule, previous, SWITCH_MARGIN)
        if self.safe <= 0:
            return index  # plain A*: no zone, no detour, straight reach is the plan's cost
        for row in np.flatnonzero((previous >= 0) & (index != previous)):
            now = self.team_cost(own[row], enemies[row], int(previous[row]))
            other = self.team_cost(own[row], enemies[row], int(index[row]))
            if other + SWITCH_MARGIN >= now:
                index[row] = previous[row]
        return index

    def team_cost(self, own: np.ndarray, enemies: np.ndarray, stag_index: int) -> int:
        """The slower robot's planned cost to the goal set of enemy `stag_index`."""
        stag, hare = int(enemies[stag_index]), int(enemies[1 - stag_index])
        return max(search(self.arena, int(c), stag, hare, self.safe)[1] for c in own)

    def tactics(
        self,
        rows: np.ndarray,
        own: np.ndarray,
        enemies: np.ndarray,
        stag: np.ndarray,
        plan: np.ndarray,
    ) -> np.ndarray:
        """The plan, overruled near contact by the one-step lookahead (arena_cli.engine.tactics).

        An enemy robot that stood still for STILL steps is believed to stay (only its stop is
        a reply to fear), so caution does not freeze us in front of a passive team; but not
        one next to the cell a move of ours keeps being blocked on: it may be standing still
        only because it wants that cell too. A move of ours blocked two steps running is tried
        last (two robots that want one cell would otherwise both wait for ever).
        """
        moved = enemies != self.seen[rows]
        self.still[rows] = np.where(moved, 0, self.still[rows] + 1)
        self.seen[rows] = enemies
        tried = (self.heading[rows] != 0) & (own == self.came[rows])
        self.blocked[rows] = np.where(tried, self.blocked[rows] + 1, 0)
        close = np.flatnonzero(near(self.arena, own, enemies))
        if not len(close):
            return plan
        xy = self.arena.cells
        stuck = np.where(self.blocked[rows[close]] >= 2, self.heading[rows[close]], 0)  # (C, 2)
        wanted = xy[self.arena.move[own[close], stuck]]  # (C, 2, 2): the cells blocked on
        gap = np.abs(wanted[:, :, None, :] - xy[enemies[close]][:, None, :, :]).sum(3)
        blocker = ((gap <= 1) & (stuck != 0)[:, :, None]).any(axis=1)  # (C, 2 enemies)
        still = (self.still[rows[close]] >= STILL) & ~blocker
        theirs = np.stack(np.divmod(np.arange(25), 5), axis=1)  # (25, 2) enemy joint actions
        replies = ~((still[:, None, :]) & (theirs[None, :, :] != 0)).any(axis=2)
        ranked = keys(
            self.arena,
            own[close],
            enemies[close],
            plan[close],
            self.arena.goal_path[stag[close]],
            replies,
            np.where(stuck != 0, stuck, -1),
        )
        chosen = best(ranked)
        plan = plan.copy()
        plan[close] = chosen
        return plan

    def make_room(
        self,
        holder: np.ndarray,
        ally: np.ndarray,
        stag: np.ndarray,
        hare: np.ndarray,
        enemies: np.ndarray,
        safe: np.ndarray,
    ) -> np.ndarray:
        """A neighbouring goal cell for the holder, away from its ally (or its own cell);
        `safe` (M,): each row's safe distance from the hare."""
        arena = self.arena
        options = arena.move[holder]  # (M, 5); option 0 is the holder's own cell
        ok = (arena.goal_path[stag[:, None], options] == 0) & (options != ally[:, None])
        ok &= (options != enemies[:, :1]) & (options != enemies[:, 1:])
        danger = arena.dist[hare[:, None], options] < safe[:, None]
        # prefer safe cells, then cells farther from the ally; staying is the last resort
        score = np.where(
            ok,
            2 * arena.n_cells * danger - arena.path[ally[:, None], options],
            np.iinfo(np.int32).max,
        )
        score[:, 0] = np.where(ok[:, 0], np.iinfo(np.int32).max - 1, score[:, 0])
        return options[np.arange(len(holder)), score.argmin(axis=1)]

    def action_to(self, start: np.ndarray, nxt: np.ndarray) -> np.ndarray:
        hits = self.arena.move[start] == nxt[:, None]  # stop comes first when nxt == start
        return hits.argmax(axis=1)

    def next_cells(
        self,
        start: np.ndarray,
        stag: np.ndarray,
        hare: np.ndarray,
        enemies: np.ndarray,
        ally_next: np.ndarray,
        came_from: np.ndarray,
        heading: np.ndarray,
        safe: np.ndarray,
    ) -> np.ndarray:
        """Each robot's next cell on its plan, for (M,) starts; batched where it can be.

        `ally_next` (M,): a cell this robot must not plan into, or -1; `came_from` and
        `heading` (M,): the robot's cell and action one step ago (-1 and 0 at first); `safe`
        (M,): each row's safe distance from the hare.
        """
        arena = self.arena
        goal = arena.goal_path[stag]  # (M, N) steps to the goal set
        m = np.arange(len(start))
        here = goal[m, start]
        forbid = np.zeros_like(goal, dtype=bool)
        if self.safe > 0:
            forbid |= arena.dist[hare] < safe[:, None]
        forbid[m, enemies[:, 0]] = forbid[m, enemies[:, 1]] = True
        has_ally = ally_next >= 0
        forbid[m[has_ally], ally_next[has_ally]] = True
        forbid[m, start] = False  # leaving a danger cell costs nothing
        on_shortest = arena.path[start] + goal == here[:, None]
        clear = ~(forbid & on_shortest).any(axis=1)
        # clear: any shortest step is a plan. Of the actions that descend, never the one back
        # into the cell just left if another descends too (a moving goal would turn the robot
        # round every step: a two-cell oscillation), then the one that keeps the heading
        options = arena.move[start, 1:]
        descend = goal[m[:, None], options] < here[:, None]
        rank = (~descend) * 4 + (options == came_from[:, None]) * 2
        rank += np.arange(1, 5)[None, :] != heading[:, None]
        nxt = np.where(here == 0, start, options[m, rank.argmin(axis=1)])
        for i in np.flatnonzero(~clear & (here > 0)):
            blocked = (int(ally_next[i]),) if ally_next[i] >= 0 else ()
            path = plan(arena, int(start[i]), int(stag[i]), int(hare[i]), float(safe[i]), blocked)
            nxt[i] = path[1] if len(path) > 1 else start[i]
        return nxt
