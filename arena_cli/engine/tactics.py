"""One-step tactics for a team near contact: our 25 joint moves against their 25 replies, resolved
with the engine's own move rule, only where a 2 vs 1 may follow one step.

How moves rank: docs/policies.md#the-variant-a-astar (step 5, Tactics)
"""

from __future__ import annotations

import numpy as np

from arena_cli.base.actions import split_joint
from arena_cli.base.codes import N_ACTIONS, N_JOINT, Team
from arena_cli.engine.lockstep import resolve_moves, two_vs_one
from arena_cli.engine.minimax import children, races
from arena_cli.world.arena import Arena

JOINT = N_JOINT
_PAIRS = split_joint(np.arange(JOINT))  # (25, 2): one team's joint actions
_A1, _A2 = _PAIRS[:, 0], _PAIRS[:, 1]


def near(arena: Arena, own: np.ndarray, enemies: np.ndarray) -> np.ndarray:
    """(M,) bool: a 2 vs 1, ours or theirs, may follow one step."""
    a = arena.attack_in_one[own[:, :, None], enemies[:, None, :]]  # (M, our k, their l)
    ours = (a[:, 0, :] & a[:, 1, :]).any(axis=1)
    theirs = (a[:, :, 0] & a[:, :, 1]).any(axis=1)
    return ours | theirs


def outcomes(
    arena: Arena, own: np.ndarray, enemies: np.ndarray, team: Team
) -> tuple[np.ndarray, np.ndarray]:
    """(success, loss), each (M, 25 ours, 25 theirs) bool, after one simultaneous step.

    Where every pair of opposing robots is 3 or more cells apart (Manhattan), no move of one
    team can conflict with one of the other's: each team's 25 moves are resolved on their own
    and the 625 outcomes are table look-ups. Closer, all 625 pairs are resolved together.
    """
    m = len(own)
    cells = np.concatenate([own, enemies] if team is Team.BLUE else [enemies, own], axis=1)
    xy = arena.cells[cells]  # (M, 4, 2)
    cross = np.abs(xy[:, :2, None, :] - xy[:, None, 2:, :]).sum(axis=3)  # (M, 2, 2)
    apart = cross.min(axis=(1, 2)) >= 3
    success = np.zeros((m, JOINT, JOINT), dtype=bool)
    loss = np.zeros((m, JOINT, JOINT), dtype=bool)
    for rows, solve in ((np.flatnonzero(apart), _apart), (np.flatnonzero(~apart), _together)):
        if len(rows):
            blue, red = solve(arena, cells[rows])  # each (rows, 25 blue, 25 red)
            if team is Team.RED:  # ours first
                blue, red = blue.transpose(0, 2, 1), red.transpose(0, 2, 1)
            mine, theirs = (blue, red) if team is Team.BLUE else (red, blue)
            success[rows], loss[rows] = mine, theirs & ~mine
    return success, loss


def _apart(arena: Arena, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(blue 2v1, red 2v1), (M, 25 blue, 25 red), teams far enough apart not to conflict."""
    m = len(cells)
    still = np.zeros((JOINT, 2), dtype=np.int64)
    rep = np.repeat(cells, JOINT, axis=0)
    blue = resolve_moves(arena.move, rep, np.tile(np.concatenate([_PAIRS, still], 1), (m, 1)))
    red = resolve_moves(arena.move, rep, np.tile(np.concatenate([still, _PAIRS], 1), (m, 1)))
    b = blue[:, :2].reshape(m, JOINT, 1, 2)
    r = red[:, 2:].reshape(m, 1, JOINT, 2)
    att = arena.attack
    # the 2 vs 1 rule of lockstep.two_vs_one, spelled out on the (M, 25, 25) grid of outcomes:
    # building the (M * 625, 4) positions it takes costs this hot path a third more
    # (tests/test_tactics.py holds the two equal). att[b_k, r_j]: blue robot k attacks red j
    a = [[att[b[..., k], r[..., j]] for j in (0, 1)] for k in (0, 1)]
    blue_2v1 = (a[0][0] & a[1][0]) | (a[0][1] & a[1][1])
    red_2v1 = (a[0][0] & a[0][1]) | (a[1][0] & a[1][1])
    return blue_2v1, red_2v1


def _together(arena: Arena, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(blue 2v1, red 2v1), (M, 25 blue, 25 red), every pair resolved with the move rule."""
    m = len(cells)
    grid = np.concatenate(
        [
            np.broadcast_to(_PAIRS[:, None, :], (JOINT, JOINT, 2)),
            np.broadcast_to(_PAIRS[None, :, :], (JOINT, JOINT, 2)),
        ],
        axis=2,
    )
    after = resolve_moves(
        arena.move, np.repeat(cells, JOINT * JOINT, axis=0), np.tile(grid.reshape(-1, 4), (m, 1))
    )
    blue, red = two_vs_one(arena.attack, after)
    return blue.reshape(m, JOINT, JOINT), red.reshape(m, JOINT, JOINT)


def choose(
    arena: Arena,
    own: np.ndarray,
    enemies: np.ndarray,
    team: Team,
    plan: np.ndarray,
    goal: np.ndarray,
    replies: np.ndarray | None = None,
    stuck: np.ndarray | None = None,
) -> np.ndarray:
    """(M, 2) actions for matches near contact, given the plan's (M, 2) actions.

    `goal` (M, N): each match's steps from a cell to its stag's goal set, to break ties by
    progress along the plan. `replies` (M, 25) bool: the enemy joint moves to consider
    (default all; a policy may leave out moves of an enemy it believes will stand still).
    `stuck` (M, 2): each robot's action that keeps being blocked, or -1; a joint move that
    repeats one ranks below the others, safety coming first.

    After safety, a move whose worst reply leaves the enemy ahead in the race to the next
    2 vs 1 (`minimax.races`: a robot of ours it could catch sooner than we catch one of
    theirs) ranks below one that does not: a move safe for one step can lose the next.
    """
    success, loss = outcomes(arena, own, enemies, team)
    if replies is not None:
        success = success | ~replies[:, None, :]  # for "whatever they do": only these count
        loss = loss & replies[:, None, :]
    m = np.arange(len(own))
    certain = success.all(axis=2)  # (M, 25)
    safe = ~loss.any(axis=2)
    counted = success & (replies[:, None, :] if replies is not None else True)
    wins = counted.sum(axis=2)
    losses = loss.sum(axis=2)
    plan_index = plan[:, 0] * N_ACTIONS + plan[:, 1]
    targets = arena.move[own[:, None, :], _PAIRS[None, :, :]]  # (M,25,2)
    progress = goal[m[:, None, None], targets].sum(axis=2)  # lower is better
    not_plan = np.arange(JOINT)[None, :] != plan_index[:, None]
    ours, theirs, _ = races(arena, children(arena, np.concatenate([own, enemies], axis=1)))
    behind = np.minimum(theirs - ours, 0)  # (M, 25, 25): steps they would be ahead
    if replies is not None:
        behind = np.where(replies[:, None, :], behind, 0)
    behind = -behind.min(axis=2)
    repeats = np.zeros((len(own), JOINT), dtype=bool)
    if stuck is not None:
        repeats = ((_A1[None, :] == stuck[:, :1]) & (stuck[:, :1] != 0)) | (
            (_A2[None, :] == stuck[:, 1:]) & (stuck[:, 1:] != 0)
        )
    # lexicographic, the first key the most important (np.lexsort takes the last as primary)
    ranks = (~certain, ~safe, losses, behind, repeats, -wins, not_plan, progress)
    best = np.lexsort(ranks[::-1], axis=-1)[:, 0]
    return _PAIRS[best]
