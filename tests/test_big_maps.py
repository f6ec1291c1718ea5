"""Every map the limits accept is playable (docs/rules.md section 8): the tables astar builds
in its reset (`Arena.goal_path`) and in its first step (`Arena.attack_in_one`) are quick on
large maps, and equal to their definitions."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.world import arena as arena_module
from arena_cli.world.arena import Arena
from arena_cli.world.mapfile import load_map, parse_map

runner = CliRunner()


def open_map(width: int, height: int, **keys) -> bytes:
    extra = "".join(f"{k}: {v}\n" for k, v in keys.items())
    rows = "".join(f"  {'.' * width}\n" for _ in range(height))
    return f"name: open{width}x{height}\n{extra}layout: |\n{rows}".encode()


def path_by_definition(arena: Arena) -> np.ndarray:
    """[a, b]: the fewest 4-connected moves from a to b, one plain breadth-first search each."""
    big = np.iinfo(np.int32).max
    out = np.full((arena.n_cells, arena.n_cells), big, dtype=np.int32)
    for source in range(arena.n_cells):
        steps = {source: 0}
        queue = deque([source])
        while queue:
            cell = queue.popleft()
            for m in arena.neighbours[cell]:
                if m not in steps:
                    steps[m] = steps[cell] + 1
                    queue.append(m)
        out[source, list(steps)] = list(steps.values())
    return out


def goal_path_by_definition(arena: Arena) -> np.ndarray:
    """[s, c]: the fewest steps from c to a cell other than s that attacks s."""
    goals = arena.attack.copy()
    np.fill_diagonal(goals, False)
    out = np.full((arena.n_cells, arena.n_cells), np.iinfo(np.int32).max, dtype=np.int32)
    for s in range(arena.n_cells):
        g = np.flatnonzero(goals[s])
        if len(g):
            out[s] = arena.path[:, g].min(axis=1)
    return out


def attack_in_one_by_definition(arena: Arena) -> np.ndarray:
    """[c, e]: some move of a robot on c (or staying) and some of one on e lead to an attack."""
    out = np.zeros((arena.n_cells, arena.n_cells), dtype=bool)
    for a in range(arena.move.shape[1]):
        for b in range(arena.move.shape[1]):
            out |= arena.attack[arena.move[:, a]][:, arena.move[:, b]]
    return out


def search_in(monkeypatch, way: str) -> None:
    """Force path and goal_path through one way: numpy's search, or scipy's (as on large maps
    of a long diameter), and there the multi-source search for every goal set."""
    if way == "numpy":
        monkeypatch.setattr(arena_module, "_NUMPY_CELLS", 10**9)
    else:
        monkeypatch.setattr(arena_module, "_NUMPY_CELLS", 0)
        monkeypatch.setattr(arena_module, "_NUMPY_STEPS", -1)
    if way == "scipy, every goal set searched":
        monkeypatch.setattr(arena_module, "_GOAL_ROWS", 0)


WAYS = ["numpy", "scipy", "scipy, every goal set searched"]


@pytest.mark.parametrize("way", WAYS)
@pytest.mark.parametrize(
    "source", ["maze", "icra2019", "pillars", "wide range", "no goal in range"]
)
def test_the_tables_equal_their_definitions(monkeypatch, way, source):
    search_in(monkeypatch, way)
    if source == "wide range":  # goal sets of hundreds of cells: the multi-source search
        spec = parse_map(open_map(30, 20, attack_range=40), "wide.yaml")
    elif source == "no goal in range":
        spec = parse_map(open_map(6, 6, attack_range=0.5), "tiny.yaml")
    else:
        spec = load_map(source)
    arena = Arena(spec)
    assert arena._search_in_numpy == (way == "numpy")
    assert np.array_equal(arena.path, path_by_definition(arena))
    assert np.array_equal(arena.goal_path, goal_path_by_definition(arena))
    assert np.array_equal(arena.attack_in_one, attack_in_one_by_definition(arena))
    assert arena.path.dtype == arena.goal_path.dtype == np.int32


def test_small_maps_and_short_diameters_are_searched_in_numpy():
    """Every shipped map, without importing scipy; a large map of a long diameter, in scipy."""
    for name in ("icra2019", "maze", "pillars", "open"):
        assert Arena(load_map(name))._search_in_numpy, name
    assert Arena(parse_map(open_map(40, 30), "open.yaml"))._search_in_numpy  # 1,200 cells, 68
    assert not Arena(parse_map(open_map(400, 3), "strip.yaml"))._search_in_numpy  # 401 steps


def test_astar_plays_a_large_map_well_within_its_policy_timeout(tmp_path):
    """3,600 free cells under a 10 s --policy-timeout: astar's reset and first step took 36 s
    and 11 s before (their cost grows with the cube of the cells and more); 2 s now. The
    largest legal map (8,192 free cells) takes about 10 s, under the default 60 s."""
    path = tmp_path / "big.yaml"
    path.write_bytes(open_map(60, 60))
    out = tmp_path / "o"
    args = ["run", "--blue", "astar", "--red", "stop", "--rounds", "1", "--matches", "2"]
    result = runner.invoke(
        app, [*args, "--map", str(path), "--policy-timeout", "10", "--out", str(out), "--quiet"]
    )
    assert result.exit_code == 0, result.output
    assert (out / "summary.csv").is_file()
