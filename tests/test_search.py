"""The `search` policy (docs/policies.md, search): its plies follow the engine's own rules, its
alpha-beta cut-offs never change a value, its budget is a count, and it plays to win."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arena_cli.base.codes import Outcome
from arena_cli.base.errors import SpecError
from arena_cli.engine import minimax
from arena_cli.engine.lockstep import play_batch, resolve_moves, two_vs_one
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy

ARENA = read_map("gen:1000").arena()  # a map of the training suite: no strength figure here
FOUR = st.lists(st.integers(0, ARENA.n_cells - 1), min_size=4, max_size=4, unique=True)


@settings(max_examples=60, deadline=None)
@given(FOUR)
def test_a_ply_is_the_move_rule_for_every_move_and_reply(four):
    states = np.array([four], dtype=np.int64)
    kids = minimax.children(ARENA, states)[0].reshape(-1, 4)
    every = resolve_moves(ARENA.move, np.repeat(states, 625, axis=0), minimax._GRID)
    assert (kids == every).all()


@settings(max_examples=60, deadline=None)
@given(FOUR, st.booleans())
def test_an_ended_position_is_valued_by_the_2v1_rule(four, waits):
    cells = np.array([four], dtype=np.int64)
    value, over = minimax.evaluate(ARENA, cells, np.array([waits]))
    ours, theirs = two_vs_one(ARENA.attack, cells)
    assert over[0] == (ours[0] or theirs[0])
    if ours[0] and theirs[0]:
        assert value[0] == minimax.DRAW
    elif ours[0] or theirs[0]:
        assert value[0] == (minimax.WIN if ours[0] else -minimax.WIN)
    else:
        assert abs(value[0]) < minimax.WIN // 2


@settings(max_examples=60, deadline=None)
@given(FOUR)
def test_a_position_loses_apart_for_every_step_our_robots_stand_apart(four):
    cells = np.array([four], dtype=np.int64)
    value, over = minimax.evaluate(ARENA, cells, np.array([False]))
    ours, theirs, progress = minimax.races(ARENA, cells)
    gap = int(ARENA.path[four[0], four[1]])
    assert minimax.apart(ARENA, cells)[0] == max(gap - minimax.TOGETHER, 0)
    if not over[0]:
        race = minimax.STEP * (theirs[0] - ours[0]) - progress[0]
        assert value[0] == race - minimax.APART * max(gap - minimax.TOGETHER, 0)


def test_search_keeps_its_robots_together_where_a_lone_one_was_caught():
    # regression (issue 20): on the training suite the team that lost had its robots a median
    # 10 steps apart one step before the end; on gen:1003 `search` lost these three spawns to
    # `astar` with one robot cut off behind a wall, and loses none of them now
    arena = read_map("gen:1003").arena()
    result = play_batch(arena, make_policy("search"), make_policy("astar"), [2, 3, 9])
    assert Outcome.RED.value not in result.outcome.tolist()


def _reference(ply: minimax._Ply, order: np.ndarray, width: int, waits: np.ndarray) -> float:
    """Depth 2 without cut-offs, for one position: the same moves and replies searched."""
    best = -np.inf
    for move in order[:width]:
        replies = ply.values[0, move]
        danger = np.argsort(replies, kind="stable")
        now = replies[danger[width:]].min() if width < 25 else np.inf
        for reply in danger[:width]:
            if ply.over[0, move, reply]:
                value = replies[reply]
            else:
                child = ply.kids[0, move, reply][None]
                value = minimax._Ply(ARENA, child, waits).worst.max()
            now = min(now, value)
        best = max(best, now)
    return float(best)


@settings(max_examples=25, deadline=None)
@given(FOUR, st.integers(2, 5))
def test_alpha_beta_cut_offs_never_change_the_value(four, width):
    states = np.array([four], dtype=np.int64)
    waits = np.zeros(1, dtype=bool)
    ply = minimax._Ply(ARENA, states, waits)
    order = ply.order()
    value, reordered = minimax._deepen(ARENA, ply, order.copy(), 2, width, waits)
    assert value[0] == _reference(ply, order[0], width, waits)
    assert sorted(reordered[0].tolist()) == list(range(25))


def test_the_budget_is_a_count_of_positions_that_buys_depth():
    assert minimax.widths(625, 2) == [25]  # one ply: nothing deeper is affordable
    assert minimax.widths(16_000, 2) == [25, 5]
    assert minimax.widths(16_000, 3) == [25, 5, 2]
    assert minimax.widths(10**7, 4) == [25, 25, 11, 5]


@pytest.mark.parametrize("arg", ["depth=0", "depth=9", "nodes=10", "nodes=x", "width=3"])
def test_bad_options_are_one_line(arg):
    with pytest.raises(SpecError, match="policy search"):
        make_policy(f"search:{arg}")


def _score(a: str, b: str, arena, seeds: list[int]) -> float:
    """a's points per match, colour-swapped (1 a win, 0.5 a draw or a timeout)."""
    points = 0.0
    for blue, red, ours in ((a, b, Outcome.BLUE), (b, a, Outcome.RED)):
        result = play_batch(arena, make_policy(blue), make_policy(red), seeds)
        for o in result.outcome.tolist():
            points += 1.0 if o == ours else 0.5 if o in (Outcome.DRAW, Outcome.TIMEOUT) else 0.0
    return points / (2 * len(seeds))


def test_the_same_seed_gives_the_same_matches():
    seeds = list(range(4))
    first = play_batch(ARENA, make_policy("search"), make_policy("astar"), seeds, trace=True)
    again = play_batch(ARENA, make_policy("search"), make_policy("astar"), seeds, trace=True)
    assert (first.trace == again.trace).all() and (first.outcome == again.outcome).all()


@pytest.mark.parametrize("opponent", ["stop", "scripted:focus"])
def test_it_beats_a_team_that_waits_and_one_that_charges(opponent):
    # a team that never comes is walked to and caught (not waited for until the clock runs
    # out); one that comes without care walks into our 2 vs 1
    assert _score("search", opponent, ARENA, list(range(12))) >= 0.75


def test_a_team_that_stands_still_is_waiting_however_we_move():
    # regression: "waiting" was once read off the race alone, which our own approach
    # shortens; a team that stood still then looked as if it came, and was never attacked
    policy = make_policy("search")
    policy.reset(ARENA, "blue", [np.random.default_rng(0)])
    far = np.array([[0, 1, ARENA.n_cells - 1, ARENA.n_cells - 2]], dtype=np.int64)
    closer = far.copy()
    closer[0, :2] = [ARENA.move[0, 4], ARENA.move[1, 4]]  # both our robots a step right
    assert policy.waiting(closer, far[:, 2:])[0]
    nearer = closer.copy()
    nearer[0, 2:] = [ARENA.move[c, 3] for c in far[0, 2:]]  # they step left, towards us
    assert not policy.waiting(nearer, far[:, 2:])[0]


def test_a_team_that_came_and_then_stopped_is_not_believed_to_stay():
    # regression (issue 20): a team still for 8 steps was believed to stay, so a team lying
    # in wait after it came drew our robots into its 2 vs 1; one that never moved (`stop`)
    # still is, from its TRUST-th step without a move
    from policies.search import TRUST

    policy = make_policy("search")
    policy.reset(ARENA, "blue", [np.random.default_rng(0), np.random.default_rng(1)])
    rows = np.arange(2)
    start = np.array([[10, 11], [10, 11]], dtype=np.int64)
    came = np.array([[10, 11], [12, 11]], dtype=np.int64)  # the second team moves once
    believed = [policy.believed_still(rows, start), policy.believed_still(rows, came)]
    believed += [policy.believed_still(rows, came) for _ in range(3 * TRUST)]
    assert believed[TRUST - 1].tolist() == [False, False]
    assert believed[TRUST].tolist() == [True, False]
    assert believed[-1].tolist() == [True, False]


def test_an_unseen_enemy_neither_moves_nor_stands_still_for_the_trust_rule():
    # a guessed cell (an enemy not seen this step) changes as the search for it spreads:
    # it must not mark a team that never moved as one that came, nor count as standing still
    from policies.search import TRUST

    policy = make_policy("search")
    policy.reset(ARENA, "blue", [np.random.default_rng(0)])
    rows = np.arange(1)
    real, guess = np.array([[10, 11]]), np.array([[40, 41]])
    seen, unseen = np.array([True]), np.array([False])
    policy.believed_still(rows, real, seen)
    for _ in range(2 * TRUST):
        assert not policy.believed_still(rows, guess, unseen)[0]  # no evidence either way
    trusted = [policy.believed_still(rows, real, seen)[0] for _ in range(TRUST)]
    assert trusted == [False] * (TRUST - 1) + [True]  # it never moved: trusted once seen still


def _contacts(n: int, seed: int) -> np.ndarray:
    """(K, 4) distinct cells near each other, a 2 vs 1 possible within one step."""
    rng = np.random.default_rng(seed)
    rows = []
    for cell in rng.integers(0, ARENA.n_cells, n):
        four = [int(cell), *rng.choice(np.flatnonzero(ARENA.path[cell] <= 6), 3).tolist()]
        if len(set(four)) == 4:
            rows.append(four)
    c = np.array(rows, dtype=np.int64)
    return c[minimax.near(ARENA, c[:, :2], c[:, 2:])]


def _lost_for_every_move(states: np.ndarray) -> np.ndarray:
    """(K,) bool: every move of ours has a reply after which they have 2 vs 1 and we not."""
    kids = minimax.children(ARENA, states).reshape(-1, 4)
    ours, theirs = two_vs_one(ARENA.attack, kids)
    return (theirs & ~ours).reshape(-1, 25, 25).any(axis=2).all(axis=1)


def test_the_default_search_takes_a_safe_move_that_cannot_lose_the_next_step():
    # regression (issue 20): the deeper iterations see five replies; a move safe for one step
    # whose other replies left every move of ours losing the next step lost most of the
    # matches `search` lost to `astar`
    states = _contacts(3_000, 4)
    k = len(states)
    kids = minimax.children(ARENA, states)  # (K, 25, 25, 4)
    ours, theirs = two_vs_one(ARENA.attack, kids.reshape(-1, 4))
    ended = (ours | theirs).reshape(k, 25, 25)
    safe = ~(theirs & ~ours).reshape(k, 25, 25).any(axis=2)  # (K, 25)

    def sound(row: int, move: int) -> bool:  # safe now, and no reply leaves us lost
        live = ~ended[row, move]
        return bool(safe[row, move]) and not _lost_for_every_move(kids[row, move][live]).any()

    no_wait = np.zeros(k, dtype=bool)
    chosen = minimax.best_moves(ARENA, states, 2, 16_000, no_wait, no_wait)
    plain = minimax._Ply(ARENA, states, no_wait).order()[:, 0]  # the one-ply choice
    # the rows where the search changed the one-ply choice, and a sample of the others
    rows = np.flatnonzero(chosen != plain)
    others = np.flatnonzero(chosen == plain)
    rows = np.concatenate([rows, np.random.default_rng(5).choice(others, 100, replace=False)])
    mended = 0
    for row in rows.tolist():
        if sound(row, chosen[row]):
            mended += not sound(row, plain[row])
            continue
        assert not any(sound(row, move) for move in np.flatnonzero(safe[row])), row
    # positions where the one-ply choice would have lost the next step: rare since the
    # evaluation keeps our robots together (one of the 2,661 here has a sound move the
    # one-ply choice is not), and the check finds it
    assert mended >= 1
