"""Deep Q Learning for arena: the paper's Models 1-3 (training needs torch; features do not)."""

from __future__ import annotations

from enum import StrEnum


class Model(StrEnum):
    """model1: one network shared by both robots, 5 actions; model2: one network for the
    team, 25 joint actions; model3: model1 with the sparse reward."""

    MODEL1 = "model1"
    MODEL2 = "model2"
    MODEL3 = "model3"


class Reward(StrEnum):
    """Per robot and step: the shaped rewards of `arena_cli.learn.dqn.rewards` (with the stag
    hunt payoff), or `win`: +1 on the team's 2 vs 1, -1 on the enemy's, nothing else."""

    R1 = "r1"
    R2 = "r2"
    R2_PRINTED = "r2-printed"
    SPARSE = "sparse"
    WIN = "win"


class Payoff(StrEnum):
    """When the stag hunt payoff is paid: every step robots attack (the paper), or once, at
    the 2 vs 1 that ends the episode."""

    EVERY_STEP = "every-step"
    TERMINAL = "terminal"


MODELS = tuple(m.value for m in Model)
REWARDS = tuple(r.value for r in Reward)
DEFAULT_REWARD = {Model.MODEL1: Reward.R2, Model.MODEL2: Reward.R2, Model.MODEL3: Reward.SPARSE}
# the network's outputs: a robot's 5 actions, or (model 2) the team's 25 joint actions
ACTIONS_PER_MODEL = {Model.MODEL1: 5, Model.MODEL2: 25, Model.MODEL3: 5}
OBS_LAYOUT = (
    "x, y of: this robot (model 2: robot 1), its ally (model 2: robot 2), enemy 1, enemy 2; "
    "x / (W - 1), y / (H - 1)"
)
