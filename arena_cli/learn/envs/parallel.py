"""arena as a PettingZoo ParallelEnv: all four robots, each an agent (`ArenaParallelEnv`);
`env(...)` is the same game as an AEC env. Played by arena's policies, an episode is
`arena run`'s match of its seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from arena_cli.base.codes import Team
from arena_cli.engine.lockstep import Lockstep, match_spawn
from arena_cli.engine.policy import Observation
from arena_cli.engine.prepare import read_map
from arena_cli.jobs.settings import DEFAULT_MAP
from arena_cli.learn.envs import checks
from arena_cli.learn.envs.core import checked_actions, positions
from arena_cli.learn.envs.render import ansi_frame, print_frame, rgb_frame
from arena_cli.learn.episodes import goals, rewards, views

AGENTS = ("blue_0", "blue_1", "red_0", "red_1")


class ArenaParallelEnv(ParallelEnv):
    """Agents `blue_0, blue_1, red_0, red_1` (blue1, blue2, red1, red2). Each acts with
    `Discrete(5)`, the rules' actions (0 stop, 1 up, 2 down, 3 left, 4 right), and observes
    its own view of the kind `observation` names (`arena_cli.learn.views`), the enemies as
    its team knows them under the observability. `positions`, the default, is
    `Box(0, 1, (8,), float32)`: the (x, y) of itself, its ally, enemy 1 and enemy 2, scaled by
    x / (W - 1) and y / (H - 1) (an enemy never located is given at the map's centre cell);
    `tactical` is (36,), `grid:K` (3, K, K) (under combat rules (40,) and (4, K, K)).
    Rewards per robot come from arena's reward functions (`r1`, `r2`, `r2-printed`, `sparse`)
    or `win` (+1 for the team's 2 vs 1, -1 for the enemy's). Every agent terminates on a 2 vs 1
    of either team and is truncated at `max_steps`. With `rules="combat"` (docs/rules.md
    section 12) the match is played until a team is out (termination) or `max_steps`
    (truncation, won on health), `win` pays +1 for a won match and -1 for a lost one, and
    tactical and grid views carry health; `infos[agent]["health"]` holds the four robots'
    health. `infos[agent]["positions"]` holds the four robots' cells [[x, y] x 4] after every
    step and at reset; `infos[agent]["outcome"]` (`blue`, `red`, `draw`, `timeout`) the end.

    `reset(seed=S)` starts the match of arena's match seed S: the spawn of `arena run`'s match
    with that seed, so an episode played with the same policies is the arena match.
    `max_cycles` is PettingZoo's name for `max_steps`. `render_mode`: "rgb_array" (12 pixels
    a cell), "ansi" (the grid as text: `#` wall, `B b R r` the robots) or "human", which opens
    no window (arena needs no display): it prints the ansi frame to stdout at every reset and
    step, and `render()` prints it again and returns None. A step after the episode ended (or
    before any reset) raises RuntimeError.
    """

    metadata = {
        "render_modes": list(checks.RENDER_MODES),
        "name": "arena_v0",
        "is_parallelizable": True,
    }

    def __init__(
        self,
        map: str = DEFAULT_MAP,
        max_steps: int | None = None,
        observability: str = "full",
        reward: str = "r2",
        render_mode: str | None = None,
        max_cycles: int | None = None,
        observation: str = "positions",
        rules: str = "stag-hunt",
    ) -> None:
        self.render_mode = checks.render_mode(render_mode)
        self.rules = checks.rules(rules)
        self.view = checks.observation(observation).for_rules(self.rules)
        self.observability, self.kind = checks.game(observability, reward)
        steps = _steps(max_steps, max_cycles)
        self.arena = read_map(map).arena()
        self.max_steps = checks.max_steps(steps, self.arena.spec.max_steps)
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        box = spaces.Box(0.0, 1.0, self.view.robot_shape, np.float32)
        self.observation_spaces = {a: box for a in AGENTS}
        self.action_spaces = {a: spaces.Discrete(5) for a in AGENTS}
        self.state_space = spaces.Box(0.0, 1.0, (2 * len(AGENTS),), np.float32)
        self.batch: Lockstep | None = None
        self._np_random = np.random.default_rng()

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None:
            self._np_random = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
            match = int(seed)
        else:
            match = int(self._np_random.integers(0, 2**63))
        self.match_seed = match
        cells = match_spawn(self.arena, match)[None, :]
        self.batch = Lockstep(
            self.arena,
            cells,
            max_steps=self.max_steps,
            observability=self.observability,
            seeds=np.array([match], dtype=np.uint64),
            rules=self.rules,
        )
        self.agents = list(AGENTS)
        info: dict[str, Any] = {
            "positions": positions(self.arena, self.batch.cells, 0),
            "match_seed": match,
        }
        if self.batch.health is not None:
            info["health"] = self.batch.health[0].tolist()
        if self.render_mode == "human":
            self.render()
        return self._observations(), {a: dict(info) for a in self.agents}

    def _observations(self) -> dict[str, np.ndarray]:
        assert self.batch is not None
        out = {}
        for team in Team:
            seen = views(self.batch, team, self.view)[0]
            names = [a for a in AGENTS if a.startswith(team.value)]
            out.update({name: seen[k] for k, name in enumerate(names)})
        return out

    def arena_observation(self, team: str) -> Observation:
        """What an arena policy playing `team` would be told now (to play one inside)."""
        assert self.batch is not None
        return self.batch.observe(team)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        batch = self.batch
        if batch is None or not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        missing = [a for a in AGENTS if a not in actions]
        if missing:
            raise ValueError(f"an action is missing for {', '.join(missing)}")
        joint = checked_actions([actions[a] for a in AGENTS], (1, 4))
        before = batch.cells
        targets = {team: goals(self.arena, before, team) for team in Team}
        result = batch.step(joint)
        reward = {}
        for team in Team:
            per_robot = rewards(self.arena, self.kind, team, batch.cells, *targets[team], result)[0]
            for k, name in enumerate(a for a in AGENTS if a.startswith(team.value)):
                reward[name] = float(per_robot[k])
        ended, cut = bool(result.ended[0]), bool(result.timed_out[0])
        info: dict[str, Any] = {"positions": positions(self.arena, batch.cells, 0)}
        if batch.health is not None:
            info["health"] = batch.health[0].tolist()
        if ended or cut:
            info["outcome"] = self._outcome()
        obs = self._observations()
        terminations = {a: ended for a in self.agents}
        truncations = {a: cut and not ended for a in self.agents}
        infos = {a: dict(info) for a in self.agents}
        if ended or cut:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminations, truncations, infos

    def _outcome(self) -> str:
        from arena_cli.base.codes import Outcome

        assert self.batch is not None
        return Outcome(int(self.batch.outcome[0])).label

    def state(self) -> np.ndarray:
        """The four robots' (x, y) scaled to [0, 1], blue1 blue2 red1 red2: (8,) float32."""
        assert self.batch is not None
        return self.arena.unit_cells[self.batch.cells[0]].reshape(-1).astype(np.float32)

    def render(self) -> np.ndarray | str | None:
        """The frame of `render_mode`; "human" prints the text frame and returns None."""
        if self.render_mode is None or self.batch is None:
            return None
        cells = self.batch.cells[0]
        if self.render_mode == "human":
            print_frame(self.arena, cells)
            return None
        return (
            rgb_frame(self.arena, cells)
            if self.render_mode == "rgb_array"
            else ansi_frame(self.arena, cells)
        )

    def close(self) -> None:
        pass


def _steps(max_steps: int | None, max_cycles: int | None) -> int | None:
    """`max_cycles` is PettingZoo's name for `max_steps` (its max_cycles_test passes it)."""
    if max_cycles is None or max_steps is None or max_cycles == max_steps:
        return max_steps if max_cycles is None else max_cycles
    raise ValueError(
        f"max_cycles is another name for max_steps: give one, or both equal "
        f"(got max_cycles={max_cycles!r}, max_steps={max_steps!r})"
    )


def parallel_env(
    map: str = DEFAULT_MAP,
    max_steps: int | None = None,
    observability: str = "full",
    reward: str = "r2",
    render_mode: str | None = None,
    max_cycles: int | None = None,
    observation: str = "positions",
    rules: str = "stag-hunt",
) -> ArenaParallelEnv:
    """The PettingZoo ParallelEnv of arena (see `ArenaParallelEnv`)."""
    return ArenaParallelEnv(
        map, max_steps, observability, reward, render_mode, max_cycles, observation, rules
    )


def env(**kwargs: Any) -> AECEnv:
    """The same game as a PettingZoo AEC env (agents act in turn, blue_0 first; the move is
    made once all four have acted), through PettingZoo's own `parallel_to_aec`."""
    return parallel_to_aec(parallel_env(**kwargs))
