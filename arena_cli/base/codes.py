"""Names for the codes that the rules, the files and the policies share (docs/rules.md)."""

from __future__ import annotations

from enum import IntEnum, StrEnum

import numpy as np


class Action(IntEnum):
    """A robot's action each step (rules section 3)."""

    STOP = 0
    UP = 1  # y - 1
    DOWN = 2  # y + 1
    LEFT = 3  # x - 1
    RIGHT = 4  # x + 1


# (dx, dy) of each action, indexed by its code
ACTION_DELTAS = np.array([[0, 0], [0, -1], [0, 1], [-1, 0], [1, 0]], dtype=np.int64)
N_ACTIONS = len(Action)
N_JOINT = N_ACTIONS * N_ACTIONS  # a team's joint actions, `a1 * 5 + a2`


def split_joint(joint: np.ndarray) -> np.ndarray:
    """(..., 2) robot actions from joint actions `a1 * 5 + a2` (the one place that decodes
    them: Model 2, the joint Gymnasium actions, SB3 models, the tactics)."""
    a1, a2 = np.divmod(np.asarray(joint, dtype=np.int64), N_ACTIONS)
    return np.stack([a1, a2], axis=-1)


class Outcome(IntEnum):
    """How a match ended; `label` is the word the files use."""

    BLUE = 0
    RED = 1
    DRAW = 2
    TIMEOUT = 3

    @property
    def label(self) -> str:
        return self.name.lower()


OUTCOME_LABELS = tuple(o.label for o in Outcome)


class Team(StrEnum):
    BLUE = "blue"
    RED = "red"

    @property
    def other(self) -> Team:
        return Team.RED if self is Team.BLUE else Team.BLUE

    @property
    def robots(self) -> slice:
        """This team's columns in a (B, 4) array of robots."""
        return slice(0, 2) if self is Team.BLUE else slice(2, 4)


TEAMS = (Team.BLUE, Team.RED)
# Robots, in this order everywhere: arrays, traces, plots.
ROBOTS = ("blue1", "blue2", "red1", "red2")


class Observability(StrEnum):
    """What a team knows of the enemies (rules section 4)."""

    FULL = "full"
    FUSED = "fused"
    LIDAR = "lidar"
    CAMERA = "camera"
