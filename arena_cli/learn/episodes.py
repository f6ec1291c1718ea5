"""The one episode loop of learn/: N episodes of one team against an opponent policy, batched
on the engine's `Lockstep`. The DQN trainer and every environment step through `Episodes`;
they differ only in where new matches come from (`Starts`) and when a finished row restarts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from arena_cli.base.codes import Observability, Outcome, Team
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.engine.lockstep import Lockstep, StepResult
from arena_cli.engine.opponent import BatchedOpponent
from arena_cli.learn.dqn import Payoff, Reward
from arena_cli.learn.dqn.rewards import reward as shaped_reward
from arena_cli.learn.views import POSITIONS, View, ViewKind, robot_views
from arena_cli.world.arena import Arena
from arena_cli.world.goals import choose_stag, stag_and_hare

OBS_SIZE = 8  # per robot: itself, its ally, enemy 1, enemy 2, each (x, y) scaled to [0, 1]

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


def views(batch: Lockstep, team: Team, view: View = POSITIONS) -> np.ndarray:
    """(B, 2, *view.robot_shape) float32: each robot's view (`arena_cli.learn.views`) of
    what the team knows now; the positions view in one gather (`features`)."""
    if view.kind is ViewKind.POSITIONS:
        return features(batch, team)
    own = batch.cells[:, team.robots]
    health = None
    if view.health and batch.health is not None:
        order = [*range(4)[team.robots], *range(4)[team.other.robots]]
        health = batch.health[:, order] / float(batch.rules.health)
    if batch.observers[team].exact:
        enemies = batch.cells[:, team.other.robots]
        return robot_views(view, batch.arena, own, enemies, health=health)
    enemies, visible, known = batch.known_enemies(team)
    return robot_views(view, batch.arena, own, enemies, known, visible, health)


def enemies_seen(batch: Lockstep, team: Team) -> tuple[np.ndarray, np.ndarray]:
    """(B, 2) the enemies' cells as `team` knows them, and (B, 2) whether it sees each now."""
    if batch.observers[team].exact:
        cells = batch.cells[:, team.other.robots]
        return cells, np.ones(cells.shape, dtype=bool)
    enemies, visible, _ = batch.known_enemies(team)
    return enemies, visible


def goals(arena: Arena, cells: np.ndarray, team: Team) -> tuple[np.ndarray, np.ndarray]:
    """(stag, hare) cells for a team, chosen before a move by the planner's own rule."""
    own, enemies = cells[:, team.robots], cells[:, team.other.robots]
    return stag_and_hare(enemies, choose_stag(arena, own, enemies))


def rewards(
    arena: Arena,
    kind: Reward,
    team: Team,
    after: np.ndarray,
    stag: np.ndarray | None,
    hare: np.ndarray | None,
    result: StepResult,
    payoff: Payoff = Payoff.EVERY_STEP,
) -> np.ndarray:
    """(B, 2) float32 rewards of the team's two robots for one step (`win` needs no goals:
    stag and hare may be None; the terminal payoff is paid on the team's own 2 vs 1 only).
    Under combat rules `win` pays +1 for a won match and -1 for a lost one, when it ends."""
    blue = team is Team.BLUE
    ours, theirs = (result.blue_2v1, result.red_2v1) if blue else (result.red_2v1, result.blue_2v1)
    if kind is Reward.WIN:
        if result.blue_won is not None and result.red_won is not None:  # combat
            won, lost = (
                (result.blue_won, result.red_won) if blue else (result.red_won, result.blue_won)
            )
            value = won.astype(np.float32) - lost
        else:
            value = (ours & result.ended).astype(np.float32) - (theirs & result.ended)
        return np.repeat(value[:, None], 2, axis=1).astype(np.float32)
    assert stag is not None and hare is not None
    won = ours if payoff is Payoff.TERMINAL else None
    return shaped_reward(arena, kind.value, after[:, team.robots], stag, hare, won)


@dataclass(frozen=True)
class Starts:
    """New matches for some rows: their (k, 4) spawn cells, the lidar's noise seeds (k,)
    (None: the observability needs none), and the opponent's k generators."""

    spawns: np.ndarray
    sensing_seeds: np.ndarray | None
    opponent_rngs: Sequence[np.random.Generator]


@dataclass(frozen=True)
class Step:
    """One step of every row: (N, 2) per-robot rewards (0 in rows that were not playing)
    and the engine's result (`ended`: terminated by a 2 vs 1; `timed_out`: truncated)."""

    rewards: np.ndarray
    result: StepResult

    @property
    def score(self) -> np.ndarray:
        """(N,) float32: the team's reward, its two robots' summed."""
        return self.rewards.sum(axis=1).astype(np.float32, copy=False)


class Episodes:
    """N episodes of `team` against the `opponent` policy spec, on one Lockstep batch.

    `restart(rows, starts)` begins new matches in some rows (the first call, every row, builds
    the batch and the opponent); `step(actions)` plays the team's (N, 2) actions with the
    opponent's, pays the rewards and ends matches; a finished row waits, not moving and
    scoring 0, until it is restarted.
    """

    def __init__(
        self,
        n: int,
        arena: Arena,
        team: Team | str,
        opponent: str,
        max_steps: int,
        observability: Observability | str,
        kind: Reward | str,
        payoff: Payoff | str = Payoff.EVERY_STEP,
        timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
        view: View = POSITIONS,
        rules: Rules = STAG_HUNT,
    ) -> None:
        self.rules = rules
        self.n, self.arena, self.team, self.view = n, arena, Team(team), view
        self.opponent_spec, self.max_steps, self.timeout = opponent, max_steps, timeout
        self.observability, self.kind = Observability(observability), Reward(kind)
        self.payoff = Payoff(payoff)
        self.batch: Lockstep | None = None
        self.opponent: BatchedOpponent | None = None

    def restart(self, rows: np.ndarray, starts: Starts) -> None:
        """Begin new matches in `rows` (the first time: in every row, and build the batch)."""
        rows = np.asarray(rows, dtype=np.int64)
        if self.batch is None:
            self._begin(rows, starts)
            return
        assert self.opponent is not None
        self.batch.restart(rows, starts.spawns, starts.sensing_seeds)
        self.opponent.restart(rows, starts.opponent_rngs)

    def _begin(self, rows: np.ndarray, starts: Starts) -> None:
        assert len(rows) == self.n, "the first start begins every row"
        cells = np.zeros((self.n, 4), dtype=np.int64)
        cells[rows] = starts.spawns
        seeds = None
        if starts.sensing_seeds is not None:
            seeds = np.zeros(self.n, dtype=np.uint64)
            seeds[rows] = starts.sensing_seeds
        rngs = [starts.opponent_rngs[i] for i in np.argsort(rows)]
        self.opponent = BatchedOpponent(
            self.opponent_spec, self.arena, self.team.other.value, rngs, self.timeout
        )
        self.batch = Lockstep(
            self.arena,
            cells,
            max_steps=self.max_steps,
            observability=self.observability,
            seeds=seeds,
            rules=self.rules,
        )

    def features(self) -> np.ndarray:
        """(N, 2, *view.robot_shape) float32: each of the team's robots' view (`views`)."""
        assert self.batch is not None
        return views(self.batch, self.team, self.view)

    def enemies_seen(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) the enemies' cells as the team knows them, and (N, 2) whether it sees each
        now (under full observability: always)."""
        assert self.batch is not None
        return enemies_seen(self.batch, self.team)

    def step(self, actions: np.ndarray) -> Step:
        """One joint move: the team's (N, 2) actions, valid ones (the callers check them)."""
        batch, opponent = self.batch, self.opponent
        assert batch is not None and opponent is not None
        theirs = opponent.act(batch.observe(self.team.other))
        pair = [actions, theirs] if self.team is Team.BLUE else [theirs, actions]
        joint = np.concatenate(pair, axis=1)
        shaped = self.kind is not Reward.WIN  # `win` needs no goals
        # the goal a move is judged against is the one chosen before it (the planner's rule)
        stag, hare = goals(self.arena, batch.cells, self.team) if shaped else (None, None)
        active = None if batch.everyone_plays else batch.active.copy()
        result = batch.step(joint)
        per_robot = rewards(
            self.arena, self.kind, self.team, batch.cells, stag, hare, result, self.payoff
        )
        if active is not None:  # rows awaiting a restart score 0
            per_robot = np.where(active[:, None], per_robot, 0.0).astype(np.float32)
        return Step(per_robot, result)

    def outcome(self, row: int) -> str:
        """How the match in `row` ended: blue, red, draw or timeout."""
        assert self.batch is not None
        return Outcome(int(self.batch.outcome[row])).label
