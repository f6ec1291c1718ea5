"""The tactical goal: which enemy is the stag (to attack with both robots) and which the hare.

One function, shared by the A* planner and the DQN rewards, so search and learning chase the
same goal.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from arena_cli.world.arena import Arena


class StagRule(StrEnum):
    """How a team picks the enemy to attack with both robots (see `choose_stag`)."""

    REACH = "reach"
    ISOLATED = "isolated"
    NEAREST = "nearest"


def stag_scores(
    arena: Arena, own: np.ndarray, enemies: np.ndarray, rule: StagRule | str
) -> np.ndarray:
    """(B, 2) scores of each enemy as the stag: lower is better."""
    rule = StagRule(rule)
    if rule is StagRule.REACH:
        # goal_path[enemy, robot]: steps from the robot to the nearest cell attacking the enemy
        return arena.goal_path[enemies[:, :, None], own[:, None, :]].max(axis=2)
    path = arena.path
    if rule is StagRule.ISOLATED:
        return -path[enemies[:, ::-1, None], own[:, None, :]].min(axis=2)
    return path[enemies[:, :, None], own[:, None, :]].sum(axis=2)


def choose_stag(
    arena: Arena,
    own: np.ndarray,
    enemies: np.ndarray,
    rule: StagRule | str = StagRule.REACH,
    previous: np.ndarray | None = None,
    margin: int = 0,
) -> np.ndarray:
    """Index (0 or 1) of the stag among the enemies, for (B, 2) own and enemy cell ids.

    - reach: the enemy for which the slower of our two robots needs the fewest steps to stand on
      a cell that attacks it;
    - isolated: the enemy whose ally is farther (in steps) from our nearer robot;
    - nearest: the enemy with the smaller sum of our two robots' steps to it.
    Ties go to enemy 1 (index 0). The other enemy is the hare.

    With `previous` (B,) stag indices (-1: none yet), a team keeps its stag unless the other
    enemy scores better by more than `margin`: without it, a robot on a detour around the hare
    makes the stag look worse, the choice flips, and both robots dither between two enemies.
    """
    scores = stag_scores(arena, own, enemies, rule)
    best = scores.argmin(axis=1)
    if previous is None:
        return best
    rows = np.arange(len(best))
    keep = (previous >= 0) & (scores[rows, np.maximum(previous, 0)] <= scores[rows, best] + margin)
    return np.where(keep, previous, best)


def stag_and_hare(enemies: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(stag cells, hare cells), each (B,), for stag indices from `choose_stag`."""
    rows = np.arange(len(enemies))
    return enemies[rows, index], enemies[rows, 1 - index]


def close_in(arena: Arena, own: np.ndarray, stag: np.ndarray) -> np.ndarray:
    """(M, 2) actions: each robot's first step (in action order, stop first) on a shortest
    path into attack range of the stag, for (M, 2) own cells and (M,) stag cells."""
    options = arena.move[own]  # (M, 2, 5)
    return arena.goal_path[stag[:, None, None], options].argmin(axis=2)
