"""docs/rules.md "A match": moves and their conflicts, the 2 vs 1 check, outcomes, spawns,
and "Observability"."""

from __future__ import annotations

import numpy as np
from arena_cli.policies.scripted import RandomPolicy, StopPolicy
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from arena_cli.base.codes import Action, Outcome
from arena_cli.engine.lockstep import play_batch, resolve_moves, spawn, two_vs_one
from arena_cli.engine.policy import BasePolicy
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map
from tests.conftest import cells, make_arena

STOP, UP, DOWN, LEFT, RIGHT = Action

OPEN = make_arena("\n".join(["......"] * 5), attack_range=1.0, vision_range=2.0)


def moved(arena, start, actions):
    ids = cells(arena, *start)[None, :]
    out = resolve_moves(arena.move, ids, np.array([actions]))[0]
    return [tuple(arena.cells[c].tolist()) for c in out]


def test_rules3_moves_follow_the_action_table():
    start = [(2, 2), (0, 0), (5, 4), (3, 0)]
    assert moved(OPEN, start, [UP, DOWN, LEFT, RIGHT]) == [(2, 1), (0, 1), (4, 4), (4, 0)]


def test_rules3_wall_or_outside_means_stay():
    a = make_arena("..#\n...")
    assert moved(a, [(1, 0), (0, 0), (0, 1), (2, 1)], [RIGHT, UP, LEFT, DOWN]) == [
        (1, 0),
        (0, 0),
        (0, 1),
        (2, 1),
    ]


def test_rules3_swap_is_refused():
    start = [(1, 1), (2, 1), (4, 4), (5, 4)]
    assert moved(OPEN, start, [RIGHT, LEFT, STOP, STOP]) == start


def test_rules3_three_robots_on_one_target_all_stay():
    start = [(1, 2), (3, 2), (2, 1), (5, 4)]
    assert moved(OPEN, start, [RIGHT, LEFT, DOWN, STOP]) == start


def test_rules3_chain_of_stays():
    # robot 4 stops; 3 walks into it, 2 into 3, 1 into 2: everybody stays
    start = [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert moved(OPEN, start, [RIGHT, RIGHT, RIGHT, STOP]) == start


def test_rules3_a_chain_that_moves_moves_together():
    start = [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert moved(OPEN, start, [RIGHT, RIGHT, RIGHT, RIGHT]) == [(1, 0), (2, 0), (3, 0), (4, 0)]


def test_rules3_blocked_leader_blocks_the_chain():
    # robot 4 is blocked by a same-target conflict with robot 3's neighbour... robot 3 wants
    # robot 4's cell; robot 4 and a red robot want the same cell: both stay, so 3 and 1 stay
    start = [(0, 0), (1, 0), (3, 1), (2, 0)]
    assert moved(OPEN, start, [RIGHT, RIGHT, UP, RIGHT]) == start


def test_rules3_into_a_cell_being_vacated_is_fine():
    start = [(0, 0), (1, 0), (4, 4), (5, 4)]
    assert moved(OPEN, start, [RIGHT, DOWN, STOP, STOP]) == [(1, 0), (1, 1), (4, 4), (5, 4)]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.integers(0, 29), min_size=4, max_size=4, unique=True),
    st.lists(st.integers(0, 4), min_size=4, max_size=4),
)
def test_rules3_moves_never_share_a_cell_and_go_at_most_one_step(start, actions):
    a = make_arena("..#...\n......\n.#..#.\n......\n...#..")
    ids = np.array([start]) % a.n_cells
    assume(len(set(ids[0].tolist())) == 4)
    out = resolve_moves(a.move, ids, np.array([actions]))[0]
    assert len(set(out.tolist())) == 4
    for before, after, act in zip(ids[0], out, actions, strict=True):
        assert after in (before, a.move[before, act])
        assert np.abs(a.cells[after] - a.cells[before]).sum() <= 1


def test_rules3_a_chain_round_a_loop_into_a_robot_that_stays_stays():
    # in a 2 x 2 loop with red2 stopped, the others each want the next robot's cell: a chain
    # that ends in a robot that stays, so nobody moves
    a = make_arena("..\n..")
    start = [(0, 0), (1, 0), (1, 1), (0, 1)]
    assert moved(a, start, [RIGHT, DOWN, LEFT, STOP]) == start


def test_rules3_a_rotation_of_four_in_a_2x2_loop_moves():
    # every robot moves into the next one's cell, which is vacated: no shared target, no swap,
    # nobody stays, so all four move (a grid has no 3-cycles: a loop has at least 4 cells)
    a = make_arena("..\n..")
    start = [(0, 0), (1, 0), (1, 1), (0, 1)]
    assert moved(a, start, [RIGHT, DOWN, LEFT, UP]) == [(1, 0), (1, 1), (0, 1), (0, 0)]


def test_rules3_a_chain_behind_a_robot_moving_into_a_free_cell_moves():
    # blue1 steps into a free cell, blue2 into blue1's, red1 into blue2's: the chain follows
    a = make_arena("...\n...")
    start = [(0, 0), (1, 0), (1, 1), (2, 1)]
    assert moved(a, start, [DOWN, LEFT, UP, STOP]) == [(0, 1), (0, 0), (1, 0), (2, 1)]


def test_rules3_two_vs_one():
    attack = OPEN.attack
    ids = cells(OPEN, (1, 1), (1, 3), (1, 2), (5, 0))[None, :]
    blue, red = two_vs_one(attack, ids)
    assert blue[0] and not red[0]
    ids = cells(OPEN, (1, 2), (5, 0), (1, 1), (1, 3))[None, :]
    blue, red = two_vs_one(attack, ids)
    assert red[0] and not blue[0]


class Scripted(BasePolicy):
    """Plays a fixed list of joint actions, then stops."""

    def __init__(self, moves):
        super().__init__(None)
        self.moves = moves

    def act(self, obs):
        step = min(obs.step, len(self.moves) - 1)
        return np.tile(np.array(self.moves[step]), (obs.batch, 1))


def play_from(arena, start, blue_moves, red_moves, **kw):
    spawns = cells(arena, *start)[None, :]
    return play_batch(
        arena, Scripted(blue_moves), Scripted(red_moves), [0], spawns=spawns, trace=True, **kw
    )


def test_rules3_outcome_blue_at_the_first_2v1_step():
    # blue1 at (0,2), blue2 at (2,0); red1 at (2,2) in range after one step of blue1
    a = make_arena("\n".join(["....."] * 5), attack_range=1.0)
    r = play_from(
        a, [(0, 2), (2, 1), (2, 2), (4, 4)], [[RIGHT, STOP], [STOP, STOP]], [[STOP, STOP]]
    )
    assert r.outcome[0] == Outcome.BLUE and r.steps[0] == 1
    assert r.blue_success[0] and not r.red_success[0]
    assert r.trace.shape == (2, 1, 4)


def test_rules3_draw_when_both_teams_get_2v1_at_once():
    a = make_arena("\n".join(["......"] * 3), attack_range=1.0)
    # b1 (1,1) b2 (3,1)... after one step: b1 (2,1)? use a line: r1 (2,1) between b1, b2 and
    # b2 (3,1) between r1 and r2 (4,1): after b1 steps right from (0,1), everyone attacks.
    start = [(0, 1), (3, 1), (2, 1), (4, 1)]
    r = play_from(a, start, [[RIGHT, STOP]], [[STOP, STOP]])
    assert r.outcome[0] == Outcome.DRAW
    assert r.blue_success[0] and r.red_success[0]


def test_rules3_timeout_after_max_steps():
    r = play_from(
        OPEN, [(0, 0), (0, 4), (5, 0), (5, 4)], [[STOP, STOP]], [[STOP, STOP]], max_steps=7
    )
    assert r.outcome[0] == Outcome.TIMEOUT and r.steps[0] == 7
    assert not r.blue_success[0] and not r.red_success[0]
    assert r.trace.shape[0] == 8


def test_rules3_spawn_never_starts_in_2v1_and_uses_distinct_zone_cells():
    a = build_arena(load_map("icra2019-start"))
    blue = set(a.ids(a.spec.blue_spawn).tolist())
    red = set(a.ids(a.spec.red_spawn).tolist())
    for seed in range(200):
        c = spawn(a, np.random.default_rng(seed))
        assert len(set(c.tolist())) == 4
        assert set(c[:2].tolist()) <= blue and set(c[2:].tolist()) <= red
        b, r = two_vs_one(a.attack, c[None, :])
        assert not b[0] and not r[0]


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**63 - 1))
def test_rules3_spawn_property_no_2v1_on_icra2019(seed):
    a = build_arena(load_map("icra2019"))
    c = spawn(a, np.random.default_rng(seed))
    b, r = two_vs_one(a.attack, c[None, :])
    assert len(set(c.tolist())) == 4 and not b[0] and not r[0]


def test_rules3_spawn_depends_only_on_the_seed():
    a = build_arena(load_map("icra2019"))
    one = play_batch(a, StopPolicy(), RandomPolicy(), [11, 12], trace=True, max_steps=1)
    two = play_batch(a, RandomPolicy(), StopPolicy(), [11, 12], trace=True, max_steps=1)
    assert np.array_equal(one.trace[0], two.trace[0])


def test_rules3_a_match_does_not_depend_on_its_batch():
    a = build_arena(load_map("icra2019"))
    alone = play_batch(a, RandomPolicy(), RandomPolicy(), [5], trace=True)
    batch = play_batch(a, RandomPolicy(), RandomPolicy(), [3, 4, 5, 6], trace=True)
    assert alone.outcome[0] == batch.outcome[2] and alone.steps[0] == batch.steps[2]
    assert np.array_equal(alone.positions(a, 0), batch.positions(a, 2))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000))
def test_rules3_random_matches_keep_every_invariant(seed):
    a = build_arena(load_map("icra2019"))
    r = play_batch(a, RandomPolicy(), RandomPolicy(), [seed, seed + 1], trace=True)
    for row in range(2):
        pos = r.positions(a, row)
        ids = a.ids(pos)
        assert all(len(set(step.tolist())) == 4 for step in ids)
        assert (np.abs(np.diff(pos, axis=0)).sum(axis=2) <= 1).all()
        b, red = two_vs_one(a.attack, ids)
        assert not (b[:-1] | red[:-1]).any()  # the match ends at the first 2 vs 1
        outcome = Outcome(int(r.outcome[row]))
        expect = {
            (True, False): Outcome.BLUE,
            (False, True): Outcome.RED,
            (True, True): Outcome.DRAW,
            (False, False): Outcome.TIMEOUT,
        }[(bool(b[-1]), bool(red[-1]))]
        assert outcome == expect


class Recorder(BasePolicy):
    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        self.seen = []

    def act(self, obs):
        self.seen.append((obs.enemies.copy(), obs.enemy_visible.copy(), obs.enemy_known.copy()))
        return np.zeros((obs.batch, 2), dtype=np.int64)


def test_rules5_fused_keeps_the_last_seen_cell_and_marks_the_never_seen_unknown():
    # a wall between the halves: blue sees red1 only while red1 stands in the open column
    a = make_arena(
        """
        ...#...
        ...#...
        .......
    """,
        attack_range=1.0,
    )
    spawns = cells(a, (0, 0), (0, 1), (4, 0), (6, 0))[None, :]
    blue = Recorder()
    # red1 walks down into view at (4, 2), then right out of view... keeps visible along row 2
    red = Scripted([[DOWN, STOP], [DOWN, STOP], [UP, STOP], [UP, STOP]])
    play_batch(a, blue, red, [0], spawns=spawns, observability="fused", max_steps=5)
    known = [tuple(e[0][0].tolist()) for e, _, _ in blue.seen]
    visible = [bool(v[0][0]) for _, v, _ in blue.seen]
    located = [bool(k[0][0]) for _, _, k in blue.seen]
    centre = tuple(a.cells[a.centre_cell].tolist())
    # step 0: red1 at its spawn (4, 0), unseen behind the wall: unknown, given at the centre
    assert not located[0] and not visible[0] and known[0] == centre
    # (4, 1) is still hidden from (0, 0) and (0, 1): the segment from (0,1) to (4,1) crosses
    # the wall at x = 3, so red1 stays unknown
    assert not located[1] and known[1] == centre
    # at (4, 2) the bottom row is open: seen
    assert visible[2] and located[2] and known[2] == (4, 2)
    # back up at (4, 1): hidden again, last seen (4, 2), still known
    assert not visible[3] and located[3] and known[3] == (4, 2)
    full = Recorder()
    play_batch(
        a,
        full,
        Scripted([[DOWN, STOP], [DOWN, STOP], [UP, STOP], [UP, STOP]]),
        [0],
        spawns=spawns,
        observability="full",
        max_steps=5,
    )
    assert [tuple(e[0][0].tolist()) for e, _, _ in full.seen][:4] == [
        (4, 0),
        (4, 1),
        (4, 2),
        (4, 1),
    ]
