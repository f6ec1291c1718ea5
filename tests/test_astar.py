"""The variant A* policy: goal cells, plan lengths, the hare's danger zone, determinism."""

from __future__ import annotations

import heapq
from collections import deque

import numpy as np
import pytest
from arena_cli.policies.astar import AStarPolicy, plan
from arena_cli.policies.scripted import RandomPolicy, ScriptedPolicy, StopPolicy
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from arena_cli.base.errors import SpecError
from arena_cli.cli.app import app
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.policy import Observation
from arena_cli.world.arena import build_arena
from arena_cli.world.goals import choose_stag
from arena_cli.world.mapfile import load_map, shipped_maps

runner = CliRunner()
MAPS = {name: build_arena(load_map(name)) for name in shipped_maps()}


def bfs(arena, start, passable):
    """Independent breadth-first distances over 4-neighbours, walls and `passable` honoured."""
    dist = {start: 0}
    queue = deque([start])
    while queue:
        c = queue.popleft()
        x, y = arena.cells[c]
        for dx, dy in ((0, -1), (0, 1), (-1, 0), (1, 0)):
            nx, ny = x + dx, y + dy
            if 0 <= nx < arena.width and 0 <= ny < arena.height:
                n = int(arena.cell_id[ny, nx])
                if n >= 0 and n not in dist and passable(n):
                    dist[n] = dist[c] + 1
                    queue.append(n)
    return dist


def goal_cells(arena, stag, hare):
    return {g for g in np.flatnonzero(arena.attack[stag]).tolist() if g not in (stag, hare)}


def positions(arena, seed, k=3):
    rng = np.random.default_rng(seed)
    return [int(c) for c in rng.choice(arena.n_cells, size=k, replace=False)]


@pytest.mark.parametrize("name", sorted(MAPS))
def test_safe0_plan_length_is_the_bfs_distance_to_the_goal_set(name):
    arena = MAPS[name]
    for seed in range(40):
        start, stag, hare = positions(arena, seed)
        goals = goal_cells(arena, stag, hare)
        dist = bfs(arena, start, lambda c, s=stag, h=hare: c not in (s, h))
        expected = min((dist[g] for g in goals if g in dist), default=None)
        path = plan(arena, start, stag, hare, safe=0)
        if start in goals:
            assert path == [start]
            continue
        assert len(path) - 1 == expected
        assert path[-1] in goals
        for a, b in zip(path, path[1:], strict=False):
            assert arena.path[a, b] == 1  # one step at a time, onto free cells


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from(sorted(MAPS)), st.floats(1.0, 9.0))
def test_safe_path_avoids_the_danger_zone_when_a_way_around_exists(seed, name, safe):
    arena = MAPS[name]
    start, stag, hare = positions(arena, seed)
    danger = arena.dist[hare] < safe
    path = plan(arena, start, stag, hare, safe=safe)
    goals = goal_cells(arena, stag, hare)
    around = bfs(arena, start, lambda c: not danger[c] and c not in (stag, hare))
    safe_goals = [g for g in goals if g in around and not danger[g]]
    if start in goals:
        assert path == [start]
    elif safe_goals:
        assert not any(danger[c] for c in path[1:])
        assert len(path) - 1 == min(around[g] for g in safe_goals)  # and it is the shortest
    else:
        assert len(path) > 1 and path[-1] in goals  # no way around: the cheapest, not a freeze


def lexicographic_cost_to_go(arena, stag, hare, safe, blocked):
    """Independent Dijkstra backwards from the goal set: cost 1 a step plus a big penalty."""
    penalty = arena.n_cells + 1
    danger = arena.dist[hare] < safe if safe > 0 else np.zeros(arena.n_cells, bool)
    hard = {stag, hare, *blocked}
    cost = {g: 0 for g in goal_cells(arena, stag, hare) if g not in hard}
    heap = [(0, g) for g in cost]
    while heap:
        c, cell = heapq.heappop(heap)
        if c > cost[cell]:
            continue
        enter = 1 + (penalty if danger[cell] else 0)  # cost of stepping onto `cell`
        for n in set(arena.move[cell, 1:].tolist()) - {cell}:
            if n in hard:
                continue
            if c + enter < cost.get(n, 1 << 60):
                cost[n] = c + enter
                heapq.heappush(heap, (c + enter, n))
    return cost, danger, penalty


@pytest.mark.parametrize("safe", [0.0, 4.0, 7.0])
def test_batched_steps_are_first_steps_of_optimal_plans(safe):
    arena = MAPS["icra2019"]
    rng = np.random.default_rng(int(safe * 10))
    n = 200
    picks = np.stack([rng.choice(arena.n_cells, size=4, replace=False) for _ in range(n)])
    policy = AStarPolicy(f"safe={safe},look=0")  # the plan itself; tactics overrule it near contact
    policy.reset(arena, "blue", [None] * n)
    obs = Observation(0, "blue", picks[:, :2], picks[:, 2:], np.ones(n, bool), arena)
    actions = policy.act(obs)
    index = choose_stag(arena, picks[:, :2], picks[:, 2:])
    for row in range(n):
        stag, hare = picks[row, 2 + index[row]], picks[row, 3 - index[row]]
        start = picks[row, 0]
        cost, danger, penalty = lexicographic_cost_to_go(arena, stag, hare, safe, ())
        nxt = arena.move[start, actions[row, 0]]
        if cost.get(start) == 0:
            assert nxt == start  # holds a goal cell
            continue
        if start not in cost:
            continue
        step = 1 + (penalty if danger[nxt] else 0)
        assert nxt != start and cost[nxt] + step == cost[start], row


def test_robots_never_plan_into_each_others_next_cell():
    arena = MAPS["open"]
    rng = np.random.default_rng(3)
    n = 300
    picks = np.stack([rng.choice(arena.n_cells, size=4, replace=False) for _ in range(n)])
    policy = AStarPolicy()
    policy.reset(arena, "blue", [None] * n)
    obs = Observation(0, "blue", picks[:, :2], picks[:, 2:], np.ones(n, bool), arena)
    actions = policy.act(obs)
    first = arena.move[picks[:, 0], actions[:, 0]]
    second = arena.move[picks[:, 1], actions[:, 1]]
    assert (first != second).all()


def test_the_stag_is_the_enemy_the_slower_robot_reaches_first():
    arena = MAPS["open"]
    c = arena.cell_id
    own = np.array([[c[10, 0], c[10, 2]]])
    near, far = c[10, 9], c[10, 30]
    assert choose_stag(arena, own, np.array([[far, near]]))[0] == 1
    assert choose_stag(arena, own, np.array([[near, far]]))[0] == 0
    tie = np.array([[c[2, 1], c[18, 1]]])  # both 8 rows from row 10: a tie goes to enemy 1
    assert choose_stag(arena, np.array([[c[10, 1], c[10, 1]]]), tie)[0] == 0


@pytest.mark.parametrize(
    "spec", ["astar:safe=-1", "astar:stag=biggest", "astar:fast=1", "astar:safe", "astar:safe=x"]
)
def test_bad_options_give_one_clear_line(spec):
    with pytest.raises(SpecError) as info:
        AStarPolicy(spec.partition(":")[2])
    assert "astar" in str(info.value) and "\n" not in str(info.value)


def test_astar_beats_static_enemies_and_is_deterministic():
    arena = MAPS["icra2019"]
    seeds = list(range(60))
    for red in (StopPolicy(), RandomPolicy(), ScriptedPolicy("focus")):
        one = play_batch(arena, AStarPolicy(), red, seeds, trace=True)
        two = play_batch(arena, AStarPolicy(), red, seeds, trace=True)
        assert np.array_equal(one.trace, two.trace)
        assert np.array_equal(one.outcome, two.outcome)
    vs_stop = play_batch(arena, AStarPolicy(), StopPolicy(), seeds)
    assert vs_stop.blue_success.mean() >= 0.85


@pytest.mark.parametrize("rule", ["reach", "isolated", "nearest"])
def test_every_stag_rule_plays(rule):
    arena = MAPS["icra2019"]
    result = play_batch(arena, AStarPolicy(f"stag={rule},safe=5"), StopPolicy(), list(range(20)))
    assert result.blue_success.mean() > 0.5


def test_plot_paths_writes_png_and_csv(tmp_path):
    out = tmp_path / "paths.png"
    result = runner.invoke(
        app,
        [
            "plot-paths",
            "--blue",
            "astar",
            "--blue",
            "astar:safe=0",
            "--red",
            "stop",
            "--seed",
            "30",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = csv_rows(out.with_suffix(".csv"))
    assert set(rows[0]) == {"policy", "robot", "step", "x", "y"}
    assert {r["policy"] for r in rows} == {"astar", "astar:safe=0"}
    assert {r["robot"] for r in rows} == {"blue1", "blue2", "red1", "red2"}
    spawn = {(r["policy"], r["robot"]): (r["x"], r["y"]) for r in rows if r["step"] == "0"}
    assert spawn[("astar", "blue1")] == spawn[("astar:safe=0", "blue1")]


def test_plot_paths_from_a_given_spawn(tmp_path):
    out = tmp_path / "p.png"
    spawn = "0,0 1,0 30,18 31,19"
    result = runner.invoke(
        app, ["plot-paths", "--blue", "astar", "--spawn", spawn, "--steps", "5", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    rows = csv_rows(out.with_suffix(".csv"))
    assert max(int(r["step"]) for r in rows) <= 5
    assert [(r["x"], r["y"]) for r in rows if r["step"] == "0" and r["robot"] == "red2"] == [
        ("31", "19")
    ]


def csv_rows(path):
    import csv

    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.parametrize(
    "spawn,needle",
    [
        ("0,0 1,0 30,18", "four cells"),
        ("13,16 1,0 30,18 31,19", "wall"),
        ("0,0 0,0 30,18 31,19", "one cell"),
        ("0,0 1,0 30,18 32,19", "outside"),
        ("0,0 1,0 2,0 31,19", "2 vs 1"),
    ],
)
def test_plot_paths_bad_spawns_give_one_line(tmp_path, spawn, needle):
    result = runner.invoke(
        app, ["plot-paths", "--blue", "astar", "--spawn", spawn, "--out", str(tmp_path / "p.png")]
    )
    assert result.exit_code == 2, result.output
    lines = [x for x in result.output.splitlines() if x.strip()]
    assert len(lines) == 1 and needle in lines[0]
    assert not (tmp_path / "p.png").exists()


def test_a_holding_robot_makes_room_in_a_dead_end_corridor():
    # both blue robots must enter a one-cell-wide corridor to see the reds at its mouth;
    # the first one in holds a goal cell and would block its ally for ever
    from tests.conftest import make_arena

    arena = make_arena(
        """
        bb#......#......
        ..#.####.#.####.
        ..#.#....#....#.
        ....#.######.##.
        ##.##........#rr
    """,
        attack_range=3.0,
        vision_range=8.0,
    )
    result = play_batch(arena, AStarPolicy(), StopPolicy(), list(range(4)), max_steps=120)
    assert result.blue_success.all() and (result.steps < 120).all()
