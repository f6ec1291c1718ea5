"""DQN training: many episodes in lockstep on the batched engine, prioritized replay.

Top to bottom: seeding, the lockstep environment, the update, the loop with its log.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch
from torch import nn

from arena_cli import __version__, atomic
from arena_cli.arena import Arena, build_arena
from arena_cli.dqn import N_ACTIONS, OBS_LAYOUT, checkpoint
from arena_cli.dqn.config import TrainConfig
from arena_cli.dqn.features import observe
from arena_cli.dqn.network import QNetwork
from arena_cli.dqn.replay import PrioritizedReplay
from arena_cli.dqn.rewards import reward
from arena_cli.engine import play_batch, resolve_moves, spawn, two_vs_one
from arena_cli.errors import UsageError
from arena_cli.goals import choose_stag, stag_and_hare
from arena_cli.mapfile import load_map
from arena_cli.policy import Observation
from arena_cli.registry import make_policy
from arena_cli.seeds import match_seed

LOG_COLUMNS = ("steps", "episodes", "mean_episode_reward", "mean_loss", "mean_td_error",
               "epsilon", "eval_2v1_rate", "updates", "elapsed_s")  # fmt: skip
EVAL_BASE_SEED = 1_000_003  # fixed evaluation spawns, apart from any run's seeds


@dataclass
class Progress:
    steps: int
    total: int
    episodes: int
    mean_reward: float
    epsilon: float
    eval_rate: float | None


class LockstepEnv:
    """`n` training episodes of the blue team against an opponent, reset one by one."""

    def __init__(self, arena: Arena, cfg: TrainConfig, rng: np.random.Generator) -> None:
        self.arena, self.cfg, self.rng = arena, cfg, rng
        self.n = cfg.envs
        self.max_steps = cfg.max_steps or arena.spec.max_steps
        self.opponent = make_policy(cfg.opponent)
        seeds = rng.integers(0, 2**63, size=self.n)
        self.opponent.reset(arena, "red", [np.random.default_rng(int(s)) for s in seeds])
        self.cells = np.stack([spawn(arena, rng) for _ in range(self.n)])
        self.t = np.zeros(self.n, dtype=np.int64)
        self.clock = 0  # lockstep steps, the opponent's step counter
        self.kind = cfg.resolved_reward()

    def observe(self) -> np.ndarray:
        return observe(self.arena, self.cells[:, :2], self.cells[:, 2:], self.cfg.model)

    def step(self, blue: np.ndarray):
        """Advance every episode; returns (next_obs, rewards, terminal, done, success)."""
        arena, cells = self.arena, self.cells
        red_obs = Observation(self.clock, "red", cells[:, 2:], cells[:, :2],
                              np.ones(self.n, bool), arena)  # fmt: skip
        red = np.asarray(self.opponent.act(red_obs), dtype=np.int64)
        stag, hare = stag_and_hare(cells[:, 2:], choose_stag(arena, cells[:, :2], cells[:, 2:]))
        moved = resolve_moves(arena.move, cells, np.concatenate([blue, red], axis=1))
        rewards = reward(arena, self.kind, moved[:, :2], stag, hare)
        success, _ = two_vs_one(arena.attack, moved)
        self.t += 1
        self.clock += 1
        done = success | (self.t >= self.max_steps)
        next_obs = observe(arena, moved[:, :2], moved[:, 2:], self.cfg.model)
        for e in np.flatnonzero(done):
            moved[e] = spawn(arena, self.rng)
            self.t[e] = 0
        self.cells = moved
        return next_obs, rewards, success, done, success


def greedy_eval(arena: Arena, network: QNetwork, meta: dict, cfg: TrainConfig) -> float:
    """Blue's 2 vs 1 rate of the greedy network against the opponent on fixed seeds."""
    from arena_cli.policies.dqn import DQNPolicy

    seeds = [match_seed(EVAL_BASE_SEED, 0, i) for i in range(cfg.eval_matches)]
    network.eval()
    result = play_batch(arena, DQNPolicy(network=network, meta=meta), make_policy(cfg.opponent),
                        seeds, max_steps=cfg.max_steps or None)  # fmt: skip
    network.train()
    return float(result.blue_success.mean())


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training: the checkpoint so far was saved, for --resume."""

    def __init__(self, out: Path, steps: int) -> None:
        super().__init__(out, steps)
        self.out, self.steps = out, steps


class Trainer:
    """The state of one training run; `run` advances it, `save` writes it at any moment."""

    def __init__(self, cfg: TrainConfig, log: Path, resume: Path | None) -> None:
        cfg.check()
        torch.set_num_threads(cfg.threads)  # small nets: threads cost more than they give
        torch.manual_seed(cfg.seed)
        self.cfg, self.log = cfg, log
        self.rng = np.random.default_rng(cfg.seed)
        self.spec = load_map(cfg.map)
        self.arena = build_arena(self.spec)
        self.arena.goal_path  # noqa: B018 - the stag rule's table, built before the clock starts
        self.n_actions, self.obs_dim = N_ACTIONS[cfg.model], 8
        self.agents = 1 if cfg.model == "model2" else 2
        self.network = QNetwork(self.obs_dim, self.n_actions, cfg.hidden_sizes(), cfg.dueling)
        self.optimizer = torch.optim.Adam(self.network.parameters(), lr=cfg.lr, fused=True)
        self.steps = self.episodes = self.updates = 0
        if resume is not None:
            self._load(resume)
        self.target = copy.deepcopy(self.network)
        self.target.eval()
        self.env = LockstepEnv(self.arena, cfg, self.rng)
        self.replay = PrioritizedReplay(cfg.buffer_size, self.obs_dim, cfg.alpha)
        self.meta = _meta(cfg, self.spec, self.obs_dim, self.n_actions, self.steps,
                          self.episodes, self.updates)  # fmt: skip
        self.rows: list[list] = []
        self.eval_rate: float | None = None
        self.huber = nn.SmoothL1Loss(reduction="none")
        self.started = time.perf_counter()

    def _load(self, resume: Path) -> None:
        meta, loaded, data = checkpoint.load(resume)
        if meta["model"] != self.cfg.model or tuple(meta["hidden"]) != self.cfg.hidden_sizes():
            raise UsageError(
                f"--resume {resume}: it holds {meta['model']} with layers "
                f"{meta['hidden']}; train it with the same --model and --hidden"
            )
        self.network.load_state_dict(loaded.state_dict())
        if "optimizer" in data:
            self.optimizer.load_state_dict(data["optimizer"])
        self.steps, self.episodes = int(meta["steps_trained"]), int(meta.get("episodes", 0))
        self.updates = int(meta.get("updates", 0))

    def run(self, progress: Callable[[Progress], None] | None = None) -> None:
        cfg, env, rng, agents, obs_dim = self.cfg, self.env, self.rng, self.agents, self.obs_dim
        obs = env.observe()
        returns = np.zeros(env.n, dtype=np.float64)
        finished: list[float] = []
        losses: list[float] = []
        tds: list[float] = []
        last_target = self.steps
        next_log = (self.steps // cfg.log_every + 1) * cfg.log_every
        loop = 0
        while self.steps < cfg.steps:
            eps = _epsilon(cfg, self.steps)
            with torch.inference_mode():
                q = self.network(torch.from_numpy(obs.reshape(-1, obs_dim))).numpy()
            greedy = q.argmax(axis=1).reshape(env.n, agents)
            explore = rng.random((env.n, agents)) < eps
            chosen = np.where(explore, rng.integers(0, self.n_actions, size=(env.n, agents)),
                              greedy)  # fmt: skip
            blue = np.stack([chosen[:, 0] // 5, chosen[:, 0] % 5], 1) if agents == 1 else chosen
            next_obs, rewards, terminal, done, _ = env.step(blue)
            if agents == 1:
                self.replay.add(obs[:, 0], chosen[:, 0], rewards.sum(axis=1), next_obs[:, 0],
                                terminal)  # fmt: skip
                returns += rewards.sum(axis=1) / 2  # per robot, comparable across models
            else:
                self.replay.add(obs.reshape(-1, obs_dim), chosen.reshape(-1), rewards.reshape(-1),
                                next_obs.reshape(-1, obs_dim), np.repeat(terminal, 2))  # fmt: skip
                returns += rewards.mean(axis=1)
            finished.extend(returns[done].tolist())
            returns[done] = 0.0
            self.episodes += int(done.sum())
            obs = env.observe()
            self.steps += env.n
            loop += 1
            if (self.steps >= cfg.learning_starts and loop % cfg.train_every == 0
                    and len(self.replay) > 0):  # fmt: skip
                beta = cfg.beta_start + (1.0 - cfg.beta_start) * min(1.0, self.steps / cfg.steps)
                loss, td = _update(self.network, self.target, self.optimizer, self.replay, cfg,
                                   beta, rng, self.huber)  # fmt: skip
                losses.append(loss)
                tds.append(td)
                self.updates += 1
            if self.steps - last_target >= cfg.target_update:
                self.target.load_state_dict(self.network.state_dict())
                last_target = self.steps
            if self.steps >= next_log or self.steps >= cfg.steps:
                next_log += cfg.log_every
                self.meta.update(steps_trained=self.steps)
                self.eval_rate = greedy_eval(self.arena, self.network, self.meta, cfg)
                mean_reward = float(np.mean(finished)) if finished else float("nan")
                self.rows.append([self.steps, self.episodes, _f(mean_reward), _f(_mean(losses)),
                                  _f(_mean(tds)), _f(eps), _f(self.eval_rate), self.updates,
                                  _f(time.perf_counter() - self.started)])  # fmt: skip
                atomic.write_csv(self.log, LOG_COLUMNS, self.rows)
                finished, losses, tds = [], [], []
            if progress and (loop % 50 == 0 or self.steps >= cfg.steps):
                recent = float(np.mean(finished)) if finished else float("nan")
                progress(Progress(self.steps, cfg.steps, self.episodes, recent, eps,
                                  self.eval_rate))  # fmt: skip

    def save(self, out: Path, interrupted: bool = False) -> dict:
        wall = time.perf_counter() - self.started
        self.meta.update(steps_trained=self.steps, episodes=self.episodes, updates=self.updates,
                         eval_2v1_rate=self.eval_rate, wall_time_s=round(wall, 2),
                         env_steps_per_s=round((self.steps - int(self.meta["resumed_from"]))
                                               / max(wall, 1e-9), 1),
                         trained_utc=datetime.now(UTC).isoformat(timespec="seconds"),
                         interrupted=interrupted)  # fmt: skip
        checkpoint.save(out, self.meta, self.network, self.optimizer)
        return self.meta


def train(
    cfg: TrainConfig,
    out: Path,
    log: Path,
    resume: Path | None = None,
    progress: Callable[[Progress], None] | None = None,
) -> dict:
    """Train, write the checkpoint and the CSV log, and return the checkpoint's metadata.

    On Ctrl-C the checkpoint so far is saved, and TrainingInterrupted says where.
    """
    return train_to_end(Trainer(cfg, log, resume), out, progress)


def train_to_end(trainer: Trainer, out: Path, progress: Callable[[Progress], None] | None = None
                 ) -> dict:  # fmt: skip
    """Run a prepared trainer to its last step and save; on Ctrl-C save and say so."""
    try:
        trainer.run(progress)
    except KeyboardInterrupt:
        trainer.save(out, interrupted=True)
        raise TrainingInterrupted(out, trainer.steps) from None
    return trainer.save(out)


def _update(network, target, optimizer, replay, cfg, beta, rng, huber) -> tuple[float, float]:
    index, weights, (o, a, r, o2, d) = replay.sample(cfg.batch_size, beta, rng)
    o, o2 = torch.from_numpy(o), torch.from_numpy(o2)
    a, r, d = torch.from_numpy(a), torch.from_numpy(r), torch.from_numpy(d)
    q = network(o).gather(1, a[:, None]).squeeze(1)
    with torch.no_grad():
        if cfg.double:
            best = network(o2).argmax(dim=1, keepdim=True)
            q_next = target(o2).gather(1, best).squeeze(1)
        else:
            q_next = target(o2).max(dim=1).values
        y = r + cfg.gamma * (1.0 - d) * q_next
    td = q - y
    loss = (torch.from_numpy(weights) * huber(q, y)).mean()
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    nn.utils.clip_grad_norm_(network.parameters(), cfg.grad_clip)
    optimizer.step()
    td_abs = td.detach().abs().numpy()
    replay.update(index, td_abs)
    return float(loss.item()), float(td_abs.mean())


def _epsilon(cfg: TrainConfig, steps: int) -> float:
    span = max(1.0, cfg.eps_fraction * cfg.steps)
    return cfg.eps_start + (cfg.eps_end - cfg.eps_start) * min(1.0, steps / span)


def _mean(xs: list[float]) -> float:
    return float(np.mean(xs)) if xs else float("nan")


def _f(x: float | None) -> str:
    return "" if x is None or x != x else f"{x:.6g}"


def _meta(cfg, spec, obs_dim, n_actions, steps, episodes, updates) -> dict:
    return {
        "model": cfg.model, "obs_dim": obs_dim, "n_actions": n_actions,
        "obs_layout": OBS_LAYOUT, "hidden": list(cfg.hidden_sizes()), "dueling": cfg.dueling,
        "double": cfg.double, "reward": cfg.resolved_reward(), "map_name": spec.name,
        "map_sha256": spec.sha256, "opponent": cfg.opponent, "steps_trained": steps,
        "episodes": episodes, "updates": updates, "resumed_from": steps, "seed": cfg.seed,
        "config": asdict(cfg), "arena_version": __version__,
    }  # fmt: skip
