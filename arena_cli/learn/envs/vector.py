"""`gymnasium.make_vec("arena/Team-v0", num_envs=N, vectorization_mode="vector_entry_point")`:
N episodes of `arena/Team-v0` in lockstep on the batched engine, with Gymnasium 1.x's
next-step autoreset (`TeamVectorEnv`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine.prepare import read_map
from arena_cli.jobs.settings import DEFAULT_MAP
from arena_cli.learn.envs import checks
from arena_cli.learn.envs.core import TeamEpisodes
from arena_cli.learn.envs.team import decode, next_match_seed, spaces_of


def seeded(seed: int) -> np.random.Generator:
    """The generator a Gymnasium env's reset(seed=seed) makes (gymnasium.utils.seeding)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))


class TeamVectorEnv(VectorEnv):
    """N episodes of `arena/Team-v0` stepped in lockstep on the batched engine, the opponent
    batched too (`arena_cli.engine.opponent`), with Gymnasium 1.x's next-step autoreset: the
    step after an episode ends returns the first observation of the next one (reward 0, not
    terminated), the action for that row being ignored. Row i equals a single
    `arena/Team-v0` env reset with seed `seed + i`, step for step."""

    metadata = {
        "render_modes": list(checks.RENDER_MODES),
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int,
        map: str = DEFAULT_MAP,
        team: str = "blue",
        opponent: str = "stop",
        max_steps: int | None = None,
        observability: str = "full",
        reward: str = "r2",
        render_mode: str | None = None,
        actions: str = "pair",
        policy_timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
        max_episode_steps: int | None = None,
        observation: str = "positions",
        rules: str = "stag-hunt",
    ) -> None:
        self.num_envs = checks.num_envs(num_envs)
        played = checks.rules(rules)
        view = checks.observation(observation).for_rules(played)
        self.render_mode = checks.render_mode(render_mode)
        seen, kind = checks.game(observability, reward)
        self.team, actions = checks.team_side(team, actions)
        timeout = checks.policy_timeout(policy_timeout)
        self.arena = read_map(map).arena()
        self.single_observation_space, self.single_action_space = spaces_of(actions, view)
        self.joint = actions == "joint"
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        steps = max_steps if max_steps is not None else max_episode_steps
        self.episodes = TeamEpisodes(
            self.num_envs,
            self.arena,
            self.team,
            opponent,
            checks.max_steps(steps, self.arena.spec.max_steps),
            seen,
            kind,
            timeout,
            view,
            played,
        )
        self.rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self.autoreset = np.zeros(self.num_envs, dtype=bool)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        seeds = (
            [None] * self.num_envs
            if seed is None
            else [seed + i for i in range(self.num_envs)]
            if isinstance(seed, int)
            else list(seed)
        )
        if len(seeds) != self.num_envs:
            raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
        matches = []
        for i, s in enumerate(seeds):
            if s is not None:
                self.rngs[i] = seeded(int(s))
            matches.append(int(s) if s is not None else next_match_seed(self.rngs[i]))
        self.episodes.start(np.arange(self.num_envs), matches)
        self.autoreset[:] = False
        return self.episodes.observe(), self._infos(matches)

    def _infos(self, matches: list[int] | None = None) -> dict[str, Any]:
        batch = self.episodes.batch
        assert batch is not None
        infos: dict[str, Any] = {
            "positions": np.asarray(self.arena.cells[batch.cells]),
            "_positions": np.ones(self.num_envs, dtype=bool),
        }
        if batch.health is not None:  # combat rules: every robot's health, (N, 4)
            infos["health"] = batch.health.copy()
            infos["_health"] = np.ones(self.num_envs, dtype=bool)
        if matches is not None:
            infos["match_seed"] = np.asarray(matches, dtype=np.int64)
            infos["_match_seed"] = np.ones(self.num_envs, dtype=bool)
        return infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        actions = decode(actions, self.joint, self.num_envs)
        restart = np.flatnonzero(self.autoreset)
        step = self.episodes.step(actions)  # rows awaiting a reset do not move
        rewards, result = step.score, step.result
        terminated, truncated = result.ended.copy(), result.timed_out.copy()
        finished = terminated | truncated
        infos = self._infos()
        if finished.any():
            infos["outcome"] = np.array(
                [self.episodes.outcome(i) if finished[i] else None for i in range(self.num_envs)],
                dtype=object,
            )
            infos["_outcome"] = finished.copy()
        if len(restart):
            matches = [next_match_seed(self.rngs[i]) for i in restart]
            self.episodes.start(restart, matches)
            rewards[restart] = 0.0
            infos["positions"][restart] = self.arena.cells[self.episodes.batch.cells[restart]]
        self.autoreset = finished
        return self.episodes.observe(), rewards, terminated, truncated, infos

    def render(self) -> tuple[Any, ...] | None:
        """Every env's frame; "human" prints their text frames and returns None."""
        from arena_cli.learn.envs.render import ansi_frame, print_frame, rgb_frame

        batch = self.episodes.batch
        if self.render_mode is None or batch is None:
            return None
        if self.render_mode == "human":
            for cells in batch.cells:
                print_frame(self.arena, cells)
            return None
        draw = rgb_frame if self.render_mode == "rgb_array" else ansi_frame
        return tuple(draw(self.arena, cells) for cells in batch.cells)
