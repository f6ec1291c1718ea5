"""arena as a Gymnasium env, `arena/Team-v0`: one team (both robots at once) against an
opponent policy; an episode equals `arena run`'s match of its seed (`TeamEnv`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from arena_cli.base.actions import split_joint
from arena_cli.base.codes import N_JOINT
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine.policy import Observation
from arena_cli.engine.prepare import read_map
from arena_cli.jobs.settings import DEFAULT_MAP
from arena_cli.learn.envs import checks
from arena_cli.learn.envs.core import TeamEpisodes, checked_actions, positions
from arena_cli.learn.envs.render import ansi_frame, print_frame, rgb_frame
from arena_cli.learn.views import POSITIONS, View


def spaces_of(actions: str = "pair", view: View = POSITIONS) -> tuple[spaces.Box, spaces.Space]:
    """The team view (`Box(0, 1, view.team_shape)`), and `MultiDiscrete([5, 5])` ("pair") or
    the joint `Discrete(25)` ("joint", `a1 * 5 + a2`, for learners such as SB3's DQN that
    need one discrete action)."""
    checks.choice("actions", actions, ("pair", "joint"))
    act = spaces.Discrete(N_JOINT) if actions == "joint" else spaces.MultiDiscrete([5, 5])
    return spaces.Box(0.0, 1.0, view.team_shape, np.float32), act


def decode(action: Any, joint: bool, n: int) -> np.ndarray:
    """(n, 2) robot actions, each checked to be 0-4, from a batch of team actions."""
    if not joint:
        return checked_actions(action, (n, 2))
    return split_joint(checked_actions(action, (n, 1), N_JOINT)[:, 0])


def next_match_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**63))


class TeamEnv(gym.Env):
    """The agent plays `team` ("blue" or "red"): both robots at once, `MultiDiscrete([5, 5])`
    (the rules' actions of robot 1 and robot 2). It observes robot 1's view then robot 2's,
    of the kind `observation` names (`arena_cli.learn.views`): `positions`, the default,
    `Box(0, 1, (16,), float32)`, each robot's 8 numbers; `tactical` (72,); `grid:K`
    (6, K, K), robot 1's 3 channels then robot 2's. The enemies
    play `opponent`, any arena policy spec (`stop`, `astar`, `dqn:model1.pt`, a plugin). With
    `actions="joint"` it acts with one `Discrete(25)`, `a1 * 5 + a2` (for SB3's DQN, say). The
    reward is the team's summed per-robot reward. An episode terminates on a 2 vs 1 of either
    team and is truncated at `max_steps`. `reset(seed=S)` starts arena's match of seed S (its
    spawn, and the opponent's generator), so an episode equals `arena run`'s match with that
    seed; a reset without a seed draws the next match seed from the env's seeded generator.
    `render_mode` "human" prints the text frame (`ansi`) to stdout at every reset and step,
    for a terminal without a display."""

    metadata = {"render_modes": list(checks.RENDER_MODES), "render_fps": 8}

    def __init__(
        self,
        map: str = DEFAULT_MAP,
        team: str = "blue",
        opponent: str = "stop",
        max_steps: int | None = None,
        observability: str = "full",
        reward: str = "r2",
        render_mode: str | None = None,
        actions: str = "pair",
        policy_timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
        observation: str = "positions",
        rules: str = "stag-hunt",
    ) -> None:
        self.render_mode = checks.render_mode(render_mode)
        played = checks.rules(rules)
        view = checks.observation(observation).for_rules(played)
        seen, kind = checks.game(observability, reward)
        self.team, actions = checks.team_side(team, actions)
        timeout = checks.policy_timeout(policy_timeout)
        self.arena = read_map(map).arena()
        self.observation_space, self.action_space = spaces_of(actions, view)
        self.joint = actions == "joint"
        self.episodes = TeamEpisodes(
            1,
            self.arena,
            self.team,
            opponent,
            checks.max_steps(max_steps, self.arena.spec.max_steps),
            seen,
            kind,
            timeout,
            view,
            played,
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        match = int(seed) if seed is not None else next_match_seed(self.np_random)
        self.episodes.start(np.array([0]), [match])
        if self.render_mode == "human":
            self.render()
        return self.episodes.observe()[0], self._info(match)

    def _info(self, match: int | None = None) -> dict[str, Any]:
        batch = self.episodes.batch
        assert batch is not None
        info: dict[str, Any] = {"positions": positions(self.arena, batch.cells, 0)}
        if batch.health is not None:  # combat rules: every robot's health
            info["health"] = batch.health[0].tolist()
        if match is not None:
            info["match_seed"] = match
        return info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        batch = self.episodes.batch
        if batch is None:
            raise RuntimeError("call reset() before step()")
        if not batch.active[0]:  # as PettingZoo does: a finished match has no next move
            raise RuntimeError("the episode is over: call reset()")
        step = self.episodes.step(decode(action, self.joint, 1))
        reward, result = step.score, step.result
        terminated, truncated = bool(result.ended[0]), bool(result.timed_out[0])
        info = self._info()
        if terminated or truncated:
            info["outcome"] = self.episodes.outcome(0)
        if self.render_mode == "human":
            self.render()
        return self.episodes.observe()[0], float(reward[0]), terminated, truncated, info

    def arena_observation(self, team: str | None = None) -> Observation:
        """What an arena policy playing `team` (default: the env's) would be told now."""
        assert self.episodes.batch is not None
        return self.episodes.batch.observe(team or self.team)

    def render(self) -> np.ndarray | str | None:
        batch = self.episodes.batch
        if self.render_mode is None or batch is None:
            return None
        if self.render_mode == "rgb_array":
            return rgb_frame(self.arena, batch.cells[0])
        if self.render_mode == "human":
            print_frame(self.arena, batch.cells[0])
            return None
        return ansi_frame(self.arena, batch.cells[0])
