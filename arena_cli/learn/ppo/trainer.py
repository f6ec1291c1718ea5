"""PPO for arena's batched episodes (the design of CleanRL's single-file PPO): collect a
rollout of `rollout` steps from every row of the league, estimate advantages with GAE,
and take `epochs` passes of `minibatches` clipped-surrogate updates over it.

An episode ends as a match does, on either team's 2 vs 1 (terminal) or at max_steps: with
the clock in its view, a timeout is terminal too (the match is over, and the learner can
see it coming); without it, a cut (its last reward is bootstrapped with the critic's value
of its last view, as if the match went on). A group's draw
of a new map cuts its unfinished episodes at a rollout's end, where every row is
bootstrapped anyway.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from arena_cli import __version__
from arena_cli.base import atomic
from arena_cli.base.errors import ArenaError, PolicyFailure, UsageError
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine import guard
from arena_cli.engine.lockstep import PolicyCrash
from arena_cli.engine.opponent import OpponentFailure
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.learn.dqn.checkpoint import check_steps_left, recorded_config
from arena_cli.learn.dqn.log import rows_up_to
from arena_cli.learn.dqn.trainer import Progress, TrainingInterrupted
from arena_cli.learn.ppo import checkpoint
from arena_cli.learn.ppo.actor import Score, evaluate
from arena_cli.learn.ppo.config import Actor, PPOConfig
from arena_cli.learn.ppo.league import League
from arena_cli.learn.ppo.network import build, sample
from arena_cli.learn.ppo.pool import SELF, Pool, Snapshot, parse_pool
from arena_cli.learn.views import layout
from arena_cli.world.generate import expand_suites

BASE_COLUMNS = (
    "steps",
    "episodes",
    "updates",
    "mean_episode_reward",
    "policy_loss",
    "value_loss",
    "entropy",
    "approx_kl",
    "clip_fraction",
    "explained_variance",
    "lr",
    "env_steps_per_s",
    "step_s",
    "learn_s",
)


def log_columns(pool: Pool) -> tuple[str, ...]:
    """The log's columns: the base ones, the learner's 2 vs 1 rate and points against each
    opponent of the pool in training, then its points against each named one in the
    evaluations on held-out maps."""
    labels = [e.spec for e in pool.entries]
    return (
        *BASE_COLUMNS,
        *(f"2v1:{x}" for x in labels),
        *(f"points:{x}" for x in labels),
        *(f"eval:{x}" for x in pool.named()),
        "elapsed_s",
    )


@dataclass
class _Window:
    """What happened since the last log row."""

    returns: list[float] = field(default_factory=list)
    points: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    success: dict[str, list[bool]] = field(default_factory=lambda: defaultdict(list))
    losses: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    step_s: float = 0.0
    learn_s: float = 0.0
    steps: int = 0


class PPOTrainer:
    """The state of one PPO training; `run` advances it, `save` writes it at any moment."""

    def __init__(
        self,
        cfg: PPOConfig,
        log: Path,
        out: Path,
        resume: Path | None = None,
        timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
        tensorboard: Path | None = None,
        init: Path | None = None,
    ) -> None:
        cfg.check()
        self.cfg, self.log, self.out, self.timeout = cfg, log, out, timeout
        self.view = cfg.view()
        self.maps = expand_suites([cfg.map])
        self.eval_maps = _suite(cfg.eval_maps, "--eval-maps")
        for name in self.eval_maps:  # a bad one fails here, not at the first evaluation
            _read(name, cfg.lidar, "--eval-maps")
        _read(self.maps[0], cfg.lidar, "--map")
        overlap = sorted(set(self.maps) & set(self.eval_maps))
        if overlap:
            raise UsageError(
                f"--eval-maps must be maps the learner never trains on; {overlap[0]} is in "
                "--map too"
            )
        self.pool = Pool(parse_pool(cfg.opponents), cfg.self_play)
        for spec in self.pool.named():
            make_policy(spec, timeout)  # an unknown or broken spec fails here, not mid-training
        torch.manual_seed(cfg.seed)
        torch.set_num_threads(cfg.threads)
        self.rng = np.random.default_rng(cfg.seed)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.obs_dim = cfg.obs_dim()
        scored = cfg.actor_kind() is Actor.MOVES
        self.network = build(cfg.inputs(), cfg.hidden_sizes(), scored)
        self.optimizer = torch.optim.Adam(self.network.parameters(), lr=cfg.lr, eps=1e-5)
        self.steps = self.episodes = self.updates = 0
        self.rows: list[list[Any]] = []
        self.scores: dict[str, Score] = {}
        self.pool_dir = out.with_name(out.stem + "-pool")
        self.resumed_from = 0
        self.init: dict[str, Any] | None = None  # the checkpoint whose weights it began with
        if init is not None:
            self._init(init)
        self.recent: list[float] = []
        self.step_s = self.learn_s = 0.0  # this session's time stepping, and learning
        if resume is not None:
            self._load(resume)
        self.columns = log_columns(self.pool)
        self.writer = None
        if tensorboard is not None:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                raise UsageError(
                    "TensorBoard logs need the rl extra (pip install 'arena-cli[rl]'); "
                    "or train with --no-tensorboard"
                ) from None
            self.writer = SummaryWriter(str(tensorboard))
        if self.pool.plays_self and not self.pool.snapshots:
            self._snapshot()
        try:
            self.league = League(cfg, self.maps, self.pool, self.rng, timeout)
        except OpponentFailure as exc:
            raise PolicyFailure(f"an opponent {exc.detail} before training started") from None
        torch.set_num_threads(cfg.threads)  # a ppo: or dqn: opponent sets one thread
        self.started = time.perf_counter()

    # -- state ------------------------------------------------------------------------------

    def _meta(self) -> dict[str, Any]:
        cfg = self.cfg
        return json.loads(
            json.dumps(
                {
                    "algo": "ppo",
                    "observation": str(cfg.view()),
                    **({"rules": cfg.rules} if cfg.rule_set.combat else {}),
                    "obs_layout": layout(self.view),
                    "obs_dim": self.obs_dim,
                    "frames": cfg.frames,
                    "still": cfg.still,
                    "clock": cfg.clock,
                    "unmoved": cfg.unmoved,
                    "hidden": list(cfg.hidden_sizes()),
                    "actor": cfg.actor_kind().value,
                    "map": cfg.map,
                    "maps": len(self.maps),
                    "opponents": cfg.opponents,
                    "observability": cfg.observability,
                    "reward": cfg.reward,
                    "steps_trained": self.steps,
                    "episodes": self.episodes,
                    "updates": self.updates,
                    "resumed_from": self.resumed_from,
                    "init": self.init,
                    "seed": cfg.seed,
                    "config": recorded_config(asdict(cfg)),
                    "arena_version": __version__,
                    "eval": {k: [s.points, s.matches, s.successes] for k, s in self.scores.items()},
                }
            )
        )

    def _state(self) -> dict[str, Any]:
        """What a resumed training needs besides the weights."""
        return {
            "optimizer": self.optimizer.state_dict(),
            "pool": [[s.path, s.step, s.points, s.games] for s in self.pool.snapshots],
            "rng": json.dumps(self.rng.bit_generator.state),
            "torch_rng": self.generator.get_state(),
        }

    def _init(self, init: Path) -> None:
        """Begin with another training's weights: the network must read the same inputs and
        have the same shape; nothing else of that training carries over."""
        meta, loaded, _, sha = checkpoint.load(init)
        cfg = self.cfg
        built = checkpoint.inputs_of(meta)
        hidden = tuple(int(h) for h in meta["hidden"])
        actor = str(meta.get("actor", Actor.MLP))
        if (built, hidden, actor) != (cfg.inputs(), cfg.hidden_sizes(), str(cfg.actor_kind())):
            raise UsageError(
                f"--init {init}: its network (observation {built.view} x {built.frames}, still "
                f"{built.still}, clock {built.clock}, unmoved {built.unmoved}, hidden "
                f"{','.join(map(str, hidden))}, actor {actor}) is not this training's: give "
                "the options it was trained with"
            )
        self.network.load_state_dict(loaded.state_dict())
        self.init = {"path": str(init), "sha256": sha, "steps_trained": meta.get("steps_trained")}

    def _load(self, resume: Path) -> None:
        meta, loaded, data, _ = checkpoint.load(resume)
        cfg = self.cfg
        # what the weights were built from is the metadata `load` checked, never the stored
        # config (a hostile config could claim another network); the rest is the config's
        built = checkpoint.inputs_of(meta)
        for flag, was, now, what in (
            ("still", built.still, cfg.still, "standing counts"),
            ("clock", built.clock, cfg.clock, "clock"),
            ("unmoved", built.unmoved, cfg.unmoved, "unmoved flags"),
        ):
            if was != now:
                raise UsageError(
                    f"--resume {resume}: it was trained with{'' if was else 'out'} the "
                    f"{what}; resume it with --{'' if was else 'no-'}{flag}"
                )
        trained = meta.get("config") if isinstance(meta.get("config"), dict) else {}
        hidden = ",".join(str(h) for h in meta["hidden"])
        for flag, was, now in (
            # first: under other rules the view differs too, but the rules are the reason
            ("rules", str(trained.get("rules", meta.get("rules", "stag-hunt"))), cfg.rules),
            ("observation", str(built.view), str(cfg.view())),
            ("frames", str(built.frames), str(cfg.frames)),
            ("hidden", hidden, ",".join(str(h) for h in cfg.hidden_sizes())),
            ("actor", str(meta.get("actor", Actor.MLP)), str(cfg.actor_kind())),
            *(
                (
                    name.replace("_", "-"),
                    str(trained.get(name, meta.get(name))),
                    str(getattr(cfg, name)),
                )
                for name in ("observability", "reward", "opponents")
            ),
        ):
            if was != now:
                raise UsageError(
                    f"--resume {resume}: it was trained with --{flag} {was}, not {now}; "
                    f"resume it with --{flag} {was}"
                )
        try:
            self.network.load_state_dict(loaded.state_dict())
        except RuntimeError:
            raise UsageError(
                f"--resume {resume}: its weights do not fit this training's network "
                f"({self.obs_dim} inputs, --hidden {self.cfg.hidden}); a damaged checkpoint"
            ) from None
        try:
            if "optimizer" in data:
                self.optimizer.load_state_dict(data["optimizer"])
            self.pool.snapshots = [
                Snapshot(str(p), int(s), float(x), int(g)) for p, s, x, g in data.get("pool", [])
            ]
            if "rng" in data:
                self.rng.bit_generator.state = json.loads(data["rng"])
            if "torch_rng" in data:
                self.generator.set_state(data["torch_rng"])
            self.steps = self.resumed_from = int(meta["steps_trained"])
            self.episodes = int(meta.get("episodes", 0))
            self.updates = int(meta.get("updates", 0))
            scores = meta.get("eval") if isinstance(meta.get("eval"), dict) else {}
            self.scores = {
                str(k): Score(float(v[0]), int(v[1]), int(v[2])) for k, v in scores.items()
            }
        except (TypeError, ValueError, KeyError, RuntimeError, OverflowError, IndexError) as exc:
            raise UsageError(
                f"--resume {resume}: its training state cannot be read ({type(exc).__name__})"
            ) from None
        check_steps_left(resume, self.steps, self.cfg.steps)
        missing = [s.path for s in self.pool.snapshots if not Path(s.path).is_file()]
        if missing:
            raise UsageError(
                f"--resume {resume}: its pool snapshot {missing[0]} is gone; resume where "
                "the training's -pool folder is"
            )
        self.rows = rows_up_to(self.log, self.steps, log_columns(self.pool))

    def _snapshot(self) -> None:
        """Freeze the learner as it is now into the pool (a file `ppo:` plays)."""
        self.pool_dir.mkdir(parents=True, exist_ok=True)
        path = (self.pool_dir / f"step-{self.steps:012d}.pt").resolve()
        checkpoint.save(path, self._meta(), self.network)
        self.pool.snapshots.append(Snapshot(str(path), self.steps))

    def save(self, out: Path | None = None, interrupted: bool = False) -> dict[str, Any]:
        wall = time.perf_counter() - self.started
        meta = self._meta()
        meta.update(
            wall_time_s=round(wall, 2),
            env_steps_per_s=round((self.steps - self.resumed_from) / max(wall, 1e-9), 1),
            step_s=round(self.step_s, 2),
            learn_s=round(self.learn_s, 2),
            trained_utc=datetime.now(UTC).isoformat(timespec="seconds"),
            interrupted=interrupted,
        )
        checkpoint.save(out or self.out, meta, self.network, self._state())
        return meta

    # -- the loop ---------------------------------------------------------------------------

    def run(self, progress: Callable[[Progress], None] | None = None) -> None:
        cfg = self.cfg
        n, t_len = cfg.envs, cfg.rollout
        obs_buf = torch.zeros((t_len, n, self.obs_dim))
        act_buf = torch.zeros((t_len, n, 2), dtype=torch.int64)
        logp_buf = torch.zeros((t_len, n))
        val_buf = torch.zeros((t_len, n))
        rew_buf = torch.zeros((t_len, n))
        end_buf = torch.zeros((t_len, n))
        window = _Window()
        next_log = (self.steps // cfg.log_every + 1) * cfg.log_every
        next_eval = (self.steps // cfg.eval_every + 1) * cfg.eval_every
        next_snapshot = (self.steps // cfg.snapshot_every + 1) * cfg.snapshot_every
        obs = torch.from_numpy(self.league.observe())
        while self.steps < cfg.steps:
            began = time.perf_counter()
            # annealed by the steps before this rollout: the last update still learns
            lr = cfg.lr * max(0.0, 1.0 - self.steps / cfg.steps)
            for t in range(t_len):
                guard.raise_if_stopped()
                with torch.no_grad():
                    actions, logp = sample(self.network.logits(obs), self.generator)
                    value = self.network.value(obs)
                obs_buf[t], act_buf[t], logp_buf[t], val_buf[t] = obs, actions, logp, value
                rewards, ended, cut, done = self.league.step(actions.numpy())
                if cut.any() and not cfg.clock:  # worth what its last view promises
                    with torch.no_grad():
                        last = self.network.value(torch.from_numpy(self.league.final_views(cut)))
                    rewards[cut] += cfg.gamma * last.numpy()
                self.league.restart_finished()
                rew_buf[t] = torch.from_numpy(rewards)
                end_buf[t] = torch.from_numpy((ended | cut).astype(np.float32))
                self._record(done, window)
                obs = torch.from_numpy(self.league.observe())
                self.steps += n
            with torch.no_grad():
                next_value = self.network.value(obs)
            if self.league.advance(t_len):  # the values above bootstrap the cut episodes
                torch.set_num_threads(cfg.threads)
                obs = torch.from_numpy(self.league.observe())
            stepped = time.perf_counter()
            losses = self._update(
                obs_buf, act_buf, logp_buf, val_buf, rew_buf, end_buf, next_value, lr
            )
            for k, v in losses.items():
                window.losses[k].append(v)
            window.step_s += stepped - began
            window.learn_s += time.perf_counter() - stepped
            self.step_s += stepped - began
            self.learn_s += time.perf_counter() - stepped
            window.steps += n * t_len
            self.updates += 1
            if self.pool.plays_self and self.steps >= next_snapshot:
                next_snapshot += cfg.snapshot_every
                self._snapshot()
            evaluated = self.steps >= next_eval or self.steps >= cfg.steps
            if evaluated:
                next_eval += cfg.eval_every
                self._evaluate()
            if self.steps >= next_log or self.steps >= cfg.steps or evaluated:
                next_log = (self.steps // cfg.log_every + 1) * cfg.log_every
                self._log_row(window, evaluated)
                self.recent = window.returns[-1000:]
                window = _Window()
                self.save()
            if progress is not None:  # its epsilon is the policy's entropy
                rate = self.scores.get(self.pool.named()[0]) if self.pool.named() else None
                progress(
                    Progress(
                        self.steps,
                        cfg.steps,
                        self.episodes,
                        _mean(window.returns or self.recent),
                        losses.get("entropy", float("nan")),
                        None if rate is None else rate.rate,
                    )
                )

    def _record(self, done: Any, window: _Window) -> None:
        self.episodes += len(done.labels)
        window.returns += done.returns
        by_spec: dict[str, list[float]] = defaultdict(list)
        for label, spec, points, ok in zip(
            done.labels, done.specs, done.points, done.success, strict=True
        ):
            window.points[label].append(points)
            window.success[label].append(ok)
            if label == SELF:
                by_spec[spec].append(points)
        for spec, points in by_spec.items():
            self.pool.record(spec, sum(points), len(points))

    def _update(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        logp: torch.Tensor,
        values: torch.Tensor,
        rewards: torch.Tensor,
        ends: torch.Tensor,
        next_value: torch.Tensor,
        lr: float,
    ) -> dict[str, float]:
        """GAE over the rollout, then the clipped-surrogate epochs; the mean losses."""
        cfg = self.cfg
        advantages = gae(rewards, values, ends, next_value, cfg.gamma, cfg.gae_lambda)
        returns = advantages + values
        b_obs, b_act = obs.reshape(-1, self.obs_dim), actions.reshape(-1, 2)
        b_logp, b_adv = logp.reshape(-1), advantages.reshape(-1)
        b_ret, b_val = returns.reshape(-1), values.reshape(-1)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        size = len(b_obs)
        per = max(1, size // cfg.minibatches)
        sums: dict[str, float] = defaultdict(float)
        count = 0
        for _ in range(cfg.epochs):
            order = torch.randperm(size, generator=self.generator)
            for start in range(0, size - per + 1, per):
                idx = order[start : start + per]
                new_logp, entropy, new_value = self.network.evaluate(b_obs[idx], b_act[idx])
                ratio_log = new_logp - b_logp[idx]
                ratio = ratio_log.exp()
                adv = b_adv[idx]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg = torch.max(-adv * ratio, -adv * ratio.clamp(1 - cfg.clip, 1 + cfg.clip)).mean()
                v_loss = 0.5 * ((new_value - b_ret[idx]) ** 2).mean()
                ent = entropy.mean()
                loss = pg - cfg.ent_coef * ent + cfg.vf_coef * v_loss
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(self.network.parameters(), cfg.max_grad_norm)
                self.optimizer.step()
                with torch.no_grad():
                    sums["policy_loss"] += float(pg)
                    sums["value_loss"] += float(v_loss)
                    sums["entropy"] += float(ent)
                    sums["approx_kl"] += float(((ratio - 1) - ratio_log).mean())
                    sums["clip_fraction"] += float(((ratio - 1).abs() > cfg.clip).float().mean())
                count += 1
        out = {k: v / max(count, 1) for k, v in sums.items()}
        var = float(b_ret.var())
        out["explained_variance"] = (
            float("nan") if var == 0 else 1 - float((b_ret - b_val).var()) / var
        )
        out["lr"] = lr
        return out

    def _evaluate(self) -> None:
        """The learner against each named opponent on the held-out maps."""
        arenas = [self.league.arena(name) for name in self.eval_maps]
        cfg = self.cfg
        for spec in self.pool.named():
            self.scores[spec] = evaluate(
                arenas,
                self.network,
                cfg.inputs(),
                spec,
                cfg.eval_matches,
                max_steps=cfg.max_steps or None,
                observability=cfg.observability,
                timeout=self.timeout,
                rules=cfg.rule_set,
            )
        torch.set_num_threads(cfg.threads)

    def _log_row(self, window: _Window, evaluated: bool) -> None:
        took = window.step_s + window.learn_s
        labels = [e.spec for e in self.pool.entries]
        row: dict[str, Any] = {
            "steps": self.steps,
            "episodes": self.episodes,
            "updates": self.updates,
            "mean_episode_reward": _mean(window.returns),
            **{k: _mean(v) for k, v in window.losses.items()},
            "env_steps_per_s": window.steps / took if took else float("nan"),
            "step_s": window.step_s,
            "learn_s": window.learn_s,
            **{f"2v1:{x}": _mean([float(s) for s in window.success.get(x, [])]) for x in labels},
            **{f"points:{x}": _mean(window.points.get(x, [])) for x in labels},
            "elapsed_s": time.perf_counter() - self.started,
        }
        if evaluated:
            row.update({f"eval:{k}": s.rate for k, s in self.scores.items()})
        self.rows.append([_f(row.get(c)) for c in self.columns])
        atomic.write_csv(self.log, self.columns, self.rows)
        if self.writer is not None:
            for name, value in row.items():
                if isinstance(value, int | float) and value == value and name != "steps":
                    self.writer.add_scalar(name.replace(":", "/"), value, self.steps)
            self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    ends: torch.Tensor,
    next_value: torch.Tensor,
    gamma: float,
    lam: float,
) -> torch.Tensor:
    """(T, N) generalized advantage estimates of a rollout: `ends[t]` marks an episode that
    ended at step t (its reward already holds any bootstrap of a cut), `next_value` (N,) the
    critic's value of the view after the rollout's last step."""
    t_len = len(rewards)
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(next_value)
    for t in reversed(range(t_len)):
        following = next_value if t == t_len - 1 else values[t + 1]
        live = 1.0 - ends[t]
        delta = rewards[t] + gamma * following * live - values[t]
        running = delta + gamma * lam * live * running
        advantages[t] = running
    return advantages


def train_to_end(
    trainer: PPOTrainer, progress: Callable[[Progress], None] | None = None
) -> dict[str, Any]:
    """Run a prepared trainer to its last step and save; on Ctrl-C, SIGTERM or a failing
    opponent, save the checkpoint so far and say so."""
    out = trainer.out

    def stuck(detail: str, interrupted: bool) -> str:
        trainer.save(interrupted=True)
        if interrupted:
            return (
                f"interrupted: an opponent: {detail}; after {trainer.steps:,} steps, saved "
                f"{out}; continue with arena train --algo ppo --resume {out}"
            )
        return f"an opponent {detail}, at training step {trainer.steps:,}; saved {out}"

    try:
        with guard.when_stuck(stuck):
            trainer.run(progress)
    except KeyboardInterrupt:
        trainer.save(interrupted=True)
        raise TrainingInterrupted(out, trainer.steps) from None
    except (OpponentFailure, PolicyCrash) as exc:
        trainer.save(interrupted=True)
        raise PolicyFailure(
            f"an opponent {exc.detail} at training step {trainer.steps:,}; the checkpoint "
            f"so far is saved in {out}"
        ) from None
    finally:
        trainer.close()
    return trainer.save()


def _suite(name: str, option: str) -> tuple[str, ...]:
    """A suite's maps, its errors naming `option` (the suites' reader says --map)."""
    try:
        return expand_suites([name])
    except UsageError as exc:
        raise UsageError(str(exc).replace("--map", option, 1)) from None


def _read(name: str, lidar: str, option: str) -> None:
    try:
        read_map(name, lidar)
    except ArenaError as exc:
        raise UsageError(f"{option} {name}: {exc}") from None


def _f(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, float):
        return "" if x != x else f"{x:.6g}"
    return str(x)


def _mean(xs: list[float]) -> float:
    return float(np.mean(xs)) if len(xs) else float("nan")
