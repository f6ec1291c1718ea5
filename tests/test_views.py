"""What a learner observes (docs/rules.md section 11): the positions, tactical and grid views,
checked against the engine's own move rule, an independent path search and the attack table,
and carried by every environment, the DQN trainer and its checkpoints, and sb3 models."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arena_cli.engine.lockstep import Lockstep, resolve_moves
from arena_cli.engine.prepare import read_map
from arena_cli.learn.dqn.features import agents, obs_dim
from arena_cli.learn.episodes import features, views
from arena_cli.learn.views import HORIZON, POSITIONS, TACTICAL_SIZE, View, ViewKind, robot_views
from tests.conftest import cells, make_arena

ICRA = read_map("icra2019").arena()
GEN = read_map("gen:1000").arena()


def bfs(arena, start: int) -> dict[int, int]:
    """Steps from `start` to every free cell, 4-connected, walls blocking: not the arena's."""
    free = {tuple(xy): i for i, xy in enumerate(arena.cells.tolist())}
    steps, todo = {start: 0}, deque([start])
    while todo:
        c = todo.popleft()
        x, y = arena.cells[c]
        for dx, dy in ((0, -1), (0, 1), (-1, 0), (1, 0)):
            n = free.get((int(x + dx), int(y + dy)))
            if n is not None and n not in steps:
                steps[n] = steps[c] + 1
                todo.append(n)
    return steps


def four_cells(arena, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).choice(arena.n_cells, size=4, replace=False)


@pytest.mark.parametrize(
    "text,kind,size",
    [
        ("positions", "positions", 0),
        ("tactical", "tactical", 0),
        ("grid", "grid", 11),
        ("grid:5", "grid", 5),
    ],
)
def test_rules11_a_view_is_named_and_read_back(text, kind, size):
    view = View.parse(text)
    assert (view.kind, view.size) == (ViewKind(kind), size)
    assert View.parse(str(view)) == view


@pytest.mark.parametrize(
    "text,needle",
    [
        ("pixels", "must be one of positions, tactical, grid"),
        ("grid:4", "odd K from 3"),
        ("grid:1", "odd K"),
        ("grid:x", "odd K"),
        ("tactical:3", "takes no option"),
    ],
)
def test_rules11_a_bad_view_is_one_line(text, needle):
    with pytest.raises(ValueError, match=needle):
        View.parse(text)


def test_rules11_the_positions_view_is_the_8_numbers_of_the_episodes():
    batch = Lockstep(ICRA, np.stack([four_cells(ICRA, s) for s in range(20)]), max_steps=10)
    from arena_cli.base.codes import Team

    for team in Team:
        own, enemies = batch.cells[:, team.robots], batch.cells[:, team.other.robots]
        assert np.array_equal(robot_views(POSITIONS, ICRA, own, enemies), features(batch, team))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10**6), generated=st.booleans())
def test_rules11_the_tactical_view_follows_the_move_rule_the_paths_and_the_attack_table(
    seed, generated
):
    arena = GEN if generated else ICRA
    state = four_cells(arena, seed)
    own, enemies = state[None, :2], state[None, 2:]
    x = robot_views(View(ViewKind.TACTICAL), arena, own, enemies)
    assert x.shape == (1, 2, TACTICAL_SIZE) and x.dtype == np.float32
    assert x.min() >= 0 and x.max() <= 1
    far = {e: bfs(arena, int(e)) for e in state[2:]}
    for robot in range(2):
        for move in range(5):
            # the engine's move rule, this robot alone moving (the others stand)
            actions = np.zeros((1, 4), dtype=np.int64)
            actions[0, robot] = move
            after = int(resolve_moves(arena.move, state[None], actions)[0, robot])
            if arena.move[state[robot], move] in state[np.arange(4) != robot]:
                continue  # into a robot: the view reads the map alone (walls)
            assert after == arena.move[state[robot], move]
            block = x[0, robot, 4 * move : 4 * move + 4]
            for j, e in enumerate(state[2:]):
                steps = far[int(e)][after]
                assert block[j] == pytest.approx(min(steps, HORIZON) / HORIZON)
                assert block[2 + j] == float(arena.attack[after, e])
        ally = state[1 - robot]
        rest = x[0, robot, 20:]
        assert rest[:2].tolist() == [float(arena.attack[ally, e]) for e in state[2:]]
        assert rest[2:4].tolist() == [1.0, 1.0]  # both located
        seen = [float(arena.vision[state[:2], e].any()) for e in state[2:]]
        assert rest[4:6].tolist() == seen


def nearest_free(arena, start: int, free: set[int]) -> float:
    """The view's number for the free cells `free` from `start`: steps / 64, capped at 1."""
    steps = [n for c, n in bfs(arena, start).items() if c in free]
    return min(min(steps, default=HORIZON), HORIZON) / HORIZON


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), generated=st.booleans())
def test_rules11_the_free_distances_lead_to_cells_that_attack_one_enemy_and_not_the_other(
    seed, generated
):
    arena = GEN if generated else ICRA
    state = four_cells(arena, seed)
    x = robot_views(View(ViewKind.TACTICAL), arena, state[None, :2], state[None, 2:])
    e1, e2 = (int(e) for e in state[2:])
    cells = range(arena.n_cells)
    free = [
        {c for c in cells if arena.attack[c, e] and not arena.attack[c, o] and c not in (e1, e2)}
        for e, o in ((e1, e2), (e2, e1))
    ]
    for robot in range(2):
        numbers = x[0, robot, 26:].reshape(5, 2)
        for move in range(5):
            after = int(arena.move[state[robot], move])
            for j in range(2):
                assert numbers[move, j] == pytest.approx(nearest_free(arena, after, free[j]))


def test_rules11_an_enemy_never_located_is_far_and_attacked_by_no_move():
    state = four_cells(ICRA, 3)
    known = np.array([[True, False]])
    x = robot_views(
        View(ViewKind.TACTICAL),
        ICRA,
        state[None, :2],
        state[None, 2:],
        known,
        np.array([[False, False]]),
    )
    per_move = x[0, :, :20].reshape(2, 5, 4)
    assert (per_move[:, :, 1] == 1).all() and (per_move[:, :, 3] == 0).all()
    assert x[0, 0, 20:].tolist()[1:4:2] == [0.0, 0.0]  # no ally attack, not located
    free = x[0, :, 26:].reshape(2, 5, 2)
    assert (free[:, :, 1] == 1).all()  # no free cell of an enemy never located
    e1 = int(state[2])  # and with its partner unknown, every cell attacking enemy 1 is free
    attacks = {c for c in range(ICRA.n_cells) if ICRA.attack[c, e1] and c != e1}
    for robot in range(2):
        for move in range(5):
            after = int(ICRA.move[state[robot], move])
            assert free[robot, move, 0] == pytest.approx(nearest_free(ICRA, after, attacks))


def test_rules11_a_located_enemy_on_the_unknown_ones_placeholder_cell_is_still_not_free():
    # regression: the unknown enemy's placeholder (the centre cell) wrote "free" over the
    # located enemy standing on that same cell, so a move onto it read 0 steps
    centre = ICRA.centre_cell
    down = ICRA.move[:, 2] == centre  # a cell whose move down leads onto the centre
    robot = int(np.flatnonzero(down & (np.arange(ICRA.n_cells) != centre))[0])
    x = robot_views(
        View(ViewKind.TACTICAL),
        ICRA,
        np.array([[robot, 0]]),
        np.array([[centre, centre]]),
        np.array([[True, False]]),
    )
    attacks = {c for c in range(ICRA.n_cells) if ICRA.attack[c, centre] and c != centre}
    expect = nearest_free(ICRA, centre, attacks)
    assert expect > 0 and x[0, 0, 26 + 2 * 2] == pytest.approx(expect)


def test_rules11_the_grid_view_is_the_window_of_walls_and_robots_around_each_robot():
    arena = make_arena(
        """
        ......
        .##...
        ......
        """
    )
    own, enemies = cells(arena, (0, 0), (3, 2)), cells(arena, (2, 0), (5, 2))
    x = robot_views(
        View.parse("grid:7"), arena, own[None], enemies[None], np.array([[True, False]])
    )
    assert x.shape == (1, 2, 3, 7, 7)
    first = x[0, 0]  # robot 1 at (0, 0): window rows y - 3 .. y + 3, columns x - 3 .. x + 3
    for i in range(7):
        for j in range(7):
            mx, my = j - 3, i - 3
            wall = not (0 <= mx < 6 and 0 <= my < 3) or arena.spec.walls[my, mx]
            assert first[0, i, j] == float(wall), (i, j)
    assert np.argwhere(first[1]).tolist() == [[5, 6]]  # the ally at (3, 2)
    assert np.argwhere(first[2]).tolist() == [[3, 5]]  # enemy 1 at (2, 0); enemy 2 unknown
    second = x[0, 1]  # robot 2 at (3, 2)
    assert np.argwhere(second[1]).tolist() == [[1, 0]]  # the ally at (0, 0)
    assert np.argwhere(second[2]).tolist() == [[1, 2]]  # enemy 1; enemy 2 (5, 2) unknown
    # the map's (x, y) is row y + 1, column x here: walls at (1, 1), (2, 1), not (0, 1)
    assert second[0, 2, 1] == second[0, 2, 2] == 1.0 and second[0, 2, 0] == 0.0


def test_rules11_views_under_partial_observability_use_what_the_team_knows():
    from arena_cli.base.codes import Team

    spawns = np.stack([four_cells(ICRA, s) for s in range(30)])
    batch = Lockstep(ICRA, spawns, max_steps=10, observability="fused")
    tactical = views(batch, Team.BLUE, View(ViewKind.TACTICAL))
    obs = batch.observe(Team.BLUE)
    expect = robot_views(
        View(ViewKind.TACTICAL),
        ICRA,
        obs.own_cells,
        obs.enemy_cells,
        obs.enemy_known,
        obs.enemy_visible,
    )
    assert np.array_equal(tactical, expect)
    assert not obs.enemy_known.all()  # the case is tested: some enemy is not yet located


@pytest.mark.parametrize(
    "model,view,dim",
    [
        ("model1", "positions", 8),
        ("model2", "positions", 8),
        ("model1", "tactical", TACTICAL_SIZE),
        ("model2", "tactical", 2 * TACTICAL_SIZE),
        ("model3", "grid:5", 75),
        ("model2", "grid:5", 150),
    ],
)
def test_rules11_a_dqn_agent_sees_its_robots_view_or_the_teams(model, view, dim):
    v = View.parse(view)
    assert obs_dim(model, v) == dim
    x = robot_views(v, ICRA, np.array([[0, 1]]), np.array([[50, 60]]))
    assert agents(x, model, v).shape[-1] == dim


@pytest.mark.parametrize("observation", ["tactical", "grid:7"])
def test_rules11_the_envs_pass_their_checks_with_every_view(observation):
    pytest.importorskip("pettingzoo")
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import parallel_api_test

    from arena_cli.learn.envs import parallel_env
    from arena_cli.learn.envs.team import TeamEnv

    env = TeamEnv(opponent="scripted:focus", observation=observation)
    check_env(env)
    assert env.observation_space.shape == View.parse(observation).team_shape
    parallel_api_test(parallel_env(observation=observation, observability="fused"), num_cycles=50)


def test_rules11_the_vector_env_gives_each_row_the_single_envs_view():
    gymnasium = pytest.importorskip("gymnasium")
    import arena_cli.learn.envs  # noqa: F401 - registers arena/Team-v0
    from arena_cli.learn.envs.team import TeamEnv

    envs = gymnasium.make_vec(
        "arena/Team-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        opponent="scripted:chase",
        observation="tactical",
    )
    obs, _ = envs.reset(seed=5)
    singles = [TeamEnv(opponent="scripted:chase", observation="tactical") for _ in range(3)]
    first = [env.reset(seed=5 + i)[0] for i, env in enumerate(singles)]
    assert obs.shape == (3, 2 * TACTICAL_SIZE)
    assert np.array_equal(obs, np.stack(first))
    for _ in range(5):
        actions = np.array([[1, 4], [2, 3], [0, 0]])
        obs, *_ = envs.step(actions)
        step = [env.step(a)[0] for env, a in zip(singles, actions, strict=True)]
        assert np.array_equal(obs, np.stack(step))


@pytest.mark.filterwarnings("ignore:The old environment creation API")
def test_rules11_an_sb3_model_on_the_tactical_view_plays_with_the_view_its_space_names(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from arena_cli.engine.lockstep import play_batch
    from arena_cli.engine.registry import make_policy
    from arena_cli.learn.envs.sb3 import SB3VecEnv

    env = SB3VecEnv(8, opponent="stop", reward="win", seed=0, observation="tactical")
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=16,
        batch_size=64,
        n_epochs=1,
        seed=0,
        policy_kwargs={"net_arch": [16]},
    )
    model.learn(total_timesteps=128)
    model.save(tmp_path / "ppo.zip")
    policy = make_policy(f"sb3:{tmp_path / 'ppo.zip'}")
    assert policy.view == View(ViewKind.TACTICAL)
    result = play_batch(ICRA, policy, make_policy("stop"), [1, 2, 3])
    assert len(result.outcome) == 3
    # the policy's actions are the model's on the env's own observation
    env = SB3VecEnv(1, opponent="stop", seed=7, observation="tactical")
    x = env.reset()
    expect, _ = model.predict(x, deterministic=True)
    policy.reset(env.episodes.arena, "blue", [np.random.default_rng(0)])
    got = policy.act(env.episodes.batch.observe("blue"))
    assert got.tolist() == np.asarray(expect).reshape(1, 2).tolist()


SMALL = "name: small\nattack_range: 2.0\nmax_steps: 40\nlayout: |\n" + "".join(
    f"  {row}\n" for row in ["........", "...##...", "........", "........", "........"]
)


def test_rules11_a_dqn_trained_on_a_view_records_it_and_plays_it_back(tmp_path):
    import json

    import torch

    from arena_cli.learn.dqn import checkpoint
    from tests.helpers import invoke, one_error_line, small_run

    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    out = tmp_path / "m.pt"
    base = [
        "train",
        "--map",
        str(small),
        "--envs",
        "8",
        "--learning-starts",
        "100",
        "--log-every",
        "400",
        "--hidden",
        "16",
        "--eval-matches",
        "4",
        "--quiet",
    ]
    done = invoke(
        *base, "--steps", "400", "--observation", "tactical", "--model", "model2", "--out", str(out)
    )
    assert done.exit_code == 0, done.output
    meta, network, _ = checkpoint.load(out)
    assert meta["observation"] == "tactical" and meta["obs_dim"] == 2 * TACTICAL_SIZE
    assert "path steps" in meta["obs_layout"]
    run = tmp_path / "run"
    played = small_run(run, f"dqn:{out}", "stop", "--map", str(small), "--matches", "6")
    assert played.exit_code == 0, played.output
    assert len(json.loads((run / "run.json").read_text())["policies"]["blue"]["sha256"]) == 64
    other = invoke(
        *base,
        "--steps",
        "800",
        "--observation",
        "grid:5",
        "--model",
        "model2",
        "--resume",
        str(out),
        "--out",
        str(tmp_path / "n.pt"),
    )
    assert "trained with --observation tactical" in one_error_line(other)
    # a checkpoint whose metadata names another view than its weights were shaped for
    data = torch.load(out, weights_only=True)
    data["meta"]["observation"] = "grid:5"
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(Exception, match="obs_dim 150, its observation's"):
        checkpoint.load(tmp_path / "bad.pt")
    data["meta"]["observation"] = "pixels"
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(Exception, match="metadata's observation must be one of"):
        checkpoint.load(tmp_path / "bad.pt")
    bad = invoke(
        *base, "--steps", "400", "--observation", "grid:4", "--out", str(tmp_path / "x.pt")
    )
    assert "--observation grid:K needs an odd K" in one_error_line(bad)
