"""docs/rules.md section 2: line of sight (closed squares), sight, attack, and their symmetry."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from arena_cli.world.arena import Arena, build_arena
from arena_cli.world.mapfile import load_map, parse_map
from tests.conftest import make_arena


def segment_meets_square(a, b, wx, wy) -> bool:
    """Liang-Barsky clipping in exact fractions: does the closed segment meet the closed square?"""
    (ax, ay), (bx, by) = a, b
    t0, t1 = Fraction(0), Fraction(1)
    for p, q in (
        (-(bx - ax), ax - wx),
        (bx - ax, wx + 1 - ax),
        (-(by - ay), ay - wy),
        (by - ay, wy + 1 - ay),
    ):
        if p == 0:
            if q < 0:
                return False
            continue
        r = Fraction(q) / p
        if p < 0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
        if t0 > t1:
            return False
    return True


def brute_sight(walls: np.ndarray, a, b) -> bool:
    ca = (Fraction(2 * a[0] + 1, 2), Fraction(2 * a[1] + 1, 2))
    cb = (Fraction(2 * b[0] + 1, 2), Fraction(2 * b[1] + 1, 2))
    ys, xs = np.nonzero(walls)
    return not any(segment_meets_square(ca, cb, x, y) for x, y in zip(xs, ys, strict=True))


def sees(arena: Arena, a, b) -> bool:
    return bool(arena.sight[arena.cell_id[a[1], a[0]], arena.cell_id[b[1], b[0]]])


def test_rules2_touching_a_corner_blocks():
    a = make_arena("""
        ...
        .#.
        ...
    """)
    # (0, 0) -> (2, 2) passes exactly through the wall's corners (1, 1) and (2, 2)
    assert not sees(a, (0, 0), (2, 2))
    # (0, 1) -> (1, 0) passes through the corner (1, 1) of the wall square [1, 2] x [1, 2]
    assert not sees(a, (0, 1), (1, 0))
    assert sees(a, (0, 0), (2, 0))


def test_rules2_touching_an_edge_blocks():
    a = make_arena("""
        ....
        ....
        .##.
    """)
    # the segment between (0, 1) and (3, 1) runs at y = 1.5, clear of the walls at y >= 2
    assert sees(a, (0, 1), (3, 1))
    # from (0, 2) to (3, 2): straight through the walls
    assert not sees(a, (0, 2), (3, 2))


def test_rules2_edge_grazing_segment_blocks():
    # From (0, 0) to (2, 1): centres (0.5, 0.5) -> (2.5, 1.5) pass through (1.5, 1.0), the top
    # edge of wall (1, 1): a touch, so blocked.
    a = make_arena("""
        ...
        .#.
    """)
    assert not sees(a, (0, 0), (2, 1))
    assert brute_sight(a.spec.walls, (0, 0), (2, 1)) is False


def test_rules2_a_cell_sees_itself_and_neighbours():
    a = build_arena(load_map("icra2019"))
    assert a.sight.diagonal().all()
    for action in range(1, 5):
        assert a.sight[np.arange(a.n_cells), a.move[:, action]].all()


def test_rules2_attack_is_sight_within_attack_range():
    a = build_arena(load_map("icra2019"))
    assert np.array_equal(a.attack, a.sight & (a.dist <= 6.0))
    assert np.array_equal(a.vision, a.sight & (a.dist <= 32.0))
    assert np.array_equal(a.attack, a.attack.T)


def test_rules2_distance_is_between_centres():
    a = make_arena("....\n....")
    assert a.dist[a.cell_id[0, 0], a.cell_id[1, 3]] == np.hypot(3, 1)


def test_rules2_icra2019_sight_matches_exact_brute_force_sample():
    a = build_arena(load_map("icra2019"))
    rng = np.random.default_rng(7)
    for i, j in rng.integers(0, a.n_cells, size=(300, 2)):
        assert a.sight[i, j] == brute_sight(a.spec.walls, a.cells[i], a.cells[j])


layouts = st.integers(3, 7).flatmap(
    lambda w: st.lists(
        st.lists(st.sampled_from(".....#"), min_size=w, max_size=w).map("".join),
        min_size=3,
        max_size=6,
    )
)


def arena_or_none(rows: list[str]) -> Arena | None:
    body = "".join(f"  {r}\n" for r in rows)
    try:
        return Arena(parse_map(f"name: p\nlayout: |\n{body}".encode(), "p.yaml"))
    except Exception:
        return None  # disconnected or too small: not a map


@settings(max_examples=60, deadline=None)
@given(layouts)
def test_rules2_sight_is_symmetric_and_exact_on_random_maps(rows):
    a = arena_or_none(rows)
    assume(a is not None)
    assert np.array_equal(a.sight, a.sight.T)
    for i in range(a.n_cells):
        for j in range(i, a.n_cells):
            assert a.sight[i, j] == brute_sight(a.spec.walls, a.cells[i], a.cells[j])
