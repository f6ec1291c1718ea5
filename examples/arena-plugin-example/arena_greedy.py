import numpy as np

from arena_cli.base.errors import SpecError
from arena_cli.engine.policy import BasePolicy


class GreedyPolicy(BasePolicy):
    """both robots step towards enemy 1 (greedy:2 for enemy 2)"""

    help = "both robots step towards one enemy"

    def __init__(self, arg=None):
        super().__init__(arg)
        if arg not in (None, "1", "2"):  # a bad spec is one line before any match
            raise SpecError(f"policy greedy: its argument is the enemy, 1 or 2, got {arg!r}")
        self.enemy = int(arg or 1) - 1

    def act(self, obs):
        enemy = obs.enemy_cells[:, self.enemy]
        options = self.arena.move[obs.own_cells]  # (B, 2, 5) cells each action reaches
        steps = self.arena.path[options, enemy[:, None, None]]  # their distances to the enemy
        return steps.argmin(axis=2).astype(np.int64)
