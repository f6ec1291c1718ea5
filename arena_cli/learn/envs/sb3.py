"""A Stable-Baselines3 VecEnv over the batched team episodes (SB3 does not take a Gymnasium
VectorEnv, and SuperSuit, the usual bridge, is unmaintained).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine.prepare import read_map
from arena_cli.jobs.settings import DEFAULT_MAP
from arena_cli.learn.envs import checks
from arena_cli.learn.envs.core import TeamEpisodes
from arena_cli.learn.envs.team import decode, next_match_seed, spaces_of
from arena_cli.learn.envs.vector import seeded


class SB3VecEnv(VecEnv):
    """SB3's conventions: a finished episode restarts in the same step, its last observation
    in `infos[i]["terminal_observation"]` and `infos[i]["TimeLimit.truncated"]` set on a
    timeout. Row i's first episode is the match of seed `seed + i` (`seed()` or the
    constructor), and its later ones are drawn as `arena/Team-v0` draws them."""

    def __init__(
        self,
        num_envs: int,
        map: str = DEFAULT_MAP,
        team: str = "blue",
        opponent: str = "stop",
        max_steps: int | None = None,
        observability: str = "full",
        reward: str = "r2",
        actions: str = "pair",
        seed: int | None = None,
        policy_timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
        observation: str = "positions",
        rules: str = "stag-hunt",
    ) -> None:
        n = checks.num_envs(num_envs)
        played = checks.rules(rules)
        view = checks.observation(observation).for_rules(played)
        seen, kind = checks.game(observability, reward)
        side, actions = checks.team_side(team, actions)
        timeout = checks.policy_timeout(policy_timeout)
        arena = read_map(map).arena()
        obs_space, act_space = spaces_of(actions, view)
        self.render_mode = None
        super().__init__(n, obs_space, act_space)
        self.joint = actions == "joint"
        self.episodes = TeamEpisodes(
            n,
            arena,
            side,
            opponent,
            checks.max_steps(max_steps, arena.spec.max_steps),
            seen,
            kind,
            timeout,
            view,
            played,
        )
        self.rngs = [
            seeded(seed + i) if seed is not None else np.random.default_rng() for i in range(n)
        ]
        self._first = [seed + i if seed is not None else None for i in range(n)]
        self._actions = np.zeros((n, 2), dtype=np.int64)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is not None:
            self._first = [seed + i for i in range(self.num_envs)]
            self.rngs = [seeded(s) for s in self._first]
        return list(self._first)

    def reset(self) -> np.ndarray:
        matches = [
            s if s is not None else next_match_seed(r)
            for s, r in zip(self._first, self.rngs, strict=True)
        ]
        self._first = [None] * self.num_envs  # a seed is used once, as SB3's envs do
        self.episodes.start(np.arange(self.num_envs), matches)
        return self.episodes.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = decode(actions, self.joint, self.num_envs)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        step = self.episodes.step(self._actions)
        rewards, result = step.score, step.result
        done = result.ended | result.timed_out
        obs = self.episodes.observe()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        rows = np.flatnonzero(done)
        for i in rows.tolist():
            infos[i] = {
                "terminal_observation": obs[i].copy(),
                "outcome": self.episodes.outcome(i),
                "TimeLimit.truncated": bool(result.timed_out[i] and not result.ended[i]),
            }
        if len(rows):
            self.episodes.start(rows, [next_match_seed(self.rngs[i]) for i in rows])
            obs = self.episodes.observe()
        return obs, rewards, done.copy(), infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        return [
            getattr(self, method_name)(*method_args, **method_kwargs)
            for _ in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
