"""Standard environments (docs/rules.md section 11): PettingZoo's and Gymnasium's own
conformance checks, SB3's, and equality with arena's own matches."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")
pytest.importorskip("stable_baselines3")

from arena_cli.base.seeds import match_seed, match_sequences  # noqa: E402
from arena_cli.engine.lockstep import play_batch  # noqa: E402
from arena_cli.engine.prepare import read_map  # noqa: E402
from arena_cli.engine.registry import make_policy  # noqa: E402
from arena_cli.learn.envs import parallel_env  # noqa: E402

ARENA = read_map("icra2019").arena()


@pytest.mark.filterwarnings("ignore:The old environment creation API")
def test_rules11_pettingzoo_parallel_api_test_passes():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(parallel_env(), num_cycles=300)
    parallel_api_test(parallel_env(observability="fused", reward="win"), num_cycles=100)


def test_rules11_pettingzoo_parallel_seed_test_passes():
    from pettingzoo.test import parallel_seed_test

    parallel_seed_test(lambda: parallel_env(reward="r1"))


def test_rules11_gymnasium_check_env_passes_on_team_v0():
    from gymnasium.utils.env_checker import check_env

    for kwargs in ({}, {"team": "red", "opponent": "astar"}, {"actions": "joint"}):
        check_env(gymnasium.make("arena/Team-v0", **kwargs).unwrapped, skip_render_check=False)


def test_rules11_stable_baselines3_check_env_passes():
    from stable_baselines3.common.env_checker import check_env

    from arena_cli.learn.envs.team import TeamEnv

    check_env(TeamEnv(opponent="scripted:focus"), warn=True)


def _arena_match(blue: str, red: str, seed: int) -> np.ndarray:
    result = play_batch(ARENA, make_policy(blue), make_policy(red), [seed], trace=True)
    return result.positions(ARENA, 0)


@pytest.mark.parametrize("blue,red", [("astar", "scripted:focus"), ("random", "astar")])
def test_rules11_a_parallel_env_episode_with_arena_policies_is_the_arena_match(blue, red):
    seed = match_seed(7, 2, 5)
    env = parallel_env()
    _, infos = env.reset(seed=seed)
    policies = {"blue": make_policy(blue), "red": make_policy(red)}
    seqs = match_sequences(seed)
    for k, (team, policy) in enumerate(policies.items()):
        policy.reset(ARENA, team, [np.random.default_rng(seqs[k + 1])])
    seen = [infos["blue_0"]["positions"]]
    while env.agents:
        acts = {team: p.act(env.arena_observation(team))[0] for team, p in policies.items()}
        actions = {
            "blue_0": acts["blue"][0],
            "blue_1": acts["blue"][1],
            "red_0": acts["red"][0],
            "red_1": acts["red"][1],
        }
        _, _, _, _, infos = env.step(actions)
        seen.append(infos["blue_0"]["positions"])
    assert np.array_equal(np.array(seen), _arena_match(blue, red, seed))


def test_rules11_a_team_env_episode_is_the_arena_match():
    seed = match_seed(3, 0, 11)
    env = gymnasium.make("arena/Team-v0", opponent="scripted:focus").unwrapped
    _, info = env.reset(seed=seed)
    blue = make_policy("astar")
    blue.reset(ARENA, "blue", [np.random.default_rng(match_sequences(seed)[1])])
    seen, done = [info["positions"]], False
    while not done:
        _, _, term, trunc, info = env.step(blue.act(env.arena_observation())[0])
        seen.append(info["positions"])
        done = term or trunc
    assert np.array_equal(np.array(seen), _arena_match("astar", "scripted:focus", seed))


@pytest.mark.parametrize("opponent", ["random", "scripted:focus", "astar"])
def test_rules11_the_vector_env_equals_n_single_envs_step_for_step(opponent):
    n = 6
    kwargs = {"opponent": opponent, "max_steps": 25, "reward": "r2"}
    vec = gymnasium.make_vec(
        "arena/Team-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs
    )
    sync = gymnasium.make_vec("arena/Team-v0", num_envs=n, vectorization_mode="sync", **kwargs)
    assert type(vec.unwrapped).__name__ == "TeamVectorEnv"
    o1, _ = vec.reset(seed=40)
    o2, _ = sync.reset(seed=40)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(120):
        actions = rng.integers(0, 5, size=(n, 2))
        a, b = vec.step(actions), sync.step(actions)
        for x, y in zip(a[:4], b[:4], strict=True):
            assert np.array_equal(x, y)
        resets += int((a[2] | a[3]).sum())
    assert resets > n  # the test went through autoresets


def test_rules11_rewards_win_and_termination_follow_the_rules():
    env = parallel_env(reward="win")
    env.reset(seed=5)
    total = {a: 0.0 for a in env.possible_agents}
    while env.agents:
        _, rewards, terms, truncs, infos = env.step({a: 0 for a in env.agents})
        for a, r in rewards.items():
            total[a] += r
    outcome = infos["blue_0"]["outcome"]
    assert outcome == "timeout" and all(v == 0 for v in total.values())
    env.reset(seed=5)
    # blue walks at red with scripted:focus until the match ends on someone's 2 vs 1
    blue, red = make_policy("scripted:focus"), make_policy("stop")
    blue.reset(ARENA, "blue", [None])
    red.reset(ARENA, "red", [None])
    while env.agents:
        b = blue.act(env.arena_observation("blue"))[0]
        _, rewards, terms, _, infos = env.step(
            {"blue_0": b[0], "blue_1": b[1], "red_0": 0, "red_1": 0}
        )
    outcome = infos["red_0"]["outcome"]
    sign = {"blue": 1, "red": -1, "draw": 0}[outcome]
    assert rewards["blue_0"] == rewards["blue_1"] == sign == -rewards["red_0"]
    assert all(terms.values())


def test_rules11_render_modes_draw_the_grid():
    env = parallel_env(render_mode="rgb_array")
    env.reset(seed=1)
    frame = env.render()
    assert frame.shape == (ARENA.height * 12, ARENA.width * 12, 3) and frame.dtype == np.uint8
    text = parallel_env(render_mode="ansi")
    text.reset(seed=1)
    grid = text.render().splitlines()
    assert len(grid) == ARENA.height and sum(row.count("B") for row in grid) == 1
    assert "#" in "".join(grid)


@pytest.mark.slow
def test_rules11_a_short_sb3_ppo_run_trains_saves_and_plays_through_arena_run(tmp_path):
    import json

    from stable_baselines3 import PPO
    from typer.testing import CliRunner

    from arena_cli.cli.app import app
    from arena_cli.learn.envs.sb3 import SB3VecEnv

    env = SB3VecEnv(16, opponent="stop", reward="win", seed=0)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=64,
        batch_size=256,
        n_epochs=1,
        seed=0,
        policy_kwargs={"net_arch": [32]},
    )
    model.learn(total_timesteps=2048)
    path = tmp_path / "ppo.zip"
    model.save(path)
    out = tmp_path / "run"
    runner = CliRunner()
    result = runner.invoke(
        app,
        [
            "run",
            "--blue",
            f"sb3:{path}",
            "--red",
            "stop",
            "--rounds",
            "1",
            "--matches",
            "20",
            "--out",
            str(out),
            "--quiet",
        ],
    )
    assert result.exit_code == 0, result.output
    info = json.loads((out / "run.json").read_text())
    assert len(info["policies"]["blue"]["sha256"]) == 64
    check = runner.invoke(app, ["check-policy", f"sb3:{path}"])
    assert check.exit_code == 0, check.output


@pytest.mark.slow
def test_rules11_sb3_dqn_on_the_joint_actions_plays(tmp_path):
    from stable_baselines3 import DQN

    from arena_cli.learn.envs.team import TeamEnv

    model = DQN(
        "MlpPolicy",
        TeamEnv(actions="joint"),
        learning_starts=50,
        seed=0,
        policy_kwargs={"net_arch": [16]},
    )
    model.learn(total_timesteps=200)
    model.save(tmp_path / "dqn.zip")
    policy = make_policy(f"sb3:{tmp_path / 'dqn.zip'}")
    result = play_batch(ARENA, policy, make_policy("stop"), [1, 2, 3])
    assert len(result.outcome) == 3


@pytest.mark.parametrize(
    "damage,needle",
    [
        ("text", "not a Stable-Baselines3 model"),
        ("space", "expects another observation"),
        ("pickled", "refused for safety"),
    ],
)
def test_rules11_a_zip_that_is_not_a_fitting_sb3_model_is_one_line(tmp_path, damage, needle):
    from typer.testing import CliRunner

    from arena_cli.cli.app import app

    path = tmp_path / "m.zip"
    if damage == "text":
        path.write_text("not a zip")
    else:
        import torch
        from stable_baselines3 import PPO

        from arena_cli.learn.envs.team import TeamEnv

        env = TeamEnv()
        if damage == "space":
            env.observation_space = gymnasium.spaces.Box(0.0, 1.0, (16,), np.float64)
        kwargs = {"activation_fn": torch.nn.Tanh} if damage == "pickled" else {}
        PPO("MlpPolicy", env, n_steps=16, batch_size=16, policy_kwargs=kwargs).save(path)
    result = CliRunner().invoke(
        app, ["run", "--blue", f"sb3:{path}", "--red", "stop", "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2 and needle in result.output, result.output
    assert "Traceback" not in result.output


def test_rules11_scripted_runs_import_none_of_the_rl_libraries(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from arena_cli.cli.app import app\n"
        "r = CliRunner()\n"
        "assert r.invoke(app, ['--help']).exit_code == 0\n"
        "assert r.invoke(app, ['policies']).exit_code == 0\n"
        f"res = r.invoke(app, ['run', '--blue', 'scripted:focus', '--red', 'random', "
        f"'--rounds', '1', '--matches', '5', '--out', {str(tmp_path / 'o')!r}])\n"
        "assert res.exit_code == 0, res.output\n"
        "heavy = ('torch', 'matplotlib', 'gymnasium', 'pettingzoo', 'stable_baselines3', 'dask')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "make,action,needle",
    [
        (lambda: gymnasium.make("arena/Team-v0").unwrapped, np.array([0, 7]), "got 7"),
        (lambda: gymnasium.make("arena/Team-v0", actions="joint").unwrapped, 25, "0-24, got 25"),
        (lambda: gymnasium.make("arena/Team-v0").unwrapped, np.array([0.5, 1.0]), "integers"),
        (lambda: parallel_env(), {"blue_0": 0, "blue_1": 9, "red_0": 0, "red_1": 0}, "got 9"),
        (lambda: parallel_env(), {"blue_0": 0}, "missing for blue_1"),
    ],
)
def test_rules11_an_action_outside_0_to_4_is_a_clear_value_error(make, action, needle):
    env = make()
    env.reset(seed=3)
    with pytest.raises(ValueError, match=needle):
        env.step(action)


def test_rules11_a_bad_opponent_fails_when_the_env_is_made():
    from arena_cli.base.errors import UnknownPolicyError

    with pytest.raises(UnknownPolicyError, match="unknown policy 'nosuch'"):
        gymnasium.make("arena/Team-v0", opponent="nosuch")


def test_rules11_the_gymnasium_env_does_not_need_pettingzoo(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['pettingzoo'] = None\n"
        "import gymnasium, arena_cli.learn.envs\n"
        "env = gymnasium.make('arena/Team-v0'); env.reset(seed=1); print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip() == "ok", done.stderr


# PettingZoo's own tests: the AEC env (`env()`), `max_cycles`, and "human" rendering


@pytest.mark.filterwarnings("ignore:The old environment creation API")
def test_rules11_pettingzoo_api_test_passes_on_the_aec_env():
    from pettingzoo.test import api_test

    from arena_cli.learn.envs import parallel

    api_test(parallel.env(), num_cycles=300)
    api_test(parallel.env(observability="fused", reward="win"), num_cycles=100)


def test_rules11_pettingzoo_seed_test_passes_on_the_aec_env():
    from pettingzoo.test import seed_test

    from arena_cli.learn.envs import parallel

    seed_test(lambda: parallel.env(reward="r1"), num_cycles=100)


def test_rules11_pettingzoo_render_test_passes_and_human_prints_the_text_frame(capsys):
    from pettingzoo.test import render_test

    from arena_cli.learn.envs import parallel

    render_test(parallel.env)
    env = parallel_env(render_mode="human")
    env.reset(seed=1)
    capsys.readouterr()
    assert env.render() is None
    grid = capsys.readouterr().out.strip().splitlines()
    assert len(grid) == ARENA.height and sum(row.count("B") for row in grid) == 1


def _seeded_module(seed: int):  # a stand-in for a PettingZoo env module
    """`parallel_env` and `env` as max_cycles_test calls them, but seeded: an unseeded reset
    could spawn robots that reach a 2 vs 1 within the test's 4 steps."""
    from types import SimpleNamespace

    from arena_cli.learn.envs import parallel

    def seeded(env):  # an env of either kind, reset and with seeded action spaces
        env.reset(seed=seed)  # later resets without a seed draw from this seed's generator
        for k, agent in enumerate(env.possible_agents):
            env.action_space(agent).seed(seed + k)
        return env

    return SimpleNamespace(
        parallel_env=lambda **kw: seeded(parallel.parallel_env(**kw)),
        env=lambda **kw: seeded(parallel.env(**kw)),
    )


@pytest.mark.filterwarnings("ignore:The old environment creation API")
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rules11_pettingzoo_max_cycles_test_passes(seed):
    from pettingzoo.test import max_cycles_test

    import arena_cli.learn.envs
    from arena_cli.learn.envs import parallel

    max_cycles_test(_seeded_module(seed))
    assert arena_cli.learn.envs.env is parallel.env  # the package is a PettingZoo env module too
    env = parallel.parallel_env(max_cycles=7)
    env.reset(seed=seed)
    assert env.max_steps == 7


def test_rules11_pettingzoo_state_and_bombardment_tests_pass():
    from pettingzoo.test import bombardment_test, state_test

    from arena_cli.learn.envs import parallel

    state_test(parallel.env(), parallel.parallel_env())
    bombardment_test(parallel.env(), cycles=50)


# Constructor arguments and the episode's end (one clear error each)


def _team_env(**kw):
    from arena_cli.learn.envs.team import TeamEnv

    return TeamEnv(**kw)


def _vector_env(**kw):
    from arena_cli.learn.envs.vector import TeamVectorEnv

    return TeamVectorEnv(kw.pop("num_envs", 2), **kw)


def _sb3_env(**kw):
    from arena_cli.learn.envs.sb3 import SB3VecEnv

    return SB3VecEnv(kw.pop("num_envs", 2), **kw)


ENV_MAKERS = [_team_env, _vector_env, _sb3_env, lambda **kw: parallel_env(**kw)]


@pytest.mark.parametrize("make", ENV_MAKERS, ids=["team", "vector", "sb3", "parallel"])
@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"max_steps": -5}, r"max_steps must be an integer from 1 to 100,000.*got -5"),
        ({"max_steps": 0}, r"max_steps must be an integer from 1 to 100,000.*got 0"),
        ({"max_steps": 2.5}, r"max_steps must be an integer .*got 2.5"),
        ({"observability": "xray"}, r"observability must be one of full, fused, lidar, camera"),
        ({"reward": "gold"}, r"reward must be one of r1, r2, r2-printed, sparse, win"),
    ],
)
def test_rules11_a_bad_constructor_argument_is_one_value_error_naming_it(make, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        make(**kwargs)


@pytest.mark.parametrize("make", [_team_env, _vector_env, parallel_env])
def test_rules11_an_unknown_render_mode_is_one_value_error_naming_it(make):
    with pytest.raises(ValueError, match=r"render_mode must be one of None, human, rgb_array"):
        make(render_mode="3d")


@pytest.mark.parametrize("make", ENV_MAKERS[:3], ids=["team", "vector", "sb3"])
@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"policy_timeout": -1}, r"policy_timeout must be None .* 0.001 to 86,400.*got -1"),
        ({"policy_timeout": float("nan")}, r"policy_timeout must be None .*got nan"),
        ({"policy_timeout": 0}, r"policy_timeout must be None .*got 0"),
        ({"team": "green"}, r"team must be one of blue, red, got 'green'"),
        ({"actions": "both"}, r"actions must be one of pair, joint, got 'both'"),
    ],
)
def test_rules11_a_bad_team_env_argument_is_one_value_error_naming_it(make, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        make(**kwargs)


@pytest.mark.parametrize("make", [_vector_env, _sb3_env], ids=["vector", "sb3"])
@pytest.mark.parametrize("n", [0, -1, 2.0, True])
def test_rules11_a_vector_env_of_no_envs_is_a_value_error(make, n):
    with pytest.raises(ValueError, match=r"num_envs must be an integer from 1 to 1,000,000"):
        make(num_envs=n)


def test_rules11_max_cycles_and_max_steps_must_agree():
    assert parallel_env(max_steps=9, max_cycles=9).max_steps == 9
    with pytest.raises(ValueError, match="max_cycles .* max_steps"):
        parallel_env(max_steps=9, max_cycles=8)


@pytest.mark.parametrize("ending", ["truncated", "terminated"])
def test_rules11_a_team_env_step_after_the_episode_ended_raises(ending):
    from arena_cli.learn.envs.team import TeamEnv

    env = TeamEnv(max_steps=3) if ending == "truncated" else TeamEnv(opponent="scripted:focus")
    env.reset(seed=5)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.array([0, 0]))
        done = term or trunc
    assert (term, trunc) == ((False, True) if ending == "truncated" else (True, False))
    with pytest.raises(RuntimeError, match=r"the episode is over: call reset\(\)"):
        env.step(np.array([0, 0]))
    env.reset(seed=5)
    env.step(np.array([0, 0]))  # a new episode plays again


def test_rules11_a_step_before_reset_raises():
    from arena_cli.learn.envs.team import TeamEnv

    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        TeamEnv().step(np.array([0, 0]))
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        parallel_env().step({a: 0 for a in ("blue_0", "blue_1", "red_0", "red_1")})


def test_rules11_a_parallel_env_step_after_the_episode_ended_raises():
    env = parallel_env(max_steps=2)
    env.reset(seed=5)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    with pytest.raises(RuntimeError, match=r"the episode is over: call reset\(\)"):
        env.step({a: 0 for a in env.possible_agents})


# examples/train_ppo.py


@pytest.mark.slow
def test_rules11_the_ppo_example_logs_episode_rewards_and_evaluates_its_model(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    example = Path(__file__).parent.parent / "examples" / "train_ppo.py"
    out = tmp_path / "ppo.zip"
    args = ["--steps", "64", "--envs", "2", "--max-steps", "20", "--eval-episodes", "6"]
    done = subprocess.run(
        [sys.executable, str(example), *args, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "ep_rew_mean" in done.stdout  # VecMonitor's episode rewards reach SB3's log
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith("evaluation"))
    assert "6 episodes" in line and "mean episode reward" in line and "success rate" in line
    assert out.exists()
