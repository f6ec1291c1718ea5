"""The one-step tactics of `astar` (docs/policies.md, the variant A*): exact outcomes, a
holding robot that steps out of a coming 2 vs 1, and the deadlock and oscillation cases that
used to time out."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from arena_cli.engine import tactics
from arena_cli.engine.lockstep import Lockstep, play_batch
from arena_cli.engine.minimax import near
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from tests.conftest import cells, make_arena

ICRA = read_map("icra2019").arena()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, ICRA.n_cells - 1), min_size=4, max_size=4, unique=True))
def test_outcomes_are_the_engines_step_for_every_move_and_reply_from_either_team(four):
    # blue's cells first, as the engine has them: every one of the 625 pairs stepped and
    # judged by the engine's own rules, red's table read with red's moves first
    from arena_cli.engine.lockstep import resolve_moves, two_vs_one

    c = np.array([four], dtype=np.int64)
    pairs = np.stack(np.divmod(np.arange(25), 5), axis=1)
    grid = np.concatenate([np.repeat(pairs, 25, axis=0), np.tile(pairs, (25, 1))], axis=1)
    blue, red = two_vs_one(ICRA.attack, resolve_moves(ICRA.move, np.repeat(c, 625, 0), grid))
    blue, red = blue.reshape(25, 25), red.reshape(25, 25)  # [blue move, red move]
    win_b, loss_b, _ = tactics.outcomes(ICRA, c[:, :2], c[:, 2:])
    win_r, loss_r, _ = tactics.outcomes(ICRA, c[:, 2:], c[:, :2])
    # a 2 vs 1 both ways is a draw: neither team's success
    assert (win_b[0] == blue & ~red).all() and (loss_b[0] == red & ~blue).all()
    assert (win_r[0] == (red & ~blue).T).all() and (loss_r[0] == (blue & ~red).T).all()


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, ICRA.n_cells - 1), min_size=4, max_size=4, unique=True))
def test_outcomes_are_the_same_seen_from_either_team(four):
    c = np.array([four], dtype=np.int64)
    win_b, loss_b, _ = tactics.outcomes(ICRA, c[:, :2], c[:, 2:])
    win_r, loss_r, _ = tactics.outcomes(ICRA, c[:, 2:], c[:, :2])
    # red's table is blue's transposed (ours first): blue's loss is red's win without blue's
    assert (win_r[0].T & ~win_b[0] == loss_b[0]).all()
    assert (win_b[0] & ~win_r[0].T == loss_r[0].T).all()


THREAT = make_arena(
    """
    bb.............
    ...............
    ...............
    ...............
    ...............
    ...............
    ...............
    ...............
    .............rr
    """,
    attack_range=3.0,
    vision_range=20.0,
)


def _first_moves(spec: str) -> np.ndarray:
    # blue A holds a cell in the stag's range (so the stag attacks it too) and waits for its
    # ally, far away; the hare stands one step from making that 2 vs 1 on A
    a, ally, stag, hare = (4, 4), (14, 0), (7, 4), (4, 8)
    batch = Lockstep(THREAT, cells(THREAT, a, ally, stag, hare)[None, :], max_steps=50)
    policy = make_policy(spec)
    policy.reset(THREAT, "blue", [np.random.default_rng(0)])
    return policy.act(batch.observe("blue"))[0]


def test_a_holding_robot_steps_out_of_a_coming_2_vs_1():
    assert _first_moves("astar:safe=0")[0] == 0  # the plain planner holds its cell
    moved = _first_moves("astar:safe=0,look=1")
    assert moved[0] != 0
    own = cells(THREAT, (4, 4), (14, 0))[None, :]
    enemies = cells(THREAT, (7, 4), (4, 8))[None, :]
    _, loss, _ = tactics.outcomes(THREAT, own, enemies)
    assert not loss[0, moved[0] * 5 + moved[1]].any()  # no reply of theirs makes a 2 vs 1
    assert loss[0, 0 * 5 + moved[1]].any()  # while holding, one did


@pytest.mark.parametrize(
    "seed,why",
    [
        (4986581508305361954, "both teams want the same cell every step: a deadlock"),
        (7449029282396566744, "a two-cell oscillation of the batched shortcut"),
    ],
)
def test_matches_that_used_to_time_out_against_focus_end(seed, why):
    result = play_batch(ICRA, make_policy("astar"), make_policy("scripted:focus"), [seed])
    assert result.steps[0] < ICRA.spec.max_steps, why


@pytest.mark.parametrize(
    "spec,look",
    [("astar", 1), ("astar:safe=0", 0), ("astar:safe=0,look=1", 1), ("astar:look=0", 0)],
)
def test_look_defaults_to_1_except_for_the_plain_planner(spec, look):
    assert make_policy(spec).look == look


@pytest.mark.parametrize("spec", ["astar:look=2", "astar:look=yes"])
def test_a_bad_look_is_one_clear_error(spec):
    from arena_cli.base.errors import SpecError

    with pytest.raises(SpecError, match="look"):
        make_policy(spec)


def test_astar_plays_as_well_in_red_as_in_blue():
    # the rules are the same for both colours: a tactic that read the wrong axis of its
    # table as red once won 40% against focus there, and 76% in blue
    seeds = list(range(200))
    blue = play_batch(ICRA, make_policy("astar"), make_policy("scripted:focus"), seeds)
    red = play_batch(ICRA, make_policy("scripted:focus"), make_policy("astar"), seeds)
    assert abs(blue.blue_success.mean() - red.red_success.mean()) < 0.1


GEN = read_map("gen:1000").arena()  # a training-suite map


@settings(max_examples=60, deadline=None)
@given(st.integers(0, GEN.n_cells - 1), st.data())
def test_a_safe_move_that_leaves_the_enemy_ahead_in_the_race_is_not_chosen(first, data):
    # regression (issue 20): a move safe for one step could lose the next, a lone robot of
    # ours caught because the enemy was closer to a 2 vs 1 on it than we were to ours
    from arena_cli.engine.minimax import races

    around = np.flatnonzero(GEN.path[first] <= 8)  # the four near each other: contact
    others = data.draw(st.lists(st.sampled_from(around.tolist()), min_size=3, max_size=3))
    four = [first, *others]
    assume(len(set(four)) == 4)
    c = np.array([four], dtype=np.int64)
    own, enemies = c[:, :2], c[:, 2:]
    assume(near(GEN, own, enemies)[0])
    plan = np.zeros((1, 2), dtype=np.int64)
    goal = GEN.goal_path[enemies[:, 0]]
    chosen = tactics.best(tactics.keys(GEN, own, enemies, plan, goal))[0]
    success, loss, kids = tactics.outcomes(GEN, own, enemies)
    ours, theirs = races(GEN, kids)[:2]
    behind = -np.minimum(theirs - ours, 0).min(axis=2)[0]  # (25,)
    key = (~success[0].all(axis=1), loss[0].any(axis=1), loss[0].sum(axis=1))
    pick = chosen[0] * 5 + chosen[1]
    as_safe = np.all([k == k[pick] for k in key], axis=0)
    assert behind[pick] == behind[as_safe].min()


@functools.cache
def _contacts(n: int, seed: int) -> np.ndarray:
    """(K, 4) distinct cells of GEN near each other, a 2 vs 1 possible within one step."""
    rng = np.random.default_rng(seed)
    first = rng.integers(0, GEN.n_cells, n)
    rows = []
    for cell in first:
        around = np.flatnonzero(GEN.path[cell] <= 6)
        four = [int(cell), *rng.choice(around, 3).tolist()]
        if len(set(four)) == 4:
            rows.append(four)
    c = np.array(rows, dtype=np.int64)
    return c[near(GEN, c[:, :2], c[:, 2:])]


def test_a_move_that_wins_against_every_reply_is_taken_over_a_sure_draw():
    # regression (issue 20): a 2 vs 1 both ways counted as a success, so a move that could
    # only draw ranked with one that wins whatever they do, and the plan could pick the draw
    c = _contacts(6_000, 1)
    own, enemies = c[:, :2], c[:, 2:]
    from arena_cli.engine.lockstep import two_vs_one
    from arena_cli.engine.minimax import children

    ours, theirs = two_vs_one(GEN.attack, children(GEN, c).reshape(-1, 4))
    sure = (ours & ~theirs).reshape(-1, 25, 25).all(axis=2)  # (K, 25): a win, whatever they do
    keep = sure.any(axis=1)
    assert keep.sum() >= 20  # enough cases to mean something
    own, enemies, sure = own[keep], enemies[keep], sure[keep]
    plan = np.random.default_rng(2).integers(0, 5, (len(own), 2))
    chosen = tactics.best(tactics.keys(GEN, own, enemies, plan, GEN.goal_path[enemies[:, 0]]))
    assert sure[np.arange(len(own)), chosen[:, 0] * 5 + chosen[:, 1]].all()


@pytest.mark.parametrize("still", [(True, False), (False, True), (True, True)])
def test_among_moves_safe_against_the_believed_replies_the_least_risky_is_taken(still):
    # regression (issue 20): a team believed to stay (its still robots' moves left out of
    # the replies) ambushed the robot astar walked in, when a move just as safe against the
    # believed replies was safe against more of all the replies
    c = _contacts(1_500, 3)
    own, enemies = c[:, :2], c[:, 2:]
    theirs = np.stack(np.divmod(np.arange(25), 5), axis=1)
    believe = ~(np.array(still)[None, :] & (theirs != 0)).any(axis=1)  # (25,)
    replies = np.broadcast_to(believe, (len(c), 25))
    plan = np.zeros((len(c), 2), dtype=np.int64)
    goal = GEN.goal_path[enemies[:, 0]]
    chosen = tactics.best(tactics.keys(GEN, own, enemies, plan, goal, replies))
    success, loss, _ = tactics.outcomes(GEN, own, enemies)
    believed = loss & believe[None, None, :]
    certain = (success | ~believe[None, None, :]).all(axis=2)
    key = (~certain, believed.any(axis=2), believed.sum(axis=2))  # (K, 25) each
    rows = np.arange(len(c))
    pick = chosen[:, 0] * 5 + chosen[:, 1]
    as_safe = np.all([k == k[rows, pick][:, None] for k in key], axis=0)
    risk = loss.sum(axis=2)
    fewest = np.where(as_safe, risk, 10**6).min(axis=1)
    assert (risk[rows, pick] == fewest).all()
