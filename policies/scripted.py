"""Built-in scripted policies: `random`, `stop`, `scripted:chase` and `scripted:focus`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from arena_cli.base.codes import Action
from arena_cli.base.errors import SpecError
from arena_cli.engine.policy import BasePolicy, Observation
from arena_cli.engine.search import EnemySearch
from arena_cli.world.arena import Arena

_BLOCK = 64  # steps of actions drawn at once per match


class _NoArgument(BasePolicy):
    name = ""

    def __init__(self, arg: str | None = None) -> None:
        if arg:
            raise SpecError(f"policy {self.name} takes no argument, got {arg!r}")
        super().__init__(arg)


class RandomPolicy(_NoArgument):
    """Uniform random actions, drawn from each match's own seeded generator."""

    name, help = "random", "uniform random actions (seeded)"

    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(arena, team, rngs)
        self.rngs = list(rngs)
        self._turn = np.zeros(len(rngs), dtype=np.int64)  # each match's steps so far
        self._block = np.zeros((len(rngs), _BLOCK, 2), dtype=np.int64)

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        for row, rng in zip(rows.tolist(), rngs, strict=True):
            self.rngs[row] = rng
        self._turn[rows] = 0

    def act(self, obs: Observation) -> np.ndarray:
        # Each match draws from its own generator, a block of steps at a time, so its actions
        # depend on its seed alone; only the block in hand is kept, however long the clock runs.
        offset = self._turn % _BLOCK
        for row in np.flatnonzero(offset == 0).tolist():
            self._block[row] = self.rngs[row].integers(0, 5, size=(_BLOCK, 2))
        actions = self._block[np.arange(len(offset)), offset]
        self._turn += 1
        return actions


class StopPolicy(_NoArgument):
    """Never moves: the paper's randomly placed, static enemies."""

    name, help = "stop", "never moves (the paper's static enemies)"

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        pass  # nothing to forget

    def act(self, obs: Observation) -> np.ndarray:
        return np.full((obs.batch, 2), Action.STOP, dtype=np.int64)


def step_towards(arena: Arena, cells: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """The first action (in action order) on a shortest path from each cell to its target."""
    options = arena.move[cells]  # (..., 5) cells reached by each action
    remaining = arena.path[options, targets[..., None]]
    return remaining.argmin(axis=-1)


class ScriptedPolicy(BasePolicy):
    """`scripted:chase`: each robot walks a shortest path to its nearest enemy.
    `scripted:focus`: both robots walk to the enemy nearer to the team (the smaller sum of the
    two robots' path lengths; ties go to enemy 1), with no regard for the other enemy."""

    help = "scripted:chase (each robot to its nearest enemy) or scripted:focus (both to one)"
    MODES = ("chase", "focus")

    def __init__(self, arg: str | None = None) -> None:
        if arg not in self.MODES:
            raise SpecError(
                f"policy scripted needs a mode: scripted:chase or scripted:focus, got {arg!r}"
            )
        super().__init__(arg)

    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(arena, team, rngs)
        self.search = EnemySearch(arena, team, len(rngs))  # enemies not located yet

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        self.search.reset_rows(rows)

    def act(self, obs: Observation) -> np.ndarray:
        path = self.arena.path
        # an enemy not located yet is walked to where the search would look for it
        own, enemy = obs.own_cells, self.search.targets(obs, np.arange(obs.batch))
        d = path[own[:, :, None], enemy[:, None, :]]  # (B, robot, enemy)
        # under combat rules an enemy that is out is a wreck: walk to one that is still in
        d = np.where(obs.enemy_out[:, None, :], d + path.shape[0] * 4, d)
        if self.arg == "chase":
            target = np.take_along_axis(enemy, d.argmin(axis=2), axis=1)
        else:
            chosen = d.sum(axis=1).argmin(axis=1)  # (B,)
            target = np.repeat(enemy[np.arange(len(enemy)), chosen][:, None], 2, axis=1)
        return step_towards(self.arena, own, target)
