"""Where a PPO learner plays: its episode rows in groups, each group on one map of the
training suite, against one opponent of the pool, as one side, for `switch_every` matches'
length (the map's max_steps) of steps; then it draws again, at a rollout's end, cutting
the episodes it was playing. Groups draw at staggered times, so the mix changes a little
at a time. Every step all groups move in lockstep and the learner acts for all rows at
once. A finished episode restarts on its group's map with a fresh spawn.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from arena_cli.base.codes import FirstTwoVsOne, Outcome, Team
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine.lockstep import spawn
from arena_cli.engine.minimax import races
from arena_cli.engine.prepare import read_map
from arena_cli.learn.episodes import Episodes, Starts
from arena_cli.learn.ppo.config import PPOConfig
from arena_cli.learn.ppo.pool import Pool
from arena_cli.world.arena import Arena

MAX_CACHED_ARENAS = 32  # a generated map's tables are a few MB
RACE_HORIZON = 64  # steps to a 2 vs 1 at which the shaping's potential reaches its floor


@dataclass
class Finished:
    """Episodes that ended in one step: the opponent each played (label, spec), the
    learner's points (win 1, draw or timeout 0.5), success (its 2 vs 1 at the end) and return."""

    labels: list[str] = field(default_factory=list)
    specs: list[str] = field(default_factory=list)
    points: list[float] = field(default_factory=list)
    success: list[bool] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)


class Group:
    """Some rows of episodes: one map, one opponent, one side, until they are drawn again."""

    def __init__(
        self,
        rows: slice,
        arena: Arena,
        label: str,
        spec: str,
        team: Team,
        cfg: PPOConfig,
        timeout: float | None,
    ) -> None:
        self.rows, self.arena, self.label, self.spec, self.team = rows, arena, label, spec, team
        self.n = rows.stop - rows.start
        self.episodes = Episodes(
            self.n,
            arena,
            team,
            spec,
            cfg.max_steps or arena.spec.max_steps,
            cfg.observability,
            cfg.reward,
            timeout=timeout,
            view=cfg.view(),
            rules=cfg.rule_set,
        )
        self.returns = np.zeros(self.n, dtype=np.float64)
        self.memory = cfg.inputs().memory(self.n)
        self.all = np.arange(self.n)

    def restart(self, rows: np.ndarray, rng: np.random.Generator) -> None:
        spawns = np.stack([spawn(self.arena, rng) for _ in range(len(rows))])
        rngs = [np.random.default_rng(int(s)) for s in rng.integers(0, 2**63, size=len(rows))]
        seeds = rng.integers(0, 2**63, size=len(rows)).astype(np.uint64)
        self.episodes.restart(rows, Starts(spawns, seeds, rngs))
        self.returns[rows] = 0.0
        self.memory.reset(rows)

    def observe(self) -> np.ndarray:
        """(n, inputs) float32: what the learner reads (`Memory.show`) of every row."""
        now = self.episodes.features().reshape(self.n, -1)
        cells, seen = self.episodes.enemies_seen()
        batch = self.episodes.batch
        assert batch is not None
        return self.memory.show(self.all, now, cells, seen, batch.max_steps - batch.t)

    def remember(self) -> None:
        """The step last shown goes into the memory (before a step moves the robots)."""
        self.memory.remember()

    def potential(self) -> np.ndarray:
        """(n,) phi of each row's position: minus the steps the team's slower robot needs to
        attack the enemy it reaches sooner (if nobody else moved), over RACE_HORIZON."""
        batch = self.episodes.batch
        assert batch is not None
        order = [*self.team.members, *self.team.other.members]
        if batch.health is not None:  # combat: only a 2 vs 1 of two robots in, on one in
            ours = combat_race(self.arena, batch.cells[:, order], batch.health[:, order] > 0)
        else:
            ours, _, _ = races(self.arena, batch.cells[:, order])
        return -np.minimum(ours, RACE_HORIZON) / RACE_HORIZON


def combat_race(arena: Arena, cells: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """(n,) `races`' own figure under combat rules, for (n, 4) cells and alive masks, ours
    first: the steps our slower robot needs to attack the enemy still in that we reach
    sooner; never reached (RACE_HORIZON) when one of ours is out or no enemy is in."""
    goal = arena.goal_path
    never = np.int64(RACE_HORIZON)
    best = np.full(len(cells), never, dtype=np.int64)
    for e in (2, 3):
        slower = np.maximum(goal[cells[:, e], cells[:, 0]], goal[cells[:, e], cells[:, 1]])
        best = np.minimum(best, np.where(alive[:, e], slower, never))
    return np.where(alive[:, 0] & alive[:, 1], best, never)


class League:
    """The learner's rows, in `cfg.groups` groups (sizes as even as can be)."""

    def __init__(
        self,
        cfg: PPOConfig,
        maps: tuple[str, ...],
        pool: Pool,
        rng: np.random.Generator,
        timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
    ) -> None:
        self.cfg, self.maps, self.pool, self.rng, self.timeout = cfg, maps, pool, rng, timeout
        self.n = cfg.envs
        edges = np.linspace(0, self.n, cfg.groups + 1).round().astype(int)
        self.slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(edges)]
        self.arenas: OrderedDict[str, Arena] = OrderedDict()
        self.groups = [self._draw(rows) for rows in self.slices]
        # group g starts g / G of its first span in, so that groups draw at different updates
        self.ages = [-(g * self._span(group)) // cfg.groups for g, group in enumerate(self.groups)]

    def arena(self, name: str) -> Arena:
        if name in self.arenas:
            self.arenas.move_to_end(name)
            return self.arenas[name]
        arena = read_map(name, self.cfg.lidar).arena()
        arena.goal_path  # noqa: B018 - the planners' table, built once a map
        self.arenas[name] = arena
        if len(self.arenas) > MAX_CACHED_ARENAS:
            self.arenas.popitem(last=False)
        return arena

    def _draw(self, rows: slice) -> Group:
        """A group for `rows`: its map, opponent and side drawn, its episodes started."""
        name = self.maps[int(self.rng.integers(len(self.maps)))]
        label, spec = self.pool.draw(self.rng)
        team = Team.BLUE if self.rng.random() < 0.5 else Team.RED
        group = Group(rows, self.arena(name), label, spec, team, self.cfg, self.timeout)
        group.restart(np.arange(group.n), self.rng)
        return group

    def _span(self, group: Group) -> int:
        return self.cfg.switch_every * group.episodes.max_steps

    def advance(self, steps: int) -> bool:
        """After a rollout of `steps` steps: the groups that have played their span draw
        again (in group order); whether any did."""
        drew = False
        for g, group in enumerate(self.groups):
            self.ages[g] += steps
            if self.ages[g] >= self._span(group):
                self.groups[g] = self._draw(group.rows)
                self.ages[g] = 0
                drew = True
        return drew

    def observe(self) -> np.ndarray:
        """(N, obs_dim) float32: every row's team view, flat."""
        return np.concatenate([g.observe() for g in self.groups], axis=0)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, Finished]:
        """Play (N, 2) actions: (rewards (N,), ended (N,) by a 2 vs 1, cut (N,) at max_steps,
        finished). Finished rows restart after `final_views` has read their last views."""
        rewards = np.zeros(self.n, dtype=np.float32)
        ended = np.zeros(self.n, dtype=bool)
        cut = np.zeros(self.n, dtype=bool)
        done = Finished()
        self._last: list[tuple[Group, np.ndarray]] = []
        shaping = self.cfg.shaping
        for g in self.groups:
            before = g.potential() if shaping else None
            g.remember()
            step = g.episodes.step(actions[g.rows])
            result = step.result
            r = step.rewards.mean(axis=1)  # the team's reward, a robot's scale
            if before is not None:
                # phi(after) - phi(before), undiscounted: discounted, a negative potential
                # pays (1 - gamma) |phi| a step to a team that only keeps its distance
                # a match that ends is worth 0 to the shaping: over any finished episode it
                # sums to -phi(start), so it cannot change which way of ending is best
                after = np.where(result.ended, 0.0, g.potential())
                r = (r + shaping * (after - before)).astype(np.float32)
            g.returns += r
            rewards[g.rows], ended[g.rows] = r, result.ended
            cut[g.rows] = result.timed_out & ~result.ended
            over = np.flatnonzero(result.ended | result.timed_out)
            if not len(over):
                continue
            outcome = g.episodes.batch.outcome[over]  # type: ignore[union-attr]
            blue = g.team is Team.BLUE
            ours = result.blue_2v1 if blue else result.red_2v1
            first = g.episodes.batch.first_2v1 if g.episodes.batch.health is not None else None  # type: ignore[union-attr]
            if first is not None:  # combat: the match's first 2 vs 1 (alone or at once)
                mine = FirstTwoVsOne.BLUE if blue else FirstTwoVsOne.RED
                ours = (first == mine) | (first == FirstTwoVsOne.BOTH)
            won, lost = (Outcome.BLUE, Outcome.RED) if blue else (Outcome.RED, Outcome.BLUE)
            points = np.where(outcome == won, 1.0, np.where(outcome == lost, 0.0, 0.5))
            done.labels += [g.label] * len(over)
            done.specs += [g.spec] * len(over)
            done.points += points.tolist()
            done.success += ours[over].tolist()
            done.returns += g.returns[over].tolist()
            self._last.append((g, over))
        return rewards, ended, cut, done

    def final_views(self, cut: np.ndarray) -> np.ndarray:
        """The last views (K, obs_dim) of the rows `cut` (N,) marks, before they restart."""
        parts = []
        for g, over in self._last:
            rows = over[cut[g.rows][over]]
            if len(rows):
                parts.append(g.observe()[rows])  # its memory holds the step before
        if not parts:
            return np.zeros((0, 0), dtype=np.float32)
        return np.concatenate(parts, axis=0)

    def restart_finished(self) -> None:
        for g, over in self._last:
            g.restart(over, self.rng)
        self._last = []
