import numpy as np

from arena_cli.engine.policy import BasePolicy


class GreedyPolicy(BasePolicy):
    """both robots step towards enemy 1 (greedy:2 for enemy 2)"""

    help = "both robots step towards one enemy"

    def act(self, obs):
        enemy = obs.enemy_cells[:, int(self.arg or 1) - 1]
        options = self.arena.move[obs.own_cells]  # (B, 2, 5) cells each action reaches
        steps = self.arena.path[options, enemy[:, None, None]]  # their distances to the enemy
        return steps.argmin(axis=2).astype(np.int64)
