"""DQN observations: each agent's input from the robots' views (`arena_cli.learn.views`).
Models 1 and 3: one agent per robot, each seeing its own view. Model 2: one agent for the
team, seeing robot 1's positions view (which holds the whole team's 8 numbers) or, for the
other views, both robots' side by side.
"""

from __future__ import annotations

import numpy as np

from arena_cli.learn.dqn import Model
from arena_cli.learn.views import POSITIONS, View, ViewKind, robot_views
from arena_cli.world.arena import Arena


def obs_dim(model: Model | str, view: View = POSITIONS) -> int:
    """The numbers one agent sees."""
    team = Model(model) is Model.MODEL2 and view.kind is not ViewKind.POSITIONS
    return view.robot_size * (2 if team else 1)


def agents(views: np.ndarray, model: Model | str, view: View = POSITIONS) -> np.ndarray:
    """(B, agents, obs_dim) float32 from (B, 2, *robot_shape) robot views."""
    b = len(views)
    if Model(model) is not Model.MODEL2:
        return views.reshape(b, 2, -1)
    if view.kind is ViewKind.POSITIONS:
        return np.ascontiguousarray(views[:, :1])
    return views.reshape(b, 1, -1)


def observe(
    arena: Arena,
    own: np.ndarray,
    enemies: np.ndarray,
    model: str,
    view: View = POSITIONS,
    known: np.ndarray | None = None,
    visible: np.ndarray | None = None,
) -> np.ndarray:
    """(B, agents, obs_dim) float32 for (B, 2) own and (B, 2) known enemy cell ids."""
    return agents(robot_views(view, arena, own, enemies, known, visible), model, view)
