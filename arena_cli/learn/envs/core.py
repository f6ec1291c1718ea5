"""The one implementation under every environment: arena's engine, rewards and features.

No second step loop: episodes advance on the engine's `Lockstep`; observations are the DQN's
8 numbers (those of `arena_cli.learn.dqn.features`, gathered in one go); rewards are arena's reward
functions (`arena_cli.learn.dqn.rewards`) plus `win`. `TeamEpisodes` plays N episodes of one team
against an opponent policy, batched, restarting rows one by one; the PettingZoo environment
uses the helpers below with all four robots played from outside.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum

import numpy as np

from arena_cli.base.codes import N_ACTIONS, Observability, Outcome, Team
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.base.seeds import match_sequences
from arena_cli.engine.lockstep import Lockstep, StepResult, match_spawn
from arena_cli.engine.opponent import BatchedOpponent
from arena_cli.engine.registry import make_policy
from arena_cli.learn.dqn.rewards import reward as shaped_reward
from arena_cli.world.arena import Arena
from arena_cli.world.goals import choose_stag, stag_and_hare

OBS_SIZE = 8  # per robot: itself, its ally, enemy 1, enemy 2, each (x, y) scaled to [0, 1]
_FEW_ACTIONS = 32  # up to this many, actions are checked in Python (numpy's calls cost more)


def checked_actions(actions: object, shape: tuple[int, int], high: int = N_ACTIONS) -> np.ndarray:
    """Actions as an int64 array of `shape`, each from 0 to `high` - 1 (ValueError naming the
    bad one): an index past the move table would otherwise fail deep in the engine."""
    raw = np.asarray(actions)
    if raw.size != shape[0] * shape[1] or raw.dtype.kind not in "iub":
        raise ValueError(
            f"actions must be {shape[0] * shape[1]} integers 0-{high - 1}, "
            f"got {raw.size} of dtype {raw.dtype}"
        )
    out = raw.astype(np.int64).reshape(shape)
    if out.size <= _FEW_ACTIONS:  # a single env's
        values = out.ravel().tolist()
        if min(values) >= 0 and max(values) < high:
            return out
    bad = (out < 0) | (out >= high)
    if bad.any():
        row, robot = (int(i[0]) for i in bad.nonzero())
        raise ValueError(
            f"actions must be integers 0-{high - 1}, got {out[row, robot]} "
            f"(env {row}, robot {robot})"
        )
    return out


class RewardKind(StrEnum):
    """Per robot and step: arena's shaped rewards (docs/rules.md, the README's DQN section)
    with the stag hunt payoff, or `win`: +1 on the team's 2 vs 1, -1 on the enemy's."""

    R1 = "r1"
    R2 = "r2"
    R2_PRINTED = "r2-printed"
    SPARSE = "sparse"
    WIN = "win"


# Each robot's view as columns of [own robot 1, own robot 2, enemy 1, enemy 2]: itself, its
# ally, the enemies (the order of `arena_cli.learn.dqn.features.observe`, model1)
_VIEWS = np.array([[0, 1, 2, 3], [1, 0, 2, 3]])
# the same as columns of the engine's (B, 4) cells, blue1 blue2 red1 red2, for each team
_TRUE_VIEWS = {Team.BLUE: _VIEWS, Team.RED: np.array([[2, 3, 0, 1], [3, 2, 0, 1]])}


def features(batch: Lockstep, team: Team) -> np.ndarray:
    """(B, 2, 8) float32: each robot's view, enemies as the team knows them: the DQN's
    features (`arena_cli.learn.dqn.features.observe`, model1), in one gather from the cells."""
    if batch.observers[team].exact:  # the enemies as they are: all in the engine's cells
        views = batch.cells[:, _TRUE_VIEWS[team]]
    else:  # no Observation: nothing here is handed to a policy
        enemies = batch.known_enemies(team)[0]
        views = np.concatenate([batch.cells[:, team.robots], enemies], axis=1)[:, _VIEWS]
    return batch.arena.unit_cells[views].reshape(len(views), 2, 2 * 4)


def goals(arena: Arena, cells: np.ndarray, team: Team) -> tuple[np.ndarray, np.ndarray]:
    """(stag, hare) cells for a team, chosen before a move by the planner's own rule."""
    own, enemies = cells[:, team.robots], cells[:, team.other.robots]
    return stag_and_hare(enemies, choose_stag(arena, own, enemies))


def rewards(
    arena: Arena,
    kind: RewardKind,
    team: Team,
    after: np.ndarray,
    stag: np.ndarray | None,
    hare: np.ndarray | None,
    result: StepResult,
) -> np.ndarray:
    """(B, 2) float32 rewards of the team's two robots for one step (`win` needs no goals:
    stag and hare may be None)."""
    if kind is RewardKind.WIN:
        ours, theirs = (
            (result.blue_2v1, result.red_2v1)
            if team is Team.BLUE
            else (result.red_2v1, result.blue_2v1)
        )
        value = (ours & result.ended).astype(np.float32) - (theirs & result.ended)
        return np.repeat(value[:, None], 2, axis=1).astype(np.float32)
    return shaped_reward(arena, kind.value, after[:, team.robots], stag, hare)


def positions(arena: Arena, cells: np.ndarray, row: int) -> list[list[int]]:
    """The four robots' cells [[x, y] x 4], blue1 blue2 red1 red2, of one row."""
    return arena.cells[cells[row]].tolist()


class TeamEpisodes:
    """N episodes of `team` against an opponent policy, on one Lockstep batch.

    `start(rows, match_seeds)` begins the match of that seed in each row: the spawn of
    `arena run`'s match with that seed, and the opponent's generator from that seed's
    SeedSequence (child 1 for blue, 2 for red), so an episode equals the arena match.
    """

    def __init__(
        self,
        n: int,
        arena: Arena,
        team: Team | str,
        opponent: str,
        max_steps: int,
        observability: Observability | str,
        kind: RewardKind | str,
        timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
    ) -> None:
        self.n, self.arena, self.team = n, arena, Team(team)
        self.opponent_spec, self.max_steps, self.timeout = opponent, max_steps, timeout
        self.observability, self.kind = Observability(observability), RewardKind(kind)
        self.batch: Lockstep | None = None
        self.opponent: BatchedOpponent | None = None
        self.seeds = np.zeros(n, dtype=np.int64)
        make_policy(opponent, timeout)  # an unknown or broken spec fails here, not at reset

    def _opponent_rngs(self, seeds: Sequence[int]) -> list[np.random.Generator]:
        child = 2 if self.team.other is Team.RED else 1
        return [np.random.default_rng(match_sequences(int(s))[child]) for s in seeds]

    def start(self, rows: np.ndarray, match_seeds: Sequence[int]) -> None:
        rows = np.asarray(rows, dtype=np.int64)
        spawns = np.stack([match_spawn(self.arena, int(s)) for s in match_seeds])
        self.seeds[rows] = match_seeds
        if self.batch is None:
            assert len(rows) == self.n, "the first start begins every row"
            cells = np.zeros((self.n, 4), dtype=np.int64)
            cells[rows] = spawns
            self.batch = Lockstep(
                self.arena,
                cells,
                max_steps=self.max_steps,
                observability=self.observability,
                seeds=self.seeds.astype(np.uint64),
            )
            order = np.argsort(rows)
            rngs = self._opponent_rngs([match_seeds[i] for i in order])
            self.opponent = BatchedOpponent(
                self.opponent_spec, self.arena, self.team.other.value, rngs, self.timeout
            )
            return
        assert self.opponent is not None
        self.batch.restart(rows, spawns, np.asarray(match_seeds, dtype=np.uint64))
        self.opponent.restart(rows, self._opponent_rngs(match_seeds))

    def observe(self) -> np.ndarray:
        """(N, 16) float32: the two robots' 8-number views, concatenated."""
        assert self.batch is not None
        return features(self.batch, self.team).reshape(self.n, 2 * OBS_SIZE)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, StepResult]:
        """One joint move of the active rows, for (N, 2) actions checked by `checked_actions`:
        (team rewards (N,), the engine's step result)."""
        batch, opponent = self.batch, self.opponent
        assert batch is not None and opponent is not None
        theirs = opponent.act(batch.observe(self.team.other))
        pair = [actions, theirs] if self.team is Team.BLUE else [theirs, actions]
        joint = np.concatenate(pair, axis=1)
        shaped = self.kind is not RewardKind.WIN  # `win` needs no goals
        stag, hare = goals(self.arena, batch.cells, self.team) if shaped else (None, None)
        active = None if batch.everyone_plays else batch.active.copy()
        result = batch.step(joint)
        per_robot = rewards(self.arena, self.kind, self.team, batch.cells, stag, hare, result)
        score = per_robot.sum(axis=1).astype(np.float32, copy=False)
        if active is not None:  # rows awaiting a reset score 0
            score = np.where(active, score, 0.0).astype(np.float32)
        return score, result

    def outcome(self, row: int) -> str:
        assert self.batch is not None
        return Outcome(int(self.batch.outcome[row])).label
