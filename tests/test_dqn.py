"""DQN: observations, rewards, the sum-tree replay, checkpoints, the dqn: policy, training."""

from __future__ import annotations

import pickle
import zipfile

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from arena_cli.base.errors import CheckpointError
from arena_cli.cli.app import app
from arena_cli.learn.dqn import checkpoint
from arena_cli.learn.dqn.config import TrainConfig
from arena_cli.learn.dqn.features import observe
from arena_cli.learn.dqn.memory import PrioritizedReplay, SumTree
from arena_cli.learn.dqn.network import QNetwork
from arena_cli.learn.dqn.rewards import HARE, NONE, STAG, reward, stag_hunt, targets
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map
from tests.conftest import cells, make_arena
from tests.helpers import ctrl_c_once_it_logs

runner = CliRunner()
# attack range 2 on an open 12 x 3 strip: robots far apart are out of range
STRIP = make_arena("\n".join(["." * 12] * 3), attack_range=2.0)


def ids(*xy):
    return cells(STRIP, *xy)


def test_observation_is_8_numbers_scaled_to_unit():
    a = STRIP
    own, enemies = ids((0, 0), (11, 2))[None, :], ids((11, 0), (0, 2))[None, :]
    x = observe(a, own, enemies, "model1")
    assert x.shape == (1, 2, 8) and x.dtype == np.float32
    assert x[0, 0].tolist() == [0, 0, 1, 1, 1, 0, 0, 1]  # self, ally, enemy 1, enemy 2
    assert x[0, 1].tolist() == [1, 1, 0, 0, 1, 0, 0, 1]  # the ally's own view
    team = observe(a, own, enemies, "model2")
    assert team.shape == (1, 1, 8) and team[0, 0].tolist() == x[0, 0].tolist()


def test_stag_hunt_payoffs_of_table_1():
    stag, hare = ids((5, 1)), ids((9, 1))
    cases = {
        ((4, 1), (6, 1)): (STAG, STAG, 3, 3),  # both on the stag
        ((4, 1), (10, 1)): (STAG, HARE, 0, 2),  # one on the stag, its ally on the hare
        ((8, 0), (10, 1)): (HARE, HARE, 1, 1),  # both on the hare
        ((4, 1), (0, 0)): (STAG, NONE, 0, 0),  # the stag alone
        ((10, 1), (0, 0)): (HARE, NONE, 1, 0),  # the hare alone (chosen: 1)
        ((0, 0), (0, 2)): (NONE, NONE, 0, 0),
        ((7, 1), (0, 0)): (STAG, NONE, 0, 0),  # both enemies in range: counts as the stag
    }
    for (a, b), (ta, tb, pa, pb) in cases.items():
        own = ids(a, b)[None, :]
        assert targets(STRIP, own, stag, hare)[0].tolist() == [ta, tb], (a, b)
        assert stag_hunt(STRIP, own, stag, hare)[0].tolist() == [pa, pb], (a, b)


def test_dense_rewards_on_hand_made_positions():
    a = STRIP
    stag, hare = ids((0, 1)), ids((11, 1))
    own = ids((5, 1), (10, 1))[None, :]  # 5 and 10 steps from the stag; robot 2 on the hare
    w_h = a.width + a.height  # 15
    r1 = reward(a, "r1", own, stag, hare)[0]
    # robot 2 attacks the hare alone: +1
    assert r1.tolist() == pytest.approx([-5 / w_h, -10 / w_h + 1])
    r2 = reward(a, "r2", own, stag, hare)[0]
    # robot 2 is 1 step from the hare, inside its range 2: punishment -(2 - 1) / 2
    assert r2.tolist() == pytest.approx([-5 / w_h, -10 / w_h - 0.5 + 1])
    printed = reward(a, "r2-printed", own, stag, hare)[0]
    assert printed.tolist() == pytest.approx([-5 / w_h - 6 / 2, -10 / w_h - 1 / 2 + 1])
    sparse = reward(a, "sparse", own, stag, hare)[0]
    assert sparse.tolist() == [0, 1]


def test_terminal_payoff_is_paid_only_on_the_winning_step():
    a = STRIP
    stag, hare = ids((5, 1)), ids((11, 1))
    own = np.repeat(ids((4, 1), (6, 1))[None, :], 2, axis=0)  # both on the stag: 3 each
    stag, hare = np.repeat(stag, 2), np.repeat(hare, 2)
    won = np.array([True, False])
    for kind in ("sparse", "r1", "r2"):
        every = reward(a, kind, own, stag, hare)
        terminal = reward(a, kind, own, stag, hare, won)
        assert terminal[0].tolist() == pytest.approx(every[0].tolist(), abs=1e-5), kind
        # the losing row keeps its shaping but not the payoff of Table I
        assert terminal[1].tolist() == pytest.approx((every[1] - 3).tolist(), abs=1e-5), kind
    assert reward(a, "sparse", own, stag, hare, won)[1].tolist() == [0, 0]


def test_distance_in_rewards_is_the_path_with_walls():
    a = make_arena(
        """
        .....
        .###.
        .....
    """,
        attack_range=1.0,
    )
    stag, hare = cells(a, (2, 2)), cells(a, (4, 0))
    own = cells(a, (2, 0), (0, 0))[None, :]
    # (2, 0) to (2, 2) is 2 cells straight but 6 steps around the wall; nobody attacks
    assert reward(a, "r1", own, stag, hare)[0, 0] == pytest.approx(-6 / 8)


def test_sumtree_samples_in_proportion_to_priority():
    tree = SumTree(6)
    tree.set(np.arange(6), np.array([1.0, 0.0, 3.0, 2.0, 0.0, 4.0]))
    assert tree.total == 10.0
    rng = np.random.default_rng(1)
    counts = np.bincount(tree.find(rng.random(200_000) * tree.total), minlength=6)
    assert counts[[1, 4]].sum() == 0
    assert counts[:6] / counts.sum() == pytest.approx([0.1, 0, 0.3, 0.2, 0, 0.4], abs=0.01)
    tree.set(np.array([5, 5, 0]), np.array([9.0, 1.0, 0.0]))  # repeated index: the last wins
    assert tree.total == 6.0 and tree.get(np.array([5]))[0] == 1.0


def test_replay_new_transitions_get_the_highest_priority_and_weights():
    replay = PrioritizedReplay(8, 2, alpha=0.6)
    z = np.zeros((4, 2), np.float32)
    replay.add(z, np.arange(4), np.zeros(4), z, np.zeros(4))
    replay.update(np.arange(4), np.array([0.0, 1.0, 2.0, 3.0]))
    replay.add(z[:1], np.array([9]), np.zeros(1), z[:1], np.zeros(1))
    p = replay.tree.get(np.arange(5))
    assert p[4] == pytest.approx(p.max())  # the newcomer at the highest priority so far
    rng = np.random.default_rng(0)
    index, weights, batch = replay.sample(4000, beta=1.0, rng=rng)
    assert index.max() < 5 and (index != 0).mean() > 0.99  # ~zero priority: almost never
    prob = replay.tree.get(index) / replay.tree.total
    expected = (5 * prob) ** -1.0
    assert weights == pytest.approx(expected / expected.max(), rel=1e-5)
    assert weights.max() == 1.0
    assert (batch[1][index == 4] == 9).all()


def test_replay_wraps_around_its_capacity():
    replay = PrioritizedReplay(4, 1, alpha=0.6)
    for i in range(6):
        replay.add(
            np.full((1, 1), i, np.float32),
            np.array([i]),
            np.zeros(1),
            np.zeros((1, 1), np.float32),
            np.zeros(1),
        )
    assert len(replay) == 4 and sorted(replay.action.tolist()) == [2, 3, 4, 5]


# a checkpoint's metadata for a small model1 network (tests change what they test)
META = {
    "model": "model1",
    "obs_dim": 8,
    "n_actions": 5,
    "hidden": [16, 16],
    "dueling": False,
    "reward": "r2",
    "map_name": "icra2019",
    "map_sha256": "0" * 64,
    "steps_trained": 0,
    "seed": 0,
    "config": {},
    "arena_version": "test",
    "obs_layout": "x",
}


def make_checkpoint(path, model="model1", **meta_over):
    net = QNetwork(8, 25 if model == "model2" else 5, (16, 16), dueling=False)
    meta = {**META, "model": model, "n_actions": 25 if model == "model2" else 5}
    meta.update(meta_over)
    checkpoint.save(path, meta, net)
    return net


def test_checkpoint_round_trip(tmp_path):
    path = tmp_path / "m.pt"
    net = make_checkpoint(path)
    meta, loaded, _ = checkpoint.load(path)
    assert meta["model"] == "model1" and meta["hidden"] == [16, 16]
    x = torch.rand(5, 8)
    assert torch.equal(net(x), loaded(x))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_a_checkpoint_carrying_a_pickled_object_is_refused(tmp_path):
    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    path = tmp_path / "evil.pt"
    torch.save({"format": "arena-dqn", "meta": Evil()}, path)
    with pytest.raises(CheckpointError, match="pickled code"):
        checkpoint.load(path)
    raw = tmp_path / "raw.pt"
    raw.write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(CheckpointError):
        checkpoint.load(raw)


@pytest.mark.parametrize("damage", ["truncate", "text", "not-ours", "no-meta", "bad-weights"])
def test_malformed_checkpoints_give_one_line(tmp_path, damage):
    path = tmp_path / "m.pt"
    make_checkpoint(path)
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[:100])
    elif damage == "text":
        path.write_text("hello")
    elif damage == "not-ours":
        torch.save({"weights": torch.zeros(3)}, path)
    elif damage == "no-meta":
        torch.save({"format": "arena-dqn", "meta": {"model": "model1"}}, path)
    else:
        make_checkpoint(path, hidden=[32, 32])
    with pytest.raises(CheckpointError) as info:
        checkpoint.load(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_dqn_policy_through_the_cli_and_a_bad_checkpoint(tmp_path):
    good = tmp_path / "m.pt"
    make_checkpoint(good, model="model2")
    out = tmp_path / "run"
    result = runner.invoke(
        app,
        [
            "run",
            "--blue",
            f"dqn:{good}",
            "--red",
            "stop",
            "--rounds",
            "1",
            "--matches",
            "10",
            "--out",
            str(out),
            "--quiet",
        ],
    )
    assert result.exit_code == 0, result.output
    import json

    info = json.loads((out / "run.json").read_text())
    assert info["policies"]["blue"]["sha256"] == checkpoint.sha256_of(good)
    bad = tmp_path / "bad.pt"
    bad.write_text("nope")
    result = runner.invoke(app, ["run", "--blue", f"dqn:{bad}", "--red", "stop"])
    assert result.exit_code == 2 and "cannot be loaded" in result.output
    assert "Traceback" not in result.output


def test_model2_joint_actions_split_into_two_robot_actions():
    from arena_cli.engine.policy import Observation
    from arena_cli.learn.dqn.greedy import GreedyNetwork

    net = QNetwork(8, 25, (4,), dueling=False)
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.head.bias[13] = 1.0  # joint action 13 = (2 Down, 3 Left)
    policy = GreedyNetwork(net, {"model": "model2"})
    arena = build_arena(load_map("open"))
    policy.reset(arena, "blue", [None] * 3)
    obs = Observation(
        0,
        "blue",
        np.array([[0, 1]] * 3),
        np.array([[5, 6]] * 3),
        np.array([True, True, False]),
        arena,
    )
    assert policy.act(obs).tolist() == [[2, 3], [2, 3], [0, 0]]


def test_train_config_checks_its_values():
    from arena_cli.base.errors import UsageError

    for bad in (
        {"model": "model9"},
        {"gamma": 1.5},
        {"hidden": "a,b"},
        {"steps": 0},
        {"reward": "gold"},
    ):
        with pytest.raises(UsageError):
            TrainConfig(**bad).check()


SMALL = "name: small\nattack_range: 2.0\nmax_steps: 40\nlayout: |\n" + "".join(
    f"  {row}\n" for row in ["........", "...##...", "........", "........", "........"]
)


@pytest.mark.slow
def test_short_seeded_training_beats_an_untrained_network(tmp_path):
    """Deterministic: the same seed trains the same weights, so this cannot flake."""
    from arena_cli.learn.dqn.trainer import greedy_eval

    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    log = tmp_path / "log.csv"
    out = tmp_path / "m.pt"
    result = runner.invoke(
        app,
        [
            "train",
            "--model",
            "model1",
            "--map",
            str(small),
            "--steps",
            "60000",
            "--envs",
            "64",
            "--learning-starts",
            "2000",
            "--log-every",
            "20000",
            "--hidden",
            "64,64",
            "--gamma",
            "0.3",
            "--eval-matches",
            "300",
            "--seed",
            "1",
            "--out",
            str(out),
            "--log",
            str(log),
            "--quiet",
        ],
    )
    assert result.exit_code == 0, result.output
    meta, trained, _ = checkpoint.load(out)
    arena = build_arena(load_map(str(small)))
    cfg = TrainConfig(map=str(small), eval_matches=300)
    torch.manual_seed(1)
    untrained = QNetwork(8, 5, (64, 64), dueling=False)
    before = greedy_eval(arena, untrained, {"model": "model1"}, cfg)
    after = greedy_eval(arena, trained, meta, cfg)
    assert after > before + 0.2, (before, after)
    rows = log.read_text().splitlines()
    assert rows[0].startswith("steps,episodes,mean_episode_reward,mean_loss,mean_td_error")
    assert len(rows) == 4
    curves = tmp_path / "curves.png"
    result = runner.invoke(app, ["plot-training", str(log), "--out", str(curves)])
    assert result.exit_code == 0 and curves.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("payoff", ["every-step", "terminal"])
def test_the_trainer_pays_the_terminal_payoff_only_when_the_episode_is_won(tmp_path, payoff):
    from arena_cli.learn.dqn.trainer import TrainingEnv

    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    cfg = TrainConfig(map=str(small), envs=32, reward="sparse", payoff=payoff)
    arena = build_arena(load_map(str(small)))
    rng = np.random.default_rng(3)
    env = TrainingEnv(arena, cfg, rng, None)
    paid_early = paid_at_end = 0
    for _ in range(200):
        _, rewards, terminal, _ = env.step(rng.integers(0, 5, size=(32, 2)))
        paid = rewards.sum(axis=1) != 0
        paid_early += int((paid & ~terminal).sum())
        paid_at_end += int((paid & terminal).sum())
    assert paid_at_end > 0
    # the paper's payoff is paid whenever robots attack, the terminal one on the winning step only
    assert (paid_early > 0) == (payoff == "every-step"), paid_early


def test_the_win_reward_trains_on_plus_one_and_minus_one_at_a_2v1_only(tmp_path):
    """The environments' `win` reward, offered to training by the one Reward enum: +1 or -1
    on the step of a 2 vs 1, nothing else (no stag hunt payoff)."""
    from arena_cli.learn.dqn.trainer import TrainingEnv

    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    cfg = TrainConfig(map=str(small), envs=32, reward="win")
    cfg.check()
    arena = build_arena(load_map(str(small)))
    rng = np.random.default_rng(5)
    env = TrainingEnv(arena, cfg, rng, None)
    paid = []
    for _ in range(200):
        _, rewards, terminal, _ = env.step(rng.integers(0, 5, size=(32, 2)))
        assert not rewards[~terminal].any()
        paid += rewards[terminal].ravel().tolist()
    assert paid and set(paid) <= {-1.0, 0.0, 1.0} and 1.0 in paid


def test_checkpoint_is_a_zip_of_plain_data(tmp_path):
    path = tmp_path / "m.pt"
    make_checkpoint(path)
    assert zipfile.is_zipfile(path)


@pytest.mark.slow
def test_train_resume_continues_to_the_total_steps(tmp_path):
    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    first, second = tmp_path / "a.pt", tmp_path / "b.pt"
    base = [
        "train",
        "--map",
        str(small),
        "--envs",
        "16",
        "--learning-starts",
        "500",
        "--log-every",
        "4000",
        "--hidden",
        "16",
        "--eval-matches",
        "5",
        "--quiet",
    ]
    assert runner.invoke(app, [*base, "--steps", "4000", "--out", str(first)]).exit_code == 0
    result = runner.invoke(
        app, [*base, "--steps", "8000", "--resume", str(first), "--out", str(second)]
    )
    assert result.exit_code == 0, result.output
    meta, _, data = checkpoint.load(second)
    assert meta["steps_trained"] >= 8000 and "optimizer" in data
    bad = runner.invoke(
        app,
        [
            *base,
            "--steps",
            "8000",
            "--resume",
            str(first),
            "--hidden",
            "32",
            "--out",
            str(tmp_path / "c.pt"),
        ],
    )
    assert bad.exit_code == 2 and "--hidden" in bad.output
    # what the network learned from cannot change under it on resume
    for change, needle in (
        (["--payoff", "terminal"], "trained with --payoff every-step, not terminal"),
        (["--reward", "r1"], "trained with --reward r2, not r1"),
        (["--observability", "fused"], "trained with --observability full, not fused"),
    ):
        out = tmp_path / "d.pt"
        args = [*base, "--steps", "8000", "--resume", str(first), *change, "--out", str(out)]
        bad = runner.invoke(app, args)
        assert bad.exit_code == 2 and needle in bad.output, bad.output
        assert not out.exists()
    # nothing left to train: it rewrote the checkpoint, then raised a TypeError
    kept = second.read_bytes()
    done = runner.invoke(app, [*base, "--steps", "8000", "--resume", str(second), "--out",
                               str(second), "--overwrite"])  # fmt: skip
    assert done.exit_code == 2 and "trained 8,000 steps already" in done.output, done.output
    assert second.read_bytes() == kept
    # another map under it, and damaged counts or optimizer state (tracebacks before)
    other = tmp_path / "other.yaml"
    other.write_text(SMALL.replace("name: small", "name: other").replace("2.0", "3.0"))
    moved = [*base, "--steps", "9000", "--resume", str(first), "--out", str(tmp_path / "e.pt")]
    moved[moved.index(str(small))] = str(other)
    done = runner.invoke(app, moved)
    assert done.exit_code == 2 and "trained on map small, not on other" in done.output
    raw = torch.load(first, weights_only=True)
    for damage, needle in (
        (lambda d: d["meta"].update(steps_trained=float("nan")), "steps_trained is not a count"),
        (lambda d: d["meta"].update(steps_trained="abc"), "steps_trained is not a count"),
        (lambda d: d["meta"].update(updates=None), "updates is not a count"),
        (lambda d: d.update(optimizer="x"), "its optimizer state cannot be read"),
    ):
        data = {**raw, "meta": dict(raw["meta"])}
        damage(data)
        edited = tmp_path / "edited.pt"
        torch.save(data, edited)
        args = [*base, "--steps", "9000", "--resume", str(edited), "--out", str(tmp_path / "f.pt")]
        done = runner.invoke(app, args)
        assert done.exit_code == 2 and needle in done.output, done.output
        assert "Traceback" not in done.output and not (tmp_path / "f.pt").exists()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--model", "model9"], "--model"),
        (["--out", "x.txt"], ".pt"),
        (["--preset", "slow"], "--preset"),
        (["--gamma", "2"], "--gamma"),
        (["--map", "nope"], "unknown map"),
        (["--opponent", "nope"], "unknown policy"),
    ],
)
def test_train_bad_options_give_one_line(args, needle):
    result = runner.invoke(app, ["train", *args, "--steps", "10"])
    assert result.exit_code == 2
    lines = [x for x in result.output.splitlines() if x.strip()]
    assert len(lines) == 1 and needle in lines[0]


def test_plot_training_refuses_a_csv_that_is_not_a_log(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    result = runner.invoke(app, ["plot-training", str(bad), "--out", str(tmp_path / "c.png")])
    assert result.exit_code == 2 and "not a log" in result.output


def test_paper_preset_has_the_papers_settings():
    from arena_cli.learn.dqn.config import with_preset

    cfg = with_preset("paper", {})
    assert (
        cfg.gamma,
        cfg.target_update,
        cfg.alpha,
        cfg.eps_start,
        cfg.eps_end,
        cfg.lr,
        cfg.buffer_size,
        len(cfg.hidden_sizes()),
        cfg.steps,
    ) == (0.99, 1000, 0.6, 0.8, 0.3, 0.01, 1_000_000, 3, 2_000_000)
    assert with_preset("paper", {"lr": 0.5}).lr == 0.5  # the command line wins


def test_shipped_checkpoints_load_and_record_how_they_were_trained():
    from arena_cli.policies.dqn import resolve_checkpoint

    for model in ("model1", "model2", "model3"):
        meta, _, _ = checkpoint.load(resolve_checkpoint(f"{model}.pt"))
        assert meta["model"] == model and meta["map_name"] == "icra2019"
        assert meta["seed"] == 0 and meta["steps_trained"] >= 1_000_000
        assert meta["reward"] == ("sparse" if model == "model3" else "r2")
    for name, kind in (("model1-terminal", "r1"), ("model1-terminal-r2", "r2")):
        meta, _, _ = checkpoint.load(resolve_checkpoint(f"{name}.pt"))
        assert meta["model"] == "model1" and meta["payoff"] == "terminal"
        assert meta["reward"] == kind and meta["steps_trained"] >= 1_000_000


@pytest.mark.slow
def test_ctrl_c_during_training_saves_a_checkpoint_that_resumes(tmp_path):
    import subprocess
    import sys

    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    out, log = tmp_path / "m.pt", tmp_path / "m.csv"
    cmd = [
        sys.executable,
        "-m",
        "arena_cli",
        "train",
        "--map",
        str(small),
        "--envs",
        "16",
        "--hidden",
        "16",
        "--learning-starts",
        "500",
        "--log-every",
        "2000",
        "--eval-matches",
        "5",
        "--quiet",
    ]
    ctrl_c_once_it_logs(cmd, out, log)
    meta, _, _ = checkpoint.load(out)
    assert meta["interrupted"] is True and meta["steps_trained"] >= 2000
    more = meta["steps_trained"] + 1000
    done = subprocess.run(
        [*cmd, "--steps", str(more), "--resume", str(out), "--out", str(tmp_path / "m2.pt")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert checkpoint.load(tmp_path / "m2.pt")[0]["steps_trained"] >= more


@pytest.mark.slow
def test_training_is_deterministic_under_a_seed(tmp_path):
    from arena_cli.learn.dqn.trainer import train

    small = tmp_path / "small.yaml"
    small.write_text(SMALL)
    cfg = TrainConfig(
        map=str(small),
        steps=6000,
        envs=16,
        learning_starts=500,
        log_every=3000,
        hidden="16,16",
        eval_matches=10,
        seed=3,
    )
    weights = []
    for name in ("a", "b"):
        train(cfg, tmp_path / f"{name}.pt", tmp_path / f"{name}.csv")
        weights.append(checkpoint.load(tmp_path / f"{name}.pt")[1].state_dict())
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert (tmp_path / "a.csv").read_text().split(",elapsed_s")[0] == (
        tmp_path / "b.csv"
    ).read_text().split(",elapsed_s")[0]


def test_train_has_one_option_per_config_field_with_its_default_and_help():
    import inspect
    from dataclasses import fields

    from arena_cli.cli.commands.train import train_command
    from arena_cli.learn.ppo.config import PPOConfig

    params = inspect.signature(train_command).parameters
    dqn = {f.name: f for f in fields(TrainConfig)}
    ppo = {f.name: f for f in fields(PPOConfig)}
    extra = {"ctx", "algo", "tensorboard", "preset", "out", "resume", "init", "log", "quiet"}
    extra |= {"overwrite", "policy_timeout"}
    assert sorted(set(params) - extra) == sorted(set(dqn) | set(ppo))
    for name, f in {**ppo, **dqn}.items():  # a shared field shows DQN's default
        assert params[name].default == f.default, name
    help_text = runner.invoke(app, ["train", "--help"]).output
    assert "--eps-fraction" in help_text and "--no-double" in help_text
    assert "[ppo: 0.99]" in help_text and "(ppo) The opponent pool" in help_text
