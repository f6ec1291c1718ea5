"""One-step tactics for a team near contact: our 25 joint moves against their 25 replies, resolved
with the engine's own move rule, only where a 2 vs 1 may follow one step.

How moves rank: docs/policies.md#the-variant-a-astar (step 5, Tactics)
"""

from __future__ import annotations

import numpy as np

from arena_cli.base.actions import split_joint
from arena_cli.base.codes import N_ACTIONS, N_JOINT
from arena_cli.engine.lockstep import two_vs_one
from arena_cli.engine.minimax import children, races
from arena_cli.world.arena import Arena

JOINT = N_JOINT
_PAIRS = split_joint(np.arange(JOINT))  # (25, 2): one team's joint actions
_A1, _A2 = _PAIRS[:, 0], _PAIRS[:, 1]


def outcomes(
    arena: Arena, own: np.ndarray, enemies: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(success, loss, kids) after one simultaneous step: `kids` (M, 25 ours, 25 theirs, 4)
    the cells after each of our moves and each reply, ours first (`minimax.children`);
    `success` and `loss` (M, 25, 25) bool, the engine's 2 vs 1 rule on them: ours alone, or
    theirs alone (a 2 vs 1 both ways is a draw, neither)."""
    kids = children(arena, np.concatenate([own, enemies], axis=1))
    mine, theirs = two_vs_one(arena.attack, kids.reshape(-1, 4))
    shape = kids.shape[:3]
    mine, theirs = mine.reshape(shape), theirs.reshape(shape)
    return mine & ~theirs, theirs & ~mine, kids


def best(ranked: dict[str, np.ndarray]) -> np.ndarray:
    """(M, 2) the joint moves that rank first by (M, 25) keys, the first key the most
    important and lower better."""
    order = list(ranked.values())
    # np.lexsort takes the last key as the primary one
    return _PAIRS[np.lexsort(order[::-1], axis=-1)[:, 0]]


def keys(
    arena: Arena,
    own: np.ndarray,
    enemies: np.ndarray,
    plan: np.ndarray,
    goal: np.ndarray,
    replies: np.ndarray | None = None,
    stuck: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The keys our 25 joint moves rank by near contact, (M, 25) each, by name, the first the
    most important and lower better (`best` picks the move), given the plan's (M, 2)
    actions.

    `goal` (M, N): each match's steps from a cell to its stag's goal set, to break ties by
    progress along the plan. `replies` (M, 25) bool: the enemy joint moves to consider
    (default all; a policy may leave out moves of an enemy it believes will stand still).
    `stuck` (M, 2): each robot's action that keeps being blocked, or -1; a joint move that
    repeats one ranks below the others, safety coming first.

    After safety, a move whose worst reply leaves the enemy ahead in the race to the next
    2 vs 1 (`minimax.races`: a robot of ours it could catch sooner than we catch one of
    theirs) ranks below one that does not: a move safe for one step can lose the next.
    A 2 vs 1 both ways is a draw, neither a success nor a loss. Among moves as safe against
    the replies considered, one that fewer of all 25 replies turn into a loss ranks first:
    a team believed to stay may yet move.
    """
    success, loss, kids = outcomes(arena, own, enemies)
    risk = loss.sum(axis=2)  # against every reply, believed or not
    if replies is not None:
        success = success | ~replies[:, None, :]  # for "whatever they do": only these count
        loss = loss & replies[:, None, :]
    m = np.arange(len(own))
    counted = success & (replies[:, None, :] if replies is not None else True)
    plan_index = plan[:, 0] * N_ACTIONS + plan[:, 1]
    targets = arena.move[own[:, None, :], _PAIRS[None, :, :]]  # (M,25,2)
    ours, theirs, _ = races(arena, kids)
    behind = np.minimum(theirs - ours, 0)  # (M, 25, 25): steps they would be ahead
    if replies is not None:
        behind = np.where(replies[:, None, :], behind, 0)
    repeats = np.zeros((len(own), JOINT), dtype=bool)
    if stuck is not None:
        repeats = ((_A1[None, :] == stuck[:, :1]) & (stuck[:, :1] != 0)) | (
            (_A2[None, :] == stuck[:, 1:]) & (stuck[:, 1:] != 0)
        )
    return {
        "uncertain": ~success.all(axis=2),  # a 2 vs 1 whatever they do comes first
        "unsafe": loss.any(axis=2),
        "losses": loss.sum(axis=2),
        "risk": risk,
        "behind": -behind.min(axis=2),
        "repeats": repeats,
        "wins": -counted.sum(axis=2),
        "off_plan": np.arange(JOINT)[None, :] != plan_index[:, None],
        "progress": goal[m[:, None, None], targets].sum(axis=2),
    }
