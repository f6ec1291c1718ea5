"""DQN training: many episodes in lockstep (`arena_cli.learn.episodes`), prioritized replay.

Top to bottom: the training environment (each episode restarted as soon as it ends), the
trainer's loop (act, remember, learn, log), the update. An episode ends as a match does, on
either team's 2 vs 1 (terminal) or at max_steps (cut, bootstrapped).
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch
from torch import nn

from arena_cli import __version__
from arena_cli.base import atomic
from arena_cli.base.codes import Observability, Team
from arena_cli.base.errors import PolicyFailure, UsageError
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine import guard
from arena_cli.engine.lockstep import Lockstep, PolicyCrash, spawn
from arena_cli.engine.opponent import BatchedOpponent, OpponentFailure
from arena_cli.engine.prepare import read_map
from arena_cli.learn.dqn import ACTIONS_PER_MODEL, OBS_LAYOUT, Model, Payoff, checkpoint
from arena_cli.learn.dqn.config import TrainConfig
from arena_cli.learn.dqn.features import agents
from arena_cli.learn.dqn.greedy import decode, evaluate, greedy_choice
from arena_cli.learn.dqn.log import LOG_COLUMNS, rows_up_to
from arena_cli.learn.dqn.memory import PrioritizedReplay
from arena_cli.learn.dqn.network import QNetwork
from arena_cli.learn.episodes import Episodes, Starts
from arena_cli.learn.views import POSITIONS, layout
from arena_cli.world.arena import Arena
from arena_cli.world.mapfile import MapSpec


@dataclass
class Progress:
    """What a training tells its progress bar, every 50 lockstep steps and at the end."""

    steps: int
    total: int
    episodes: int
    mean_reward: float
    epsilon: float
    eval_rate: float | None


class TrainingEnv:
    """`cfg.envs` episodes of the blue team (the learner) against the opponent, in lockstep,
    on the one episode loop (`Episodes`); every new match is drawn from the training's
    generator, and an episode restarts in the step that ends it."""

    def __init__(
        self, arena: Arena, cfg: TrainConfig, rng: np.random.Generator, timeout: float | None
    ) -> None:
        self.arena, self.cfg, self.rng = arena, cfg, rng
        self.n = cfg.envs
        self.kind = cfg.resolved_reward()
        self.episodes = Episodes(
            self.n,
            arena,
            Team.BLUE,
            cfg.opponent,
            cfg.max_steps or arena.spec.max_steps,
            cfg.observability,
            self.kind,
            cfg.payoff,
            timeout,
            cfg.view(),
            cfg.rule_set,
        )
        # the first draw is in this order (spawns, the opponent's generators, the lidar's
        # seeds) and a restart's in another: as trainings always drew, so a seed trains as before
        spawns = self._spawns(self.n)
        rngs = self._rngs(self.n)
        self.episodes.restart(np.arange(self.n), Starts(spawns, self._sensing_seeds(self.n), rngs))

    @property
    def batch(self) -> Lockstep:
        assert self.episodes.batch is not None
        return self.episodes.batch

    @property
    def opponent(self) -> BatchedOpponent:
        assert self.episodes.opponent is not None
        return self.episodes.opponent

    def _spawns(self, n: int) -> np.ndarray:
        return np.stack([spawn(self.arena, self.rng) for _ in range(n)])

    def _sensing_seeds(self, n: int) -> np.ndarray | None:
        """Seeds for the lidar's noise and combat's hits; drawn only where they are used, so
        that the other trainings go exactly as before."""
        hits = not self.cfg.rule_set.hits_for_sure
        if Observability(self.cfg.observability) is not Observability.LIDAR and not hits:
            return None
        return self.rng.integers(0, 2**63, size=n).astype(np.uint64)

    def _rngs(self, n: int) -> list[np.random.Generator]:
        return [np.random.default_rng(int(s)) for s in self.rng.integers(0, 2**63, size=n)]

    def observe(self) -> np.ndarray:
        """The learner's (N, agents, obs_dim) features: its robots' views of the enemies as
        it knows them (`arena_cli.learn.dqn.features.agents`)."""
        return agents(self.episodes.features(), self.cfg.model, self.cfg.view())

    def step(self, blue: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance every episode; (next features, rewards, terminal, done); restart the done."""
        step = self.episodes.step(blue)
        result = step.result
        terminal, done = result.ended, result.ended | result.timed_out
        next_obs = self.observe()
        rows = np.flatnonzero(done)
        if len(rows):
            spawns = self._spawns(len(rows))
            seeds = self._sensing_seeds(len(rows))
            self.episodes.restart(rows, Starts(spawns, seeds, self._rngs(len(rows))))
        return next_obs, step.rewards, terminal, done


def greedy_eval(
    arena: Arena,
    network: QNetwork,
    meta: dict,
    cfg: TrainConfig,
    timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
) -> float:
    """Blue's 2 vs 1 rate of the greedy network against the opponent on fixed seeds."""
    return evaluate(
        arena,
        network,
        meta,
        cfg.opponent,
        cfg.eval_matches,
        cfg.max_steps or None,
        cfg.observability,
        timeout,
        cfg.rule_set,
    )


@dataclass
class _Window:
    """What the log's next row averages: the episodes finished, losses and TD errors since
    the last row."""

    finished: list[float] = field(default_factory=list)
    losses: list[float] = field(default_factory=list)
    tds: list[float] = field(default_factory=list)


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training: the checkpoint so far was saved, for --resume."""

    def __init__(self, out: Path, steps: int) -> None:
        super().__init__(out, steps)
        self.out, self.steps = out, steps


class Trainer:
    """The state of one training run; `run` advances it, `save` writes it at any moment."""

    def __init__(
        self,
        cfg: TrainConfig,
        log: Path,
        resume: Path | None,
        timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
    ) -> None:
        cfg.check()
        torch.set_num_threads(cfg.threads)  # small nets: threads cost more than they give
        torch.manual_seed(cfg.seed)
        self.cfg, self.log, self.timeout = cfg, log, timeout
        self.rng = np.random.default_rng(cfg.seed)
        self.arena = read_map(cfg.map, cfg.lidar).arena()
        self.spec = self.arena.spec
        self.arena.goal_path  # noqa: B018 - the stag rule's table, built before the clock starts
        self.n_actions, self.obs_dim = ACTIONS_PER_MODEL[cfg.model], cfg.obs_dim()
        self.agents = 1 if cfg.model is Model.MODEL2 else 2
        self.network = QNetwork(self.obs_dim, self.n_actions, cfg.hidden_sizes(), cfg.dueling)
        self.optimizer = torch.optim.Adam(self.network.parameters(), lr=cfg.lr, fused=True)
        self.steps = self.episodes = self.updates = 0
        if resume is not None:
            self._load(resume)
        self.target = copy.deepcopy(self.network)
        self.target.eval()
        try:
            self.env = TrainingEnv(self.arena, cfg, self.rng, timeout)
        except OpponentFailure as exc:
            raise PolicyFailure(
                f"opponent {cfg.opponent} {exc.detail} before training started"
            ) from None
        self.replay = PrioritizedReplay(cfg.buffer_size, self.obs_dim, cfg.alpha)
        self.meta = _meta(
            cfg, self.spec, self.obs_dim, self.n_actions, self.steps, self.episodes, self.updates
        )
        # a resumed training goes on in its log: the rows up to its checkpoint's steps
        self.rows: list[list] = rows_up_to(log, self.steps) if resume is not None else []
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
        # what it learned from must not change under it (checkpoints from before an option
        # existed were trained with its default)
        config = meta.get("config") if isinstance(meta.get("config"), dict) else {}
        trained = {
            # first: under other rules the view differs too, but the rules are the reason
            "rules": config.get("rules", "stag-hunt"),
            "reward": meta.get("reward"),
            "payoff": meta.get("payoff", Payoff.EVERY_STEP.value),
            "observability": meta.get("observability", Observability.FULL.value),
            "lidar": config.get("lidar", ""),
            "observation": meta.get("observation", str(POSITIONS)),
        }
        now = {
            "rules": self.cfg.rules,
            "reward": str(self.cfg.resolved_reward()),
            "payoff": str(self.cfg.payoff),
            "observability": str(self.cfg.observability),
            "lidar": self.cfg.lidar,
            "observation": str(self.cfg.view()),
        }
        for name, value in trained.items():
            if value is not None and str(value) != now[name]:
                raise UsageError(
                    f"--resume {resume}: it was trained with --{name} {value or '(none)'}, "
                    f"not {now[name] or '(none)'}; resume it with the same --{name}"
                )
        self.network.load_state_dict(loaded.state_dict())
        counts = {k: meta.get(k, 0) for k in checkpoint.COUNTS}  # checked as it was loaded
        checkpoint.check_steps_left(resume, counts["steps_trained"], self.cfg.steps)
        trained_on = meta.get("map_sha256")
        if trained_on is not None and trained_on != self.spec.sha256:
            raise UsageError(
                f"--resume {resume}: it was trained on map {str(meta.get('map_name'))[:64]}, "
                f"not on {self.spec.name}; resume it with that --map"
            )
        if "optimizer" in data:
            try:
                self.optimizer.load_state_dict(data["optimizer"])
            except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
                raise UsageError(
                    f"--resume {resume}: its optimizer state cannot be read ({type(exc).__name__})"
                ) from None
        self.steps, self.episodes = counts["steps_trained"], counts["episodes"]
        self.updates = counts["updates"]

    def run(self, progress: Callable[[Progress], None] | None = None) -> None:
        """Train up to `cfg.steps`: act, remember, learn, copy the target, log, report."""
        cfg, env = self.cfg, self.env
        obs = env.observe()
        returns = np.zeros(env.n, dtype=np.float64)  # each episode's so far, per robot
        window = _Window()
        last_target = self.steps
        next_log = (self.steps // cfg.log_every + 1) * cfg.log_every
        loop = 0
        while self.steps < cfg.steps:
            guard.raise_if_stopped()
            eps = _epsilon(cfg, self.steps)
            chosen = self._choose(obs, eps)
            next_obs, rewards, terminal, done = env.step(decode(chosen, cfg.model))
            returns += self._remember(obs, chosen, rewards, next_obs, terminal)
            window.finished.extend(returns[done].tolist())
            returns[done] = 0.0
            self.episodes += int(done.sum())
            obs = env.observe()  # the restarted episodes' first features
            self.steps += env.n
            loop += 1
            if (
                self.steps >= cfg.learning_starts
                and loop % cfg.train_every == 0
                and len(self.replay) > 0
            ):
                self._learn(window)
            if self.steps - last_target >= cfg.target_update:
                self.target.load_state_dict(self.network.state_dict())
                last_target = self.steps
            if self.steps >= next_log or self.steps >= cfg.steps:
                next_log += cfg.log_every
                self._log_row(window, eps)
                window = _Window()
            if progress and (loop % 50 == 0 or self.steps >= cfg.steps):
                recent = _mean(window.finished)
                progress(
                    Progress(self.steps, cfg.steps, self.episodes, recent, eps, self.eval_rate)
                )

    def _choose(self, obs: np.ndarray, eps: float) -> np.ndarray:
        """(N, agents) actions, epsilon-greedy (both draws made every step, as ever)."""
        n, agents = self.env.n, self.agents
        greedy = greedy_choice(self.network, obs)
        explore = self.rng.random((n, agents)) < eps
        return np.where(explore, self.rng.integers(0, self.n_actions, size=(n, agents)), greedy)

    def _remember(
        self,
        obs: np.ndarray,
        chosen: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminal: np.ndarray,
    ) -> np.ndarray:
        """Store the step's transitions; return each episode's reward per robot (comparable
        across models): model 2 learns from the team's, the others from each robot's."""
        if self.agents == 1:
            team = rewards.sum(axis=1)
            self.replay.add(obs[:, 0], chosen[:, 0], team, next_obs[:, 0], terminal)
            return team / 2
        d = self.obs_dim
        self.replay.add(
            obs.reshape(-1, d),
            chosen.reshape(-1),
            rewards.reshape(-1),
            next_obs.reshape(-1, d),
            np.repeat(terminal, 2),
        )
        return rewards.mean(axis=1)

    def _learn(self, window: _Window) -> None:
        """One gradient update on a prioritized batch, its importance weights annealed."""
        cfg = self.cfg
        beta = cfg.beta_start + (1.0 - cfg.beta_start) * min(1.0, self.steps / cfg.steps)
        loss, td = _update(
            self.network,
            self.target,
            self.optimizer,
            self.replay,
            cfg,
            beta,
            self.rng,
            self.huber,
        )
        window.losses.append(loss)
        window.tds.append(td)
        self.updates += 1

    def _log_row(self, window: _Window, eps: float) -> None:
        """Evaluate the greedy network and write the log with one row more."""
        self.meta.update(steps_trained=self.steps)
        self.eval_rate = greedy_eval(self.arena, self.network, self.meta, self.cfg, self.timeout)
        self.rows.append(
            [
                self.steps,
                self.episodes,
                _f(_mean(window.finished)),
                _f(_mean(window.losses)),
                _f(_mean(window.tds)),
                _f(eps),
                _f(self.eval_rate),
                self.updates,
                _f(time.perf_counter() - self.started),
            ]
        )
        atomic.write_csv(self.log, LOG_COLUMNS, self.rows)

    def save(self, out: Path, interrupted: bool = False) -> dict:
        wall = time.perf_counter() - self.started
        self.meta.update(
            steps_trained=self.steps,
            episodes=self.episodes,
            updates=self.updates,
            eval_2v1_rate=self.eval_rate,
            wall_time_s=round(wall, 2),
            env_steps_per_s=round(
                (self.steps - int(self.meta["resumed_from"])) / max(wall, 1e-9), 1
            ),
            trained_utc=datetime.now(UTC).isoformat(timespec="seconds"),
            interrupted=interrupted,
        )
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


def train_to_end(
    trainer: Trainer, out: Path, progress: Callable[[Progress], None] | None = None
) -> dict:
    """Run a prepared trainer to its last step and save; on Ctrl-C, SIGTERM or a failing
    opponent, save the checkpoint so far and say so."""
    spec = trainer.cfg.opponent

    def stuck(detail: str, interrupted: bool) -> str:
        """The opponent ignored its deadline or Ctrl-C: save what is learnt, then say so."""
        trainer.save(out, interrupted=True)
        if interrupted:
            return (
                f"interrupted: opponent {spec} (red): {detail}; after {trainer.steps:,} steps, "
                f"saved {out}; continue with arena train --resume {out}"
            )
        return (
            f"opponent {spec} (red): {detail}, at training step {trainer.steps:,}; the "
            f"checkpoint so far is saved in {out}"
        )

    try:
        with guard.when_stuck(stuck):
            trainer.run(progress)
    except KeyboardInterrupt:
        trainer.save(out, interrupted=True)
        raise TrainingInterrupted(out, trainer.steps) from None
    except OpponentFailure as exc:
        trainer.save(out, interrupted=True)
        raise PolicyFailure(
            f"opponent {spec} (red) {exc.detail} at training step "
            f"{trainer.steps:,} (episode row {exc.row}); the checkpoint so far "
            f"is saved in {out}"
        ) from None
    except PolicyCrash as crash:
        trainer.save(out, interrupted=True)
        raise PolicyFailure(
            f"opponent {spec} ({crash.team}) {crash.detail} in the evaluation "
            f"at training step {trainer.steps:,}; the checkpoint so far is saved "
            f"in {out}"
        ) from None
    return trainer.save(out)


def _update(
    network: QNetwork,
    target: QNetwork,
    optimizer: torch.optim.Optimizer,
    replay: PrioritizedReplay,
    cfg: TrainConfig,
    beta: float,
    rng: np.random.Generator,
    huber: nn.Module,
) -> tuple[float, float]:
    """One step of (double) DQN on a prioritized batch; (loss, mean |TD error|)."""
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


def _meta(
    cfg: TrainConfig,
    spec: MapSpec,
    obs_dim: int,
    n_actions: int,
    steps: int,
    episodes: int,
    updates: int,
) -> dict:
    # plain JSON types only: a checkpoint is loaded with weights_only=True, which refuses enums
    return json.loads(
        json.dumps(
            {
                "model": cfg.model,
                "obs_dim": obs_dim,
                "n_actions": n_actions,
                "obs_layout": OBS_LAYOUT if cfg.view() == POSITIONS else layout(cfg.view()),
                "hidden": list(cfg.hidden_sizes()),
                "dueling": cfg.dueling,
                "double": cfg.double,
                "reward": cfg.resolved_reward(),
                "payoff": cfg.payoff,
                "map_name": spec.name,
                "map_sha256": spec.sha256,
                "opponent": cfg.opponent,
                "steps_trained": steps,
                "episodes": episodes,
                "updates": updates,
                "resumed_from": steps,
                "seed": cfg.seed,
                "config": checkpoint.recorded_config(asdict(cfg)),
                "arena_version": __version__,
                "observability": cfg.observability,
                "observation": str(cfg.view()),
                **({"rules": cfg.rules} if cfg.rule_set.combat else {}),
            }
        )
    )
