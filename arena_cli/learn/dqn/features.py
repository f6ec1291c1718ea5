"""DQN observations: 8 numbers, cells scaled to [0, 1] by the arena's size."""

from __future__ import annotations

import numpy as np

from arena_cli.world.arena import Arena


def observe(arena: Arena, own: np.ndarray, enemies: np.ndarray, model: str) -> np.ndarray:
    """(B, agents, 8) float32 for (B, 2) own and (B, 2) known enemy cell ids.

    Models 1 and 3: one agent per robot, each seeing (itself, its ally, enemy 1, enemy 2).
    Model 2: one agent for the team, seeing (robot 1, robot 2, enemy 1, enemy 2).
    """
    xy = arena.unit_cells
    first = np.concatenate([own, enemies], axis=1)  # (B, 4): robot 1's view
    if model == "model2":
        return xy[first].reshape(len(own), 1, 8)
    second = np.concatenate([own[:, ::-1], enemies], axis=1)
    return xy[np.stack([first, second], axis=1)].reshape(len(own), 2, 8)
