"""A team-level game-tree search over joint moves: the engine of the `search` policy.

A node is four cells, our robots first. Each ply is our 25 joint moves against the enemy's 25
replies, resolved with the engine's own move rule (lockstep.resolve_moves) and judged with its
own 2 vs 1 rule (lockstep.two_vs_one). The enemy is taken to answer our move at its worst for
us (minimax: a simultaneous move searched as if they saw ours, so a move that is safe is safe
against every reply). Below the horizon a position is judged by `evaluate`: how many steps each
team needs to bring both its robots into attack range of one enemy if nobody else moved, a
figure read from the map's own tables, and how far apart our two robots stand (a robot its
ally cannot cover is where the enemy's 2 vs 1 comes from).

The search is iterative deepening within a budget of evaluated positions (`nodes`, per match
and step: a count, never a clock, so a result does not depend on the machine): depth 1 is
searched in full; each deeper iteration searches the best `width` of our moves (ordered by the
iteration before) against the enemy's `width` most dangerous replies, with alpha-beta cut-offs:
a move is left as soon as one reply shows it no better than the best move found. Past depth 1,
the move played is one that no reply leaves without a safe move next step, where one exists
(`_out_of_traps`: the narrow iterations see few replies). All matches of a batch are searched
together, as numpy arrays.

The rules searched, and why: docs/policies.md#search-a-game-tree-search
"""

from __future__ import annotations

import numpy as np

from arena_cli.base.actions import split_joint
from arena_cli.base.codes import N_JOINT
from arena_cli.engine.lockstep import resolve_moves, two_vs_one
from arena_cli.world.arena import UNREACHABLE, Arena, steps_to_sets

JOINT = N_JOINT
PLY = JOINT * JOINT  # positions one ply reaches: 625
WIN = 1 << 24  # a won position; a lost one is -WIN
STEP = 1 << 10  # one step of the race in `evaluate`, above any tie-break
# a draw: below an even race with our robots together (a team that comes may yet walk into
# our 2 vs 1), above a race one step behind; with our robots 4 or more steps apart an even
# race counts below a draw (APART): spread out, a draw is the safer end
DRAW = -STEP // 2
# a step our robots stand apart beyond TOGETHER (path steps): a robot the other cannot cover
# is where the enemy's 2 vs 1 comes from (on the training suite the team that lost to astar
# had its robots a median 10 steps apart one step before the end, the winner 1, a draw's
# teams 2: scripts/loss_shapes.py). Every value short of a won or lost position stays within
# WIN, on the largest map the limits allow too.
APART = STEP // 4
TOGETHER = 2
_PAIRS = split_joint(np.arange(JOINT))  # (25, 2) one team's joint moves
_STILL = np.zeros((JOINT, 2), dtype=np.int64)
_OURS_MOVE = np.concatenate([_PAIRS, _STILL], axis=1)  # (25, 4): we move, they stand
_THEIRS_MOVE = np.concatenate([_STILL, _PAIRS], axis=1)
_GRID = np.concatenate(
    [
        np.broadcast_to(_PAIRS[:, None, :], (JOINT, JOINT, 2)),
        np.broadcast_to(_PAIRS[None, :, :], (JOINT, JOINT, 2)),
    ],
    axis=2,
).reshape(PLY, 4)  # row a * 25 + b: our move a, their reply b
_AGAINST = _GRID.reshape(JOINT, JOINT, 4)  # [a]: our move a against each of their replies


def children(arena: Arena, states: np.ndarray) -> np.ndarray:
    """(K, 25, 25, 4): the cells after each of our moves and each reply, for (K, 4) states.

    Where every pair of opposing robots is 3 or more cells apart (Manhattan), no move of one
    team can meet one of the other's, so each team's 25 moves are resolved alone and combined;
    closer, all 625 are resolved with the move rule.
    """
    k = len(states)
    out = np.empty((k, JOINT, JOINT, 4), dtype=np.int64)
    xy = arena.cells[states]
    gap = np.abs(xy[:, :2, None, :] - xy[:, None, 2:, :]).sum(axis=3).min(axis=(1, 2))
    far = np.flatnonzero(gap >= 3)
    close = np.flatnonzero(gap < 3)
    if len(far):
        rep = np.repeat(states[far], JOINT, axis=0)
        n = len(far)
        ours = resolve_moves(arena.move, rep, np.tile(_OURS_MOVE, (n, 1)))[:, :2]
        theirs = resolve_moves(arena.move, rep, np.tile(_THEIRS_MOVE, (n, 1)))[:, 2:]
        out[far, :, :, :2] = ours.reshape(n, JOINT, 1, 2)
        out[far, :, :, 2:] = theirs.reshape(n, 1, JOINT, 2)
    if len(close):
        n = len(close)
        after = resolve_moves(
            arena.move, np.repeat(states[close], PLY, axis=0), np.tile(_GRID, (n, 1))
        )
        out[close] = after.reshape(n, JOINT, JOINT, 4)
    return out


def near(arena: Arena, own: np.ndarray, enemies: np.ndarray) -> np.ndarray:
    """(M,) bool: a 2 vs 1, ours or theirs, may follow one step."""
    a = arena.attack_in_one[own[:, :, None], enemies[:, None, :]]  # (M, our k, their l)
    ours = (a[:, 0, :] & a[:, 1, :]).any(axis=1)
    theirs = (a[:, :, 0] & a[:, :, 1]).any(axis=1)
    return ours | theirs


def trapped(arena: Arena, states: np.ndarray) -> np.ndarray:
    """(K,) bool for (K, 4) positions, ours first: every move of ours has a reply after which
    the enemy has its 2 vs 1 and we not ours. Our moves are tried one at a time against all
    25 replies, each position leaving at its first move that no reply punishes (most leave
    at once: a 625-position ply for each would cost the search most of its time)."""
    out = near(arena, states[:, :2], states[:, 2:])  # elsewhere nothing can happen in a step
    todo = np.flatnonzero(out)
    for move in range(JOINT):
        if not len(todo):
            break
        n = len(todo)
        after = resolve_moves(
            arena.move, np.repeat(states[todo], JOINT, axis=0), np.tile(_AGAINST[move], (n, 1))
        )
        ours, theirs = two_vs_one(arena.attack, after)
        lost = (theirs & ~ours).reshape(n, JOINT).any(axis=1)
        out[todo[~lost]] = False
        todo = todo[lost]
    return out


def races(arena: Arena, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For positions (..., 4), our robots first: (ours, theirs, progress).

    `ours`: the steps our slower robot needs to attack the enemy we reach sooner, if nobody
    else moved (map distances to its attack set, `Arena.goal_path`); `theirs`: the same for
    the enemy team against one of ours; `progress`: the steps both our robots need to that
    enemy.
    """
    goal = arena.goal_path
    o1, o2, e1, e2 = cells[..., 0], cells[..., 1], cells[..., 2], cells[..., 3]
    d11, d21, d12, d22 = goal[e1, o1], goal[e1, o2], goal[e2, o1], goal[e2, o2]
    ours_1, ours_2 = np.maximum(d11, d21), np.maximum(d12, d22)
    theirs = np.minimum(
        np.maximum(goal[o1, e1], goal[o1, e2]), np.maximum(goal[o2, e1], goal[o2, e2])
    )
    first = ours_1 <= ours_2
    ours = np.where(first, ours_1, ours_2).astype(np.int64)
    progress = np.where(first, d11 + d21, d12 + d22).astype(np.int64)
    return ours, theirs.astype(np.int64), progress


def free_fields(arena: Arena, states: np.ndarray) -> np.ndarray:
    """(K, 2, N) steps from every cell to a 2 vs 1 on enemy 1 (2) that the other enemy cannot
    answer, for (K, 4) positions: cells that attack it and that the other does not attack,
    neither enemy's own cell. Where there is no such cell, every cell that attacks it (a
    2 vs 1 from there is at worst a draw)."""
    k, n = len(states), arena.n_cells
    enemies = states[:, 2:]
    attack = arena.attack
    goal = attack[enemies] & ~attack[enemies[:, ::-1]]  # (K, 2, N)
    empty = ~goal.any(axis=2)
    goal[empty] = attack[enemies][empty]
    goal[np.arange(k)[:, None], :, enemies] = False
    steps = steps_to_sets(arena.move, goal.reshape(2 * k, n).T).T.reshape(k, 2, n)
    return np.minimum(steps, UNREACHABLE).astype(np.int64)


def apart(arena: Arena, cells: np.ndarray) -> np.ndarray:
    """(...) for positions (..., 4): the path steps between our two robots beyond TOGETHER."""
    gap = arena.path[cells[..., 0], cells[..., 1]].astype(np.int64)
    return np.maximum(gap - TOGETHER, 0)


def evaluate(arena: Arena, cells: np.ndarray, waits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Our value of positions (K, ..., 4), our robots first, and whether a 2 vs 1 ends the
    match there: then WIN, -WIN or DRAW; otherwise `STEP * (theirs - ours) - progress`
    (`races`), or only `-progress` in the rows where `waits` (K,): against a team that does
    not come, a lead in the race is worth nothing; either way less `APART` for every step
    our robots stand apart beyond TOGETHER (`apart`)."""
    won, lost = two_vs_one(arena.attack, cells.reshape(-1, 4))
    won, lost = won.reshape(cells.shape[:-1]), lost.reshape(cells.shape[:-1])
    ours, theirs, progress = races(arena, cells)
    race = np.where(waits.reshape((-1,) + (1,) * (cells.ndim - 2)), 0, theirs - ours)
    value = STEP * race - progress - APART * apart(arena, cells)
    value = np.where(won, np.where(lost, DRAW, WIN), np.where(lost, -WIN, value))
    return value, won | lost


class _Ply:
    """One ply from K positions: `kids` (K, 25, 25, 4) the positions each move and reply
    lead to, `values` and `over` (K, 25, 25) their values and whether the match ends there,
    `worst` (K, 25) each move's value against its worst reply."""

    def __init__(self, arena: Arena, states: np.ndarray, waits: np.ndarray) -> None:
        self.kids = children(arena, states)
        self.values, self.over = evaluate(arena, self.kids, waits)
        self.worst = self.values.min(axis=2)

    def order(self) -> np.ndarray:
        """(K, 25) our moves, best first: by the worst reply, then the average reply (among
        equally safe moves, the one better against the average reply), then move order."""
        return np.lexsort((-self.values.mean(axis=2), -self.worst), axis=-1)

    def take(self, rows: np.ndarray) -> _Ply:
        sub = object.__new__(_Ply)
        sub.kids, sub.values, sub.over = self.kids[rows], self.values[rows], self.over[rows]
        sub.worst = self.worst[rows]
        return sub


def widths(nodes: int, depth: int) -> list[int]:
    """How many of our moves (and of the replies to each) each iteration searches: the
    deepest iterations the budget affords, width w at depth d costing 625 * w^(2(d-1))."""
    out = [JOINT]  # depth 1: every move, every reply
    for d in range(2, depth + 1):
        w = int((nodes / PLY) ** (1 / (2 * (d - 1))) + 1e-9)
        if w < 2:
            break
        out.append(min(w, JOINT))
    return out


def best_moves(
    arena: Arena,
    states: np.ndarray,
    depth: int,
    nodes: int,
    waits: np.ndarray,
    still: np.ndarray,
) -> np.ndarray:
    """(K,) our best joint move (a1 * 5 + a2) for (K, 4) states, our robots first.

    `waits` (K,): the enemy has not closed in for a while; there it is taken to stay, and
    we walk to a 2 vs 1 it cannot answer, by moves no reply can punish, or by any move where
    `still` (K,): it is believed to stay (the rules of _against_waiting). Past depth 1, a safe
    move into a trap gives way to a safe one that is not (`_out_of_traps`).
    """
    ply = _Ply(arena, states, waits)
    order = ply.order()
    if waits.any():
        w = np.flatnonzero(waits)
        order[w] = _against_waiting(arena, states[w], ply.take(w), still[w])
    plan = widths(nodes, depth)
    if len(plan) > 1:
        # a deeper search changes nothing where no 2 vs 1 can come within its horizon
        # (both teams closing in, each step can shorten a race by two)
        close = np.flatnonzero((contact_in(arena, states) <= 2 * len(plan)) & ~waits)
        if len(close):
            sub = ply.take(close)
            for d, w in enumerate(plan[1:], start=2):
                _, order[close] = _deepen(arena, sub, order[close], d, w, waits[close])
    if len(plan) > 1:
        # not where the enemy is believed to stay: there any move will do (_against_waiting)
        return _out_of_traps(arena, ply, order, ~(waits & still))
    return order[:, 0]


def _out_of_traps(arena: Arena, ply: _Ply, order: np.ndarray, check: np.ndarray) -> np.ndarray:
    """(K,) where `check` (K,) and our first move in `order` is safe for one step: the first
    safe move after which no reply leaves us `trapped`, else the safe one after which the
    fewest replies do (safe moves come first in `order` there); elsewhere the first move.
    A move safe for one step can lose the next, and the narrow deeper iterations see only a
    few replies; this looks at all of them, in order, so most positions check one move."""
    k = len(order)
    rows = np.arange(k)
    best = order[:, 0].copy()
    todo = np.flatnonzero(
        check & (ply.worst[rows, best] > -WIN) & ~ply.over[rows, best].all(axis=1)
    )
    fewest = np.full(k, JOINT + 1)
    for i in range(JOINT):
        if not len(todo):
            break
        move = order[todo, i]
        inside = ply.worst[todo, move] > -WIN
        todo, move = todo[inside], move[inside]
        if not len(todo):
            break
        live = ~ply.over[todo, move]  # (T, 25): replies after which the match goes on
        states = ply.kids[todo, move].reshape(-1, 4)
        count = (trapped(arena, states).reshape(-1, JOINT) & live).sum(axis=1)
        better = count < fewest[todo]
        best[todo[better]], fewest[todo[better]] = move[better], count[better]
        todo = todo[count > 0]
    return best


def _against_waiting(
    arena: Arena, states: np.ndarray, ply: _Ply, trusted: np.ndarray
) -> np.ndarray:
    """(K, 25) our moves, best first, against a team that waits: taken to stay (its reply
    0), towards a 2 vs 1 its other robot cannot answer (`free_fields`), by moves no reply
    turns into a loss, or by any move where `trusted` (K,)."""
    k = len(states)
    steps = free_fields(arena, states)  # (K, 2 enemies, N)
    ours = ply.kids[:, :, 0, :2]  # (K, 25, 2) our cells after each move, they staying
    rows, enemy = np.arange(k)[:, None, None, None], np.arange(2)[None, None, :, None]
    to = steps[rows, enemy, ours[:, :, None, :]]  # (K, 25, 2 enemies, 2 robots)
    slower = to.max(axis=3)
    best = slower.argmin(axis=2)[..., None]
    pick = np.take_along_axis(slower, best, axis=2)[..., 0]
    both = np.take_along_axis(to.sum(axis=3), best, axis=2)[..., 0]
    stay, ended = ply.values[:, :, 0], ply.over[:, :, 0]
    # a draw here is only a draw: a team that stays lets us walk on to a win
    value = np.where(ended, np.where(stay == DRAW, -WIN // 2, stay), -STEP * pick - both)
    safe = (ply.worst > -WIN) | trusted[:, None]
    return np.lexsort((-ply.values.mean(axis=2), -value, ~safe), axis=-1)


def contact_in(arena: Arena, states: np.ndarray) -> np.ndarray:
    """(K,) the shorter of the two races (`races`): steps before some 2 vs 1 could come if
    only one team moved."""
    ours, theirs, _ = races(arena, states)
    return np.minimum(ours, theirs)


def _deepen(
    arena: Arena, ply: _Ply, order: np.ndarray, depth: int, width: int, waits: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One iteration at `depth` from a ply: (K,) the best value, (K, 25) the moves re-ordered
    by it (the searched ones first, in their new order; the rest after, as they were)."""
    k = len(order)
    rows = np.arange(k)
    found = np.full((k, width), -np.inf)
    best = np.full(k, -np.inf)
    for i in range(width):
        move = order[:, i]
        replies = ply.values[rows, move]  # (K, 25) the positions' values after each reply
        over = ply.over[rows, move]
        danger = np.argsort(replies, axis=1, kind="stable")
        # the replies not searched count at their value (they are the least dangerous)
        now = np.full(k, np.inf)
        if width < JOINT:
            now = replies[rows[:, None], danger[:, width:]].min(axis=1).astype(np.float64)
        for j in range(width):
            reply = danger[:, j]
            value = replies[rows, reply].astype(np.float64)  # exact where the match ends
            # alpha-beta: a move already no better than the best one is left
            live = np.flatnonzero(~over[rows, reply] & (now > best))
            if len(live):
                child = ply.kids[live, move[live], reply[live]]
                value[live] = _max_value(arena, child, depth - 1, width, waits[live])
            now = np.minimum(now, value)
        found[:, i] = now
        best = np.maximum(best, now)
    rank = np.argsort(-found, axis=1, kind="stable")  # ties keep the earlier order
    searched = np.take_along_axis(order[:, :width], rank, axis=1)
    return best, np.concatenate([searched, order[:, width:]], axis=1)


def _max_value(
    arena: Arena, states: np.ndarray, depth: int, width: int, waits: np.ndarray
) -> np.ndarray:
    """(K,) the value of positions where we move next, searched `depth` plies."""
    ply = _Ply(arena, states, waits)
    if depth <= 1:
        return ply.worst.max(axis=1).astype(np.float64)
    best, _ = _deepen(arena, ply, ply.order(), depth, width, waits)
    return best
