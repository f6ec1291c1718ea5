"""Names for the codes that the rules, the files and the policies share (docs/rules.md)."""

from __future__ import annotations

from enum import IntEnum, StrEnum


class Action(IntEnum):
    """A robot's action each step (rules section 3)."""

    STOP = 0
    UP = 1  # y - 1
    DOWN = 2  # y + 1
    LEFT = 3  # x - 1
    RIGHT = 4  # x + 1


N_ACTIONS = len(Action)
N_JOINT = N_ACTIONS * N_ACTIONS  # a team's joint actions, `a1 * 5 + a2`
# the actions as arrays (their moves, the joint-action decoder) are in arena_cli.base.actions:
# numpy stays out of this module, which `arena --help` imports


class _Labelled:
    """A code enum whose `label`, the word the files use, is its name in lower case."""

    name: str

    @property
    def label(self) -> str:
        return self.name.lower()


class Outcome(_Labelled, IntEnum):
    """How a match ended; `label` is the word the files use."""

    BLUE = 0
    RED = 1
    DRAW = 2
    TIMEOUT = 3


OUTCOME_LABELS = tuple(o.label for o in Outcome)


class FirstTwoVsOne(_Labelled, IntEnum):
    """Under combat rules, which team had the match's first 2 vs 1 (both: at the same step)."""

    NONE = 0
    BLUE = 1
    RED = 2
    BOTH = 3


FIRST_2V1_LABELS = tuple(f.label for f in FirstTwoVsOne)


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

    @property
    def members(self) -> tuple[int, int]:
        """This team's robots as indices into ROBOTS: robot 1, then robot 2."""
        first = self.robots.start
        return first, first + 1


TEAMS = (Team.BLUE, Team.RED)
# Robots, in this order everywhere: arrays, traces, plots.
ROBOTS = ("blue1", "blue2", "red1", "red2")
ROBOT_TEAMS = tuple(Team(name.rstrip("12")) for name in ROBOTS)  # each robot's team
# (blue robot, red robot), in the order b1r1 b1r2 b2r1 b2r2: every pair that can attack
ATTACK_PAIRS = tuple((b, r) for b in Team.BLUE.members for r in Team.RED.members)


class Observability(StrEnum):
    """What a team knows of the enemies (rules section 4)."""

    FULL = "full"
    FUSED = "fused"
    LIDAR = "lidar"
    CAMERA = "camera"
