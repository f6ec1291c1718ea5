"""The paper's shaped rewards, per robot and step, on the positions after a move: r1, r2,
r2-printed and sparse, each with the stag hunt payoff (its Table I). `win` needs no shaping
and is paid in `arena_cli.learn.episodes.rewards`. Their definitions: Design notes, below.
"""

from __future__ import annotations

import numpy as np

from arena_cli.world.arena import Arena

NONE, HARE, STAG = 0, 1, 2
# PAYOFF[mine, ally's] = my reward
PAYOFF = np.zeros((3, 3), dtype=np.float32)
PAYOFF[STAG, STAG] = 3.0
PAYOFF[STAG, HARE] = 0.0
PAYOFF[HARE, STAG] = 2.0
PAYOFF[HARE, HARE] = 1.0
PAYOFF[HARE, NONE] = 1.0


def targets(arena: Arena, own: np.ndarray, stag: np.ndarray, hare: np.ndarray) -> np.ndarray:
    """(B, 2) NONE / HARE / STAG: what each robot attacks."""
    on_stag = arena.attack[own, stag[:, None]]
    on_hare = arena.attack[own, hare[:, None]]
    return np.where(on_stag, STAG, np.where(on_hare, HARE, NONE))


def stag_hunt(arena: Arena, own: np.ndarray, stag: np.ndarray, hare: np.ndarray) -> np.ndarray:
    """(B, 2) float32 payoffs of Table I."""
    t = targets(arena, own, stag, hare)
    return PAYOFF[t, t[:, ::-1]]  # [b, k] = PAYOFF[robot k's target, its ally's]: one gather


def reward(
    arena: Arena,
    kind: str,
    own: np.ndarray,
    stag: np.ndarray,
    hare: np.ndarray,
    won: np.ndarray | None = None,
) -> np.ndarray:
    """(B, 2) float32 rewards of both robots, for (B, 2) own cells and (B,) stag, hare cells.

    `won` (B,) bool, for the terminal payoff: the rows where this step's 2 vs 1 is the team's
    own; the payoff is paid there only (None: every step, the paper's).
    """
    payoff = stag_hunt(arena, own, stag, hare)
    if won is not None:
        payoff = np.where(np.asarray(won)[:, None], payoff, np.float32(0.0))
    if kind == "sparse":
        return payoff
    d_stag = arena.path[own, stag[:, None]].astype(np.float32)
    r1 = -d_stag / (arena.width + arena.height)
    if kind == "r1":
        return r1 + payoff
    a = np.float32(arena.spec.attack_range)
    d_hare = arena.path[own, hare[:, None]].astype(np.float32)
    if kind == "r2":
        return r1 - np.maximum(0.0, a - d_hare) / a + payoff
    if kind == "r2-printed":
        return r1 - d_hare / a + payoff
    raise ValueError(f"unknown reward {kind!r}")


# Design notes
#
# Distances are shortest-path steps on the grid (walls count), `Arena.path`. The stag and the
# hare come from `arena_cli.world.goals.choose_stag` (the A* planner's own rule), chosen before
# the move, so that an action is judged against the goal it was taken for.
#
# - r1 = -d(robot, stag) / (W + H)
# - r2 = r1 + punishment, punishment = -max(0, A - d(robot, hare)) / A, with A the attack
#   range: zero outside the hare's attack range, growing to -1 on top of it. This is the
#   intent the paper's text gives the term (keep clear of the hare).
# - r2-printed = r1 - d(robot, hare) / A, the formula as the paper prints it; it rewards
#   *approaching* the hare, the opposite of its stated purpose. Kept to reproduce the paper.
# - sparse: nothing but the stag hunt payoff (Model 3).
#
# The stag hunt payoff (the paper's Table I) is added to every reward whenever robots attack
# (payoff "every-step", the paper's) or only on the step whose 2 vs 1 wins the episode (payoff
# "terminal": paid every step, holding a paying position is worth more than finishing the
# hunt): both attack the stag: 3 each; one attacks the stag and its ally the hare: 0 and 2;
# both attack the hare: 1 each. Not in the table, so chosen here: a robot that attacks while
# its ally attacks nothing gets 0 on the stag and 1 on the hare. A robot attacking both enemies
# counts as attacking the stag.
