"""`arena train --algo ppo`: the opponent pool, the sampling and GAE, and trainings through the
real CLI (checkpoint, logs, evaluation, snapshots, resume, Ctrl-C, determinism, bad input)."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from arena_cli.base.errors import CheckpointError, UsageError
from arena_cli.jobs.conformance import check_policy
from arena_cli.learn.ppo import checkpoint
from arena_cli.learn.ppo.config import SelfPlay
from arena_cli.learn.ppo.network import sample
from arena_cli.learn.ppo.pool import Entry, Pool, Snapshot, parse_pool
from arena_cli.learn.ppo.trainer import gae
from tests.helpers import ARENA, ctrl_c_once_it_logs, invoke, one_error_line, small_run

TIMINGS = ("env_steps_per_s", "step_s", "learn_s", "elapsed_s")
ARENA_CHECKPOINTS = Path(__file__).parent.parent / "policies" / "checkpoints"


@pytest.mark.parametrize(
    "text,entries",
    [
        ("stop", [("stop", 1.0)]),
        (
            "stop:1,scripted:focus:2,astar:2,self:2",
            [("stop", 1), ("scripted:focus", 2), ("astar", 2), ("self", 2)],
        ),
        ("search:depth=1,nodes=5000:3,stop:0.5", [("search:depth=1,nodes=5000", 3), ("stop", 0.5)]),
    ],
)
def test_a_pool_is_read_entry_by_entry(text, entries):
    assert parse_pool(text) == tuple(Entry(s, float(w)) for s, w in entries)


@pytest.mark.parametrize(
    "text,needle",
    [
        ("stop:1,astar", "has no weight"),
        ("stop:0", "above 0"),
        ("stop:1,stop:2", "named twice"),
        ("", "has no weight"),
    ],
)
def test_a_bad_pool_is_one_line(text, needle):
    with pytest.raises(UsageError, match=needle):
        parse_pool(text)


def test_prioritized_self_play_draws_the_snapshots_that_beat_the_learner_more_often():
    pool = Pool(parse_pool("self:1"), SelfPlay.PFSP)
    pool.snapshots = [Snapshot("weak.pt", 0, 9.0, 10), Snapshot("strong.pt", 1, 1.0, 10)]
    rng = np.random.default_rng(0)
    drawn = [pool.draw(rng)[1] for _ in range(2000)]
    strong = drawn.count("ppo:strong.pt") / len(drawn)
    assert 0.95 < strong < 1.0  # weights (1 - 0.1)^2 against (1 - 0.9)^2: 81 to 1
    pool.self_play = SelfPlay.UNIFORM
    drawn = [pool.draw(rng)[1] for _ in range(2000)]
    assert 0.45 < drawn.count("ppo:strong.pt") / len(drawn) < 0.55
    pool.record("ppo:weak.pt", 0.5, 1)
    assert pool.snapshots[0].games == 11 and pool.snapshots[0].points == 9.5


def test_self_waits_for_its_first_snapshot():
    pool = Pool(parse_pool("stop:1,self:5"), SelfPlay.PFSP)
    rng = np.random.default_rng(1)
    assert {pool.draw(rng)[0] for _ in range(50)} == {"stop"}


def test_actions_are_drawn_from_the_policy_with_its_generator():
    logits = torch.log(torch.tensor([[[0.1, 0.2, 0.3, 0.4, 0.0]] * 2] * 20000))
    a1, logp1 = sample(logits, torch.Generator().manual_seed(3))
    a2, _ = sample(logits, torch.Generator().manual_seed(3))
    assert torch.equal(a1, a2)  # the same seed draws the same
    freq = torch.bincount(a1.flatten(), minlength=5).float() / a1.numel()
    assert torch.allclose(freq, torch.tensor([0.1, 0.2, 0.3, 0.4, 0.0]), atol=0.01)
    expect = torch.log(torch.tensor([0.1, 0.2, 0.3, 0.4, 1.0]))[a1].sum(dim=1)
    assert torch.allclose(logp1, expect, atol=1e-5)


def test_gae_stops_at_an_episode_end_and_bootstraps_the_rollout_end():
    rewards = torch.tensor([[0.0], [1.0], [0.0]])
    values = torch.tensor([[0.5], [0.4], [0.2]])
    ends = torch.tensor([[0.0], [1.0], [0.0]])
    next_value = torch.tensor([0.3])
    g, lam = 0.9, 0.8
    out = gae(rewards, values, ends, next_value, g, lam)
    a2 = 0.0 + g * 0.3 - 0.2  # the rollout's end: the critic's value of the next view
    a1 = 1.0 - 0.4  # the episode ended here: nothing after it counts
    a0 = (0.0 + g * 0.4 - 0.5) + g * lam * a1
    assert torch.allclose(out[:, 0], torch.tensor([a0, a1, a2]))


SHORT = [
    "train",
    "--algo",
    "ppo",
    "--envs",
    "16",
    "--groups",
    "2",
    "--rollout",
    "32",
    "--map",
    "gen:1000..1002",
    "--eval-maps",
    "gen:1990",
    "--eval-matches",
    "4",
    "--eval-every",
    "1024",
    "--log-every",
    "512",
    "--snapshot-every",
    "1024",
    "--opponents",
    "stop:1,scripted:chase:1,self:1",
    "--hidden",
    "16",
    "--threads",
    "1",
    "--quiet",
]


def _rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


def test_a_ppo_training_writes_its_checkpoint_logs_snapshots_and_plays_back(tmp_path):
    out = tmp_path / "m.pt"
    done = invoke(*SHORT, "--steps", "2048", "--out", str(out))
    assert done.exit_code == 0, done.output
    assert "held-out points: stop" in done.output
    meta, network, data, _ = checkpoint.load(out)
    assert meta["observation"] == "tactical" and meta["steps_trained"] == 2048
    assert meta["actor"] == "moves"  # auto, for the tactical view
    assert set(meta["eval"]) == {"stop", "scripted:chase"}
    assert "optimizer" in data and len(data["pool"]) == 3  # at steps 0, 1024 and 2048
    rows = _rows(tmp_path / "m.csv")
    assert [int(r["steps"]) for r in rows] == [512, 1024, 1536, 2048]
    assert rows[-1]["eval:stop"] and rows[-1]["entropy"] and "2v1:self" in rows[0]
    assert list((tmp_path / "m-tb").iterdir())  # TensorBoard's event file
    assert len(list((tmp_path / "m-pool").glob("step-*.pt"))) == 3
    curves = invoke("plot-training", str(tmp_path / "m.csv"), "--out", str(tmp_path / "c.png"))
    assert curves.exit_code == 0 and (tmp_path / "c.png").stat().st_size > 0, curves.output
    dqn_log = Path(__file__).parent.parent / "results" / "paper" / "training" / "model1.csv"
    mixed = invoke("plot-training", str(tmp_path / "m.csv"), str(dqn_log), "--out", "x.png")
    assert "DQN logs or PPO logs, not both" in one_error_line(mixed)
    run = tmp_path / "run"
    played = small_run(run, f"ppo:{out}", "stop", "--map", "gen:1990", "--matches", "6")
    assert played.exit_code == 0, played.output
    report = check_policy(f"ppo:{out}", matches=8)  # arena's conformance checks
    assert report.ok, report.problems
    # the same seed trains the same weights and writes the same log (but its timings)
    again = invoke(*SHORT, "--steps", "2048", "--out", str(tmp_path / "n.pt"), "--no-tensorboard")
    assert again.exit_code == 0, again.output
    _, twin, _, _ = checkpoint.load(tmp_path / "n.pt")
    assert all(
        torch.equal(a, b)
        for a, b in zip(network.state_dict().values(), twin.state_dict().values(), strict=True)
    )
    strip = [{k: v for k, v in r.items() if k not in TIMINGS} for r in rows]
    assert strip == [
        {k: v for k, v in r.items() if k not in TIMINGS} for r in _rows(tmp_path / "n.csv")
    ]
    assert not (tmp_path / "n-tb").exists()


def test_a_ppo_training_resumes_to_its_total_and_refuses_other_settings(tmp_path):
    out = tmp_path / "m.pt"
    assert invoke(*SHORT, "--steps", "1024", "--out", str(out), "--no-tensorboard").exit_code == 0
    more = invoke(
        *SHORT,
        "--steps",
        "2048",
        "--resume",
        str(out),
        "--out",
        str(tmp_path / "b.pt"),
        "--log",
        str(tmp_path / "m.csv"),
        "--no-tensorboard",
    )
    assert more.exit_code == 0, more.output
    meta, _, data, _ = checkpoint.load(tmp_path / "b.pt")
    assert meta["steps_trained"] == 2048 and meta["resumed_from"] == 1024
    assert [int(r["steps"]) for r in _rows(tmp_path / "m.csv")] == [512, 1024, 1536, 2048]
    # nothing left to train is said before anything is written (it rewrote the checkpoint)
    again = tmp_path / "again.pt"
    done = invoke(*SHORT, "--steps", "1024", "--resume", str(out), "--out", str(again),
                  "--no-tensorboard")  # fmt: skip
    assert done.exit_code == 2 and "trained 1,024 steps already" in done.output, done.output
    assert not again.exists()
    for k, (option, needle) in enumerate(
        [
            (["--observation", "grid:5"], "trained with --observation tactical"),
            (["--actor", "mlp"], "trained with --actor moves, not mlp"),
            (["--no-still"], "trained with the standing counts; resume it with --still"),
            (["--clock"], "trained without the clock; resume it with --no-clock"),
            (["--unmoved"], "trained without the unmoved flags; resume it with --no-unmoved"),
        ]
    ):
        other = invoke(
            *SHORT,
            *option,
            "--steps",
            "4096",
            "--resume",
            str(out),
            "--out",
            str(tmp_path / f"{k}.pt"),
        )
        assert needle in one_error_line(other)


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--buffer-size", "10"], "--buffer-size is a DQN option"),
        (
            ["--actor", "moves", "--observation", "grid:5"],
            "--actor moves needs a view with per-move",
        ),
        (["--opponents", "nope:1"], "nope"),
        (["--eval-maps", "gen:1001"], "--eval-maps must be maps the learner never trains on"),
        (["--observation", "grid:4"], "odd K"),
        (["--groups", "32"], "--groups 32 is more than --envs 16"),
        (["--opponents", "stop:1,astar"], "has no weight"),
    ],
)
def test_bad_ppo_options_are_one_line(tmp_path, args, needle):
    result = invoke(*SHORT, "--steps", "512", "--out", str(tmp_path / "m.pt"), *args)
    assert result.exit_code != 0
    assert needle in one_error_line(result)


def test_a_dqn_only_option_is_refused_and_ppo_options_need_algo_ppo(tmp_path):
    result = invoke("train", "--clip", "0.1", "--out", str(tmp_path / "m.pt"))
    assert "--clip is a PPO option" in one_error_line(result)


def test_checkpoints_of_one_algorithm_are_refused_by_the_other_with_a_hint(tmp_path):
    from arena_cli.learn.dqn import checkpoint as dqn_checkpoint

    with pytest.raises(CheckpointError, match="is a DQN checkpoint: play it as dqn:"):
        checkpoint.load(ARENA_CHECKPOINTS / "model1.pt")
    out = tmp_path / "m.pt"
    assert invoke(*SHORT, "--steps", "512", "--out", str(out), "--no-tensorboard").exit_code == 0
    with pytest.raises(CheckpointError, match="is a PPO checkpoint: play it as ppo:"):
        dqn_checkpoint.load(out)
    data = torch.load(out, weights_only=True)
    # a stag-hunt training records no rules: its checkpoint is what it was before --rules
    assert "rules" not in data["meta"] and "rules" not in data["meta"]["config"]
    data["meta"]["obs_dim"] = 16
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="obs_dim 74"):  # 2 x 36 and the 2 counts
        checkpoint.load(tmp_path / "bad.pt")
    # a checkpoint of the 26-number tactical view arena had before its free distances
    data["meta"].update(obs_dim=52, obs_layout="for each move (stop, up, down, left, right): ...")
    torch.save(data, tmp_path / "older.pt")
    with pytest.raises(CheckpointError, match="tactical view of an earlier arena .*: retrain"):
        checkpoint.load(tmp_path / "older.pt")


def test_a_resume_trusts_the_checked_metadata_over_a_config_that_disagrees(tmp_path):
    # regression: the checks read the stored config first, so a config claiming the counts
    # over weights without them passed, and loading the weights raised a traceback
    out = tmp_path / "m.pt"
    made = invoke(*SHORT, "--no-still", "--steps", "512", "--out", str(out), "--no-tensorboard")
    assert made.exit_code == 0, made.output
    data = torch.load(out, weights_only=True)
    data["meta"]["config"]["still"] = True
    torch.save(data, tmp_path / "b.pt")
    result = invoke(
        *SHORT,
        "--steps",
        "1024",
        "--resume",
        str(tmp_path / "b.pt"),
        "--out",
        str(tmp_path / "c.pt"),
    )
    assert "trained without the standing counts; resume it with --no-still" in one_error_line(
        result
    )


def test_ctrl_c_during_a_ppo_training_saves_a_checkpoint_that_resumes(tmp_path):
    out, log = tmp_path / "m.pt", tmp_path / "m.csv"
    cmd = [*ARENA, *SHORT, "--no-tensorboard", "--eval-every", "100000000"]
    ctrl_c_once_it_logs(cmd, out, log)
    meta, _, _, _ = checkpoint.load(out)
    assert meta["interrupted"] is True and meta["steps_trained"] >= 512
    more = meta["steps_trained"] + 512
    done = subprocess.run(
        [*cmd, "--steps", str(more), "--resume", str(out), "--out", str(tmp_path / "m2.pt")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert checkpoint.load(tmp_path / "m2.pt")[0]["steps_trained"] >= more


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10**6), frames=st.integers(1, 3), i=st.integers(0, 4), j=st.integers(0, 4)
)
def test_the_moves_actor_scores_two_moves_that_do_the_same_alike(seed, frames, i, j):
    from arena_cli.learn.ppo.memory import Inputs
    from arena_cli.learn.ppo.network import build, move_index
    from arena_cli.learn.views import View

    inputs = Inputs(View.parse("tactical"), frames, still=True)
    torch.manual_seed(seed)
    network = build(inputs, (16, 16), scored=True)
    with torch.no_grad():  # weights away from their small start, so logits differ
        for p in network.parameters():
            p.normal_()
    obs = torch.rand(4, inputs.width)
    index = torch.as_tensor(move_index(inputs))
    obs[:, index[:, j]] = obs[:, index[:, i]]  # move j now does what move i does, each robot
    logits = network.logits(obs)
    assert torch.allclose(logits[:, :, i], logits[:, :, j], atol=1e-5)
    if i != j:  # the mlp actor reads labels: the same numbers, other logits
        mlp = build(inputs, (16, 16), scored=False)
        with torch.no_grad():
            for p in mlp.parameters():
                p.normal_()
        assert not torch.allclose(mlp.logits(obs)[:, :, i], mlp.logits(obs)[:, :, j])


def test_a_checkpoint_whose_actor_is_unknown_or_not_its_weights_is_one_line(tmp_path):
    from arena_cli.learn.ppo.memory import Inputs
    from arena_cli.learn.ppo.network import build
    from arena_cli.learn.views import View

    inputs = Inputs(View.parse("tactical"))
    meta = {
        "observation": "tactical",
        "obs_dim": inputs.width,
        "hidden": [8],
        "steps_trained": 0,
        "seed": 0,
        "arena_version": "0",
    }
    network = build(inputs, (8,), scored=True)
    for actor, needle in (("cnn", "actor must be mlp, or moves"), ("mlp", "does not match")):
        path = tmp_path / f"{actor}.pt"
        checkpoint.save(path, {**meta, "actor": actor}, network)
        with pytest.raises(CheckpointError, match=needle):
            checkpoint.load(path)
    checkpoint.save(tmp_path / "ok.pt", {**meta, "actor": "moves"}, network)
    assert checkpoint.load(tmp_path / "ok.pt")[1].scored


def test_the_standing_counts_grow_while_an_enemy_stays_and_restart_when_it_moves(monkeypatch):
    from arena_cli.engine.lockstep import Lockstep
    from arena_cli.learn.ppo import actor
    from arena_cli.learn.ppo.memory import STILL_HORIZON, Inputs
    from arena_cli.learn.ppo.network import ActorCritic
    from arena_cli.learn.views import View
    from tests.test_views import ICRA, four_cells

    seen = []
    monkeypatch.setattr(
        actor, "drawn", lambda net, x, u: (seen.append(x[:, -2:].copy()), np.zeros((1, 2), int))[1]
    )
    inputs = Inputs(View.parse("tactical"), still=True)
    player = actor.Actor(ActorCritic(inputs.width, (8,)), inputs)
    state = next(
        c
        for c in (four_cells(ICRA, s) for s in range(100))
        if not ICRA.attack[c[:2]][:, c[2:]].any() and ICRA.move[c[2], 4] != c[2]
    )
    batch = Lockstep(ICRA, state[None], max_steps=20)
    player.reset(ICRA, "blue", [np.random.default_rng(0)])
    for red1 in (0, 0, 0, 4):  # red 1 stands three steps, then moves right; red 2 stands
        player.act(batch.observe("blue"))
        batch.step(np.array([[0, 0, red1, 0]]))
    player.act(batch.observe("blue"))
    counts = np.concatenate(seen) * STILL_HORIZON
    assert counts.round().tolist() == [[0, 0], [1, 1], [2, 2], [3, 3], [0, 4]]
    player.reset_rows(np.array([0]), [np.random.default_rng(1)])
    player.act(batch.observe("blue"))
    assert seen[-1].tolist() == [[0.0, 0.0]]  # a new match: nothing stood yet


def test_an_enemy_out_of_sight_has_stood_for_no_step():
    from arena_cli.learn.ppo.memory import STILL_HORIZON, Inputs
    from arena_cli.learn.views import View

    memory = Inputs(View.parse("tactical"), still=True).memory(1)
    rows, now, cells = np.array([0]), np.zeros((1, memory.history.shape[2])), np.array([[5, 9]])
    for sees, expect in (([True, True], [0, 0]), ([True, False], [1, 0]), ([True, True], [2, 0])):
        shown = memory.show(rows, now, cells, np.array([sees]))
        memory.remember()
        assert (shown[0, -2:] * STILL_HORIZON).round().tolist() == expect


def test_init_starts_a_new_training_from_another_s_weights_and_refuses_another_network(
    tmp_path, monkeypatch
):
    from arena_cli.learn.ppo import trainer

    first = tmp_path / "a.pt"
    made = invoke(*SHORT, "--steps", "512", "--out", str(first), "--no-tensorboard")
    assert made.exit_code == 0, made.output
    _, network, _, sha = checkpoint.load(first)
    began = []
    real = trainer.PPOTrainer._init

    def seen(self, init):
        real(self, init)
        began.append({k: v.clone() for k, v in self.network.state_dict().items()})

    monkeypatch.setattr(trainer.PPOTrainer, "_init", seen)
    second = tmp_path / "b.pt"
    other_pool = [*SHORT]
    other_pool[other_pool.index("--opponents") + 1] = "stop:1"
    done = invoke(
        *other_pool, "--steps", "512", "--init", str(first), "--out", str(second),
        "--no-tensorboard",
    )  # fmt: skip
    assert done.exit_code == 0, done.output
    assert all(torch.equal(began[0][k], v) for k, v in network.state_dict().items())
    meta = checkpoint.load(second)[0]
    assert meta["init"]["sha256"] == sha and meta["steps_trained"] == 512
    narrower = [*SHORT]
    narrower[narrower.index("--hidden") + 1] = "8"
    for args, needle in (
        ([*narrower], "is not this training's"),
        ([*SHORT, "--resume", str(first)], "give one"),
    ):
        refused = invoke(
            *args, "--steps", "512", "--init", str(first), "--out", str(tmp_path / "c.pt")
        )
        assert refused.exit_code == 2 and needle in one_error_line(refused), refused.output
    dqn = invoke("train", "--init", str(first), "--steps", "10", "--out", str(tmp_path / "d.pt"))
    assert "is a PPO option" in one_error_line(dqn)


def test_an_enemy_is_unmoved_once_seen_until_it_is_seen_anywhere_else():
    from arena_cli.learn.ppo.memory import Inputs
    from arena_cli.learn.views import View

    memory = Inputs(View.parse("tactical"), unmoved=True).memory(1)
    rows, now = np.array([0]), np.zeros((1, memory.history.shape[2]))
    flags = []
    for cells, sees in (
        ([5, 9], [False, False]),  # not seen yet: not known to stand
        ([5, 9], [True, False]),
        ([5, 7], [True, True]),  # enemy 2 first seen on 7
        ([5, 8], [False, True]),  # enemy 2 moved; enemy 1 out of sight keeps its flag
        ([5, 7], [True, True]),  # back on its first cell: it has moved all the same
    ):
        flags.append(memory.show(rows, now, np.array([cells]), np.array([sees]))[0, -2:].tolist())
        memory.remember()
    assert flags == [[0, 0], [1, 0], [1, 1], [1, 0], [1, 0]]
    memory.reset(rows)
    assert memory.show(rows, now, np.array([[5, 7]]), np.array([[False, False]]))[
        0, -2:
    ].tolist() == [0, 0]


def test_the_clock_counts_each_match_s_steps_left_down_from_the_horizon(monkeypatch):
    from arena_cli.engine.lockstep import Lockstep
    from arena_cli.learn.ppo import actor
    from arena_cli.learn.ppo.memory import Inputs
    from arena_cli.learn.ppo.network import ActorCritic
    from arena_cli.learn.views import HORIZON, View
    from tests.test_views import ICRA, four_cells

    seen = []
    monkeypatch.setattr(
        actor, "drawn", lambda net, x, u: (seen.append(x[:, -1].copy()), np.zeros((2, 2), int))[1]
    )
    inputs = Inputs(View.parse("tactical"), clock=True)
    player = actor.Actor(ActorCritic(inputs.width, (8,)), inputs)
    state = np.stack([four_cells(ICRA, s) for s in range(2)])
    batch = Lockstep(ICRA, state, max_steps=HORIZON + 1)
    player.reset(ICRA, "blue", [np.random.default_rng(i) for i in range(2)])
    for step in range(4):
        player.act(batch.observe("blue"))
        batch.step(np.zeros((2, 4), int))
        if step == 1:  # match 1 begins again: its clock with it
            batch.restart(np.array([1]), state[1:])
            player.reset_rows(np.array([1]), [np.random.default_rng(9)])
    left = (np.array(seen) * HORIZON).round().tolist()
    assert left == [[64, 64], [64, 64], [63, 64], [62, 64]]


def test_with_the_clock_a_timeout_ends_the_learner_s_episode_and_without_it_is_bootstrapped(
    tmp_path, monkeypatch
):
    from arena_cli.learn.ppo.league import League

    asked = []
    real = League.final_views
    monkeypatch.setattr(
        League, "final_views", lambda self, cut: (asked.append(1), real(self, cut))[1]
    )
    for clock, called in (("--clock", False), ("--no-clock", True)):
        asked.clear()
        made = invoke(
            *SHORT,
            clock,
            "--max-steps",
            "6",
            "--steps",
            "512",
            "--out",
            str(tmp_path / f"{clock}.pt"),
            "--no-tensorboard",
        )
        assert made.exit_code == 0, made.output
        assert bool(asked) is called, clock


def test_the_actor_sees_the_views_before_as_the_training_kept_them(monkeypatch):
    from arena_cli.engine.lockstep import Lockstep
    from arena_cli.learn.ppo import actor
    from arena_cli.learn.ppo.memory import Inputs
    from arena_cli.learn.ppo.network import ActorCritic
    from arena_cli.learn.views import TACTICAL_SIZE, View, ViewKind, robot_views
    from tests.test_views import ICRA, four_cells

    view = View(ViewKind.TACTICAL)
    seen = []
    monkeypatch.setattr(
        actor, "drawn", lambda net, x, u: (seen.append(x), np.zeros((len(x), 2), int))[1]
    )
    width = 2 * TACTICAL_SIZE
    player = actor.Actor(ActorCritic(3 * width, (8,)), Inputs(view, 3))
    batch = Lockstep(ICRA, np.stack([four_cells(ICRA, s) for s in range(4)]), max_steps=20)
    player.reset(ICRA, "blue", [np.random.default_rng(i) for i in range(4)])
    views = []
    for _ in range(3):
        obs = batch.observe("blue")
        views.append(robot_views(view, ICRA, obs.own_cells, obs.enemy_cells).reshape(4, -1))
        player.act(obs)
        batch.step(np.random.default_rng(len(views)).integers(0, 5, (4, 4)))
    zero = np.zeros_like(views[0])
    assert np.array_equal(seen[0], np.concatenate([zero, zero, views[0]], 1))
    assert np.array_equal(seen[2], np.concatenate(views, 1))
    player.reset_rows(np.array([1]), [np.random.default_rng(9)])
    obs = batch.observe("blue")
    player.act(obs)
    assert not seen[3][1, : 2 * width].any() and seen[3][0, :width].any()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--minibatches", "300"], "fewer than 2"),  # 16 x 32 samples: minibatches of 1
        (["--eval-maps", "gen:5..3"], "--eval-maps gen:5..3: a range"),
        (["--envs", "100000", "--rollout", "10000"], "over the 8.0 GiB limit"),
    ],
)
def test_ppo_settings_that_would_fail_later_are_refused_first(tmp_path, args, needle):
    result = invoke(*SHORT, "--steps", "512", "--out", str(tmp_path / "m.pt"), *args)
    assert needle in one_error_line(result)


def test_a_resumed_training_replaces_no_file_that_is_not_its_log(tmp_path):
    out = tmp_path / "m.pt"
    assert invoke(*SHORT, "--steps", "512", "--out", str(out), "--no-tensorboard").exit_code == 0
    other = tmp_path / "notes.csv"
    other.write_text("mine\n")
    result = invoke(
        *SHORT,
        "--steps",
        "1024",
        "--resume",
        str(out),
        "--log",
        str(other),
        "--out",
        str(tmp_path / "b.pt"),
        "--no-tensorboard",
    )
    assert "--log" in one_error_line(result) and other.read_text() == "mine\n"


def test_plot_training_gives_each_opponent_one_colour_across_logs(tmp_path, monkeypatch):
    # regression: colours were picked by (log + curve) index, so one log's second opponent
    # and another log's first shared a colour
    from arena_cli.output import plots

    header = "steps,mean_episode_reward,policy_loss,value_loss,entropy"
    logs = []
    for name, pool in (("a", ["stop", "scripted:focus"]), ("b", ["scripted:focus", "stop"])):
        path = tmp_path / f"{name}.csv"
        extra = ",".join(f"points:{p}" for p in pool)
        path.write_text(
            f"{header},{extra}\n512,0.1,0.0,0.0,2.0,0.5,0.6\n1024,0.2,0.0,0.0,1.9,0.7,0.8\n"
        )
        logs.append(path)
    figures = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, out: figures.append(fig))
    plots.plot_training(logs, tmp_path / "c.png")
    panel = figures[0].axes[2]  # points in training, each opponent
    colour = {line.get_label(): line.get_color() for line in panel.get_lines()}
    assert colour["a stop"] == colour["b stop"] != colour["a scripted:focus"]
    assert colour["a scripted:focus"] == colour["b scripted:focus"]
