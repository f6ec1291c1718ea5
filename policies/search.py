"""`search`: a team-level game-tree search over joint moves (arena_cli.engine.minimax).
Options: `search:depth=D,nodes=N` (plies searched at most; positions evaluated per match and
step at most, a count, so a result never depends on the machine).

Design (the search, the evaluation, the budget): docs/policies.md#search-a-game-tree-search
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from arena_cli.base.actions import split_joint
from arena_cli.base.errors import SpecError
from arena_cli.engine.minimax import PLY, best_moves, races, widths
from arena_cli.engine.policy import BasePolicy, Observation, parse_options
from arena_cli.engine.search import EnemySearch
from arena_cli.world.arena import Arena
from arena_cli.world.goals import close_in

DEPTH, NODES = 2, 16_000  # the default budget: depth 2, five moves against five replies
MAX_DEPTH, MAX_NODES = 4, 10_000_000
TRUST = 8  # steps neither enemy has moved after which its team is believed to stay
PATIENCE = 64  # steps without the enemy closing in after which it is taken to wait


class SearchPolicy(BasePolicy):
    """a game-tree search: our 25 joint moves against their 25 replies, deepened in budget"""

    help = "game-tree search over joint moves (minimax, alpha-beta, a node budget)"

    def __init__(self, arg: str | None = None) -> None:
        super().__init__(arg)
        opts = parse_options(arg, {"depth": int, "nodes": int}, "search")
        self.depth = opts.get("depth", DEPTH)
        self.nodes = opts.get("nodes", NODES)
        if not 1 <= self.depth <= MAX_DEPTH:
            raise SpecError(f"policy search: depth must be 1 to {MAX_DEPTH}, got {self.depth}")
        if not PLY <= self.nodes <= MAX_NODES:
            raise SpecError(
                f"policy search: nodes must be {PLY} (one ply) to {MAX_NODES:,}, got {self.nodes}"
            )

    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(arena, team, rngs)
        arena.goal_path, arena.path  # noqa: B018 - build the tables once, before the first step
        self.search = EnemySearch(arena, team, len(rngs))  # enemies not located yet
        # the enemies' cells over the last PATIENCE steps, oldest first; -1: not seen yet
        self.past = np.full((len(rngs), PATIENCE + 1, 2), -1, dtype=np.int64)
        self.seen = np.full((len(rngs), 2), -1, dtype=np.int64)  # the enemies' cells last step
        self.still = np.zeros(len(rngs), dtype=np.int64)  # steps neither has moved
        self.moved = np.zeros(len(rngs), dtype=bool)  # either has moved since the start

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        self.search.reset_rows(rows)
        self.past[rows] = -1
        self.still[rows] = 0
        self.moved[rows] = False
        self.seen[rows] = -1

    def describe(self) -> dict[str, Any]:
        return {
            "depth": self.depth,
            "nodes": self.nodes,
            "searched": len(widths(self.nodes, self.depth)),
        }

    def waiting(self, states: np.ndarray, then: np.ndarray) -> np.ndarray:
        """(M,) bool: the enemy is no closer to us than PATIENCE steps ago (its race against
        our robots where they stand now, from its cells then and now: our own moves must
        not make a waiting team look as if it came)."""
        known = (then >= 0).all(axis=1)
        before = np.concatenate([states[:, :2], np.where(known[:, None], then, states[:, 2:])], 1)
        _, now, _ = races(self.arena, states)
        _, earlier, _ = races(self.arena, before)
        return known & (now >= earlier)

    def believed_still(
        self, rows: np.ndarray, enemies: np.ndarray, observed: np.ndarray | None = None
    ) -> np.ndarray:
        """(M,) bool, told the enemies' (M, 2) cells each step: the enemy team is believed
        to stay, neither robot having moved for TRUST steps nor ever since the match began
        (a team that came and then stopped may be lying in wait: trusting it walked our
        robots into its 2 vs 1). `observed` (M,): both enemies are seen this step (default
        all); a guessed or last-seen cell is no evidence that a robot moved or stood still,
        so such a step breaks a still spell and moves nothing."""
        observed = np.ones(len(rows), dtype=bool) if observed is None else observed
        before = self.seen[rows]
        same = (enemies == before).all(axis=1)
        self.moved[rows] |= observed & ~same & (before >= 0).all(axis=1)
        self.still[rows] = np.where(observed & same, self.still[rows] + 1, 0)
        self.seen[rows] = np.where(observed[:, None], enemies, before)
        return (self.still[rows] >= TRUST) & ~self.moved[rows]

    def act(self, obs: Observation) -> np.ndarray:
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if len(rows) == 0:
            return actions
        # an enemy not located yet is searched against where the search would look for it
        states = np.concatenate([obs.own_cells[rows], self.search.targets(obs, rows)], axis=1)
        enemies = states[:, 2:]
        past = np.concatenate([self.past[rows, 1:], enemies[:, None]], axis=1)
        self.past[rows] = past
        waits = self.waiting(states, past[:, 0])
        observed = None  # every enemy cell is a fact under full observability
        if obs.known is not None:
            observed = (obs.enemy_known[rows] & obs.enemy_visible[rows]).all(axis=1)
        trusted = self.believed_still(rows, enemies, observed)
        # under combat rules, once a robot is out no 2 vs 1 is left for the tree to weigh
        # (the engine's 2 vs 1 it searches for would count a wreck): both close in on the
        # enemy still in with the least health
        out = obs.enemy_out[rows].any(axis=1) | obs.own_out[rows].any(axis=1)
        tree = ~out
        moves = best_moves(
            self.arena, states[tree], self.depth, self.nodes, waits[tree], trusted[tree]
        )
        actions[rows[tree]] = split_joint(moves)
        if out.any():
            health = np.where(obs.enemy_out[rows[out]], np.inf, obs.enemy_health[rows[out]])
            stag = enemies[out][np.arange(out.sum()), health.argmin(axis=1)]
            actions[rows[out]] = close_in(self.arena, states[out, :2], stag)
        return actions
