"""Actions as arrays: each action's move, and the decoder of a team's joint actions."""

from __future__ import annotations

import numpy as np

from arena_cli.base.codes import N_ACTIONS

# (dx, dy) of each action, indexed by its code (arena_cli.base.codes.Action)
ACTION_DELTAS = np.array([[0, 0], [0, -1], [0, 1], [-1, 0], [1, 0]], dtype=np.int64)


def split_joint(joint: np.ndarray) -> np.ndarray:
    """(..., 2) robot actions from joint actions `a1 * 5 + a2` (the one place that decodes
    them: Model 2, the joint Gymnasium actions, SB3 models, the tactics)."""
    a1, a2 = np.divmod(np.asarray(joint, dtype=np.int64), N_ACTIONS)
    return np.stack([a1, a2], axis=-1)
