"""Arena.path and Arena.goal_path come out the same from numpy's search (small maps, short
diameters) and from scipy's (large maps of a long diameter), to the bit: on random small maps,
connected ones (every map that loads) and, built around the loader, cut-up ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.ndimage import label

from arena_cli.base.readonly import read_only
from arena_cli.world.arena import UNREACHABLE, Arena
from arena_cli.world.mapfile import parse_map
from tests.test_big_maps import WAYS, search_in

RANGES = [0.5, 1.0, 1.5, 3.0, 6.0, 40.0]  # 0.5: no goal set at all; 40: goal sets of every cell


@st.composite
def grids(draw) -> np.ndarray:
    """Walls of a random grid of up to 12 x 12 cells, from none to most of them."""
    w, h = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    density = draw(st.integers(0, 4))
    cells = draw(st.lists(st.integers(0, 7), min_size=w * h, max_size=w * h))
    return np.array(cells).reshape(h, w) < density


def connected(walls: np.ndarray) -> np.ndarray:
    """The walls, and as walls every free cell outside the first free cell's region."""
    labels, count = label(~walls)
    assume(count > 0)
    return labels != labels[~walls][0]


def tables(spec, way: str) -> tuple[np.ndarray, np.ndarray]:
    with pytest.MonkeyPatch.context() as patch:
        search_in(patch, way)
        arena = Arena(spec)
        assert arena._search_in_numpy == (way == "numpy")
        return arena.path, arena.goal_path


def assert_every_way_agrees(spec) -> np.ndarray:
    (path, goal), *others = [tables(spec, way) for way in WAYS]
    for other_path, other_goal in others:
        assert other_path.dtype == other_goal.dtype == path.dtype == goal.dtype == np.int32
        assert np.array_equal(path, other_path)
        assert np.array_equal(goal, other_goal)
    assert np.array_equal(path, path.T)
    return path


@settings(max_examples=80, deadline=None)
@given(grids(), st.sampled_from(RANGES))
def test_numpy_and_scipy_agree_on_random_connected_maps(walls, attack_range):
    walls = connected(walls)
    assume((~walls).sum() >= 4)
    rows = "".join("  " + "".join("#" if w else "." for w in row) + "\n" for row in walls)
    spec = parse_map(f"name: r\nattack_range: {attack_range}\nlayout: |\n{rows}".encode(), "r")
    path = assert_every_way_agrees(spec)
    assert (path != UNREACHABLE).all()


@settings(max_examples=60, deadline=None)
@given(grids(), st.sampled_from(RANGES))
def test_numpy_and_scipy_agree_on_cells_that_no_path_joins(walls, attack_range):
    """The loader refuses such maps; the tables still say UNREACHABLE alike, both ways."""
    assume((~walls).any())
    base = parse_map(b"name: b\nlayout: |\n  ....\n", "b")
    spec = dataclasses.replace(base, walls=read_only(walls), attack_range=attack_range)
    path = assert_every_way_agrees(spec)
    _, count = label(~walls)
    assert (path == UNREACHABLE).any() == (count > 1)
