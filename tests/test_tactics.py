"""The one-step tactics of `astar` (docs/policies.md, the variant A*): exact outcomes, a
holding robot that steps out of a coming 2 vs 1, and the deadlock and oscillation cases that
used to time out."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from arena_cli.base.codes import Team
from arena_cli.engine import tactics
from arena_cli.engine.lockstep import Lockstep, play_batch
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from tests.conftest import cells, make_arena

ICRA = read_map("icra2019").arena()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, ICRA.n_cells - 1), min_size=4, max_size=4, unique=True))
def test_the_fast_path_for_teams_apart_is_exact(four):
    c = np.array([four], dtype=np.int64)
    xy = ICRA.cells[c[0]]
    apart = min(np.abs(xy[i] - xy[j]).sum() for i in (0, 1) for j in (2, 3)) >= 3
    assume(apart)
    fast, slow = tactics._apart(ICRA, c), tactics._together(ICRA, c)
    assert (fast[0] == slow[0]).all() and (fast[1] == slow[1]).all()


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, ICRA.n_cells - 1), min_size=4, max_size=4, unique=True))
def test_outcomes_are_the_same_seen_from_either_team(four):
    c = np.array([four], dtype=np.int64)
    win_b, loss_b = tactics.outcomes(ICRA, c[:, :2], c[:, 2:], Team.BLUE)
    win_r, loss_r = tactics.outcomes(ICRA, c[:, 2:], c[:, :2], Team.RED)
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
    _, loss = tactics.outcomes(THREAT, own, enemies, Team.BLUE)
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


@pytest.mark.parametrize("map_name", ["icra2019", "maze", "open", "pillars"])
def test_the_fast_apart_outcomes_follow_the_engines_2v1_rule(map_name):
    """tactics._apart spells out the 2 vs 1 rule on its (M, 25, 25) grid, for speed: it must
    give what lockstep.two_vs_one gives on the same positions after the same moves."""
    from arena_cli.engine.lockstep import match_spawn, resolve_moves, two_vs_one
    from arena_cli.world.arena import build_arena
    from arena_cli.world.mapfile import load_map

    arena = build_arena(load_map(map_name))
    cells = np.stack([match_spawn(arena, s) for s in range(12)])
    m, joint = len(cells), tactics.JOINT
    still = np.zeros((joint, 2), dtype=np.int64)
    rep = np.repeat(cells, joint, axis=0)
    pairs = tactics._PAIRS
    blue = resolve_moves(arena.move, rep, np.tile(np.concatenate([pairs, still], 1), (m, 1)))
    red = resolve_moves(arena.move, rep, np.tile(np.concatenate([still, pairs], 1), (m, 1)))
    b = np.broadcast_to(blue[:, :2].reshape(m, joint, 1, 2), (m, joint, joint, 2))
    r = np.broadcast_to(red[:, 2:].reshape(m, 1, joint, 2), (m, joint, joint, 2))
    rule = two_vs_one(arena.attack, np.concatenate([b, r], axis=3).reshape(-1, 4))
    fast = tactics._apart(arena, cells)
    for got, want in zip(fast, rule, strict=True):
        assert np.array_equal(got, want.reshape(m, joint, joint))


GEN = read_map("gen:1000").arena()  # a training-suite map


@settings(max_examples=60, deadline=None)
@given(st.integers(0, GEN.n_cells - 1), st.data())
def test_a_safe_move_that_leaves_the_enemy_ahead_in_the_race_is_not_chosen(first, data):
    # regression (issue 20): a move safe for one step could lose the next, a lone robot of
    # ours caught because the enemy was closer to a 2 vs 1 on it than we were to ours
    from arena_cli.engine.minimax import children, races

    around = np.flatnonzero(GEN.path[first] <= 8)  # the four near each other: contact
    others = data.draw(st.lists(st.sampled_from(around.tolist()), min_size=3, max_size=3))
    four = [first, *others]
    assume(len(set(four)) == 4)
    c = np.array([four], dtype=np.int64)
    own, enemies = c[:, :2], c[:, 2:]
    assume(tactics.near(GEN, own, enemies)[0])
    plan = np.zeros((1, 2), dtype=np.int64)
    goal = GEN.goal_path[enemies[:, 0]]
    chosen = tactics.choose(GEN, own, enemies, Team.BLUE, plan, goal)[0]
    success, loss = tactics.outcomes(GEN, own, enemies, Team.BLUE)
    ours, theirs = races(GEN, children(GEN, c))[:2]
    behind = -np.minimum(theirs - ours, 0).min(axis=2)[0]  # (25,)
    key = (~success[0].all(axis=1), loss[0].any(axis=1), loss[0].sum(axis=1))
    pick = chosen[0] * 5 + chosen[1]
    as_safe = np.all([k == k[pick] for k in key], axis=0)
    assert behind[pick] == behind[as_safe].min()
