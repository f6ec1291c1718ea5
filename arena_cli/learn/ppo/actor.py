"""A PPO actor as a policy, for the `ppo` door and the training's evaluations on held-out
maps: it plays the stochastic policy it learned, each robot's move drawn from the actor's
probabilities with the match's own generator, so a match replays the same on any worker.
(Played greedily, the most likely move every step, a learner trained against `stop` fell
from 68% of the points to 51%: it stalls where its probabilities break ties.)"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from arena_cli.base.codes import Observability, Outcome
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.policy import BasePolicy, Observation
from arena_cli.engine.registry import make_policy
from arena_cli.learn.ppo.memory import Inputs
from arena_cli.learn.ppo.network import ActorCritic, drawn
from arena_cli.learn.views import observed_views
from arena_cli.world.arena import Arena

EVAL_BASE_SEED = 2_000_003  # the evaluations' spawns, apart from any run's seeds


_BLOCK = 64  # uniforms drawn at once from a match's generator (two a step)


class Actor(BasePolicy):
    """A network in hand, played on what the team observes, read as `inputs`: each robot's
    move drawn from its probabilities (inverse CDF of one uniform from the match's generator)."""

    def __init__(self, network: ActorCritic, inputs: Inputs) -> None:
        super().__init__(None)
        self.network, self.inputs = network, inputs

    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(arena, team, rngs)
        self.rngs = list(rngs)
        self._turn = np.zeros(len(rngs), dtype=np.int64)
        self._block = np.zeros((len(rngs), _BLOCK, 2))
        self.memory = self.inputs.memory(len(rngs))

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        for row, rng in zip(rows.tolist(), rngs, strict=True):
            self.rngs[row] = rng
        self._turn[rows] = 0
        self.memory.reset(rows)

    def _uniforms(self, rows: np.ndarray) -> np.ndarray:
        """(len(rows), 2): each row's next two uniforms, its own generator's sequence."""
        turn = self._turn[rows] % _BLOCK
        for row in rows[turn == 0].tolist():
            self._block[row] = self.rngs[row].random((_BLOCK, 2))
        self._turn[rows] += 1
        return self._block[rows, turn]

    def act(self, obs: Observation) -> np.ndarray:
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if len(rows):
            now = observed_views(self.inputs.view, obs, rows).reshape(len(rows), -1)
            # seen as the training sees it (`enemies_seen`): under full, every enemy always
            sees = np.ones((len(rows), 2), bool) if obs.visible is None else obs.visible[rows]
            # a caller's own Observation may not give the clock: the map's then
            left = obs.steps_left
            if left is None:
                left = np.full(len(rows), obs.arena.spec.max_steps - obs.step)
            else:
                left = left[rows]
            shown = self.memory.show(rows, now, obs.enemy_cells[rows], sees, left)
            self.memory.remember()
            actions[rows] = drawn(self.network, shown, self._uniforms(rows))
        return actions


@dataclass(frozen=True)
class Score:
    """The learner's results against one opponent: points (win 1, draw or timeout 0.5)
    over matches, and its 2 vs 1 rate (success: its 2 vs 1 at the final step)."""

    points: float
    matches: int
    successes: int

    @property
    def rate(self) -> float:
        return self.points / self.matches

    @property
    def success_rate(self) -> float:
        return self.successes / self.matches


def learner_points(outcome: np.ndarray, learner_blue: bool) -> np.ndarray:
    """(B,) the learner's points from (B,) Outcome codes."""
    won = Outcome.BLUE if learner_blue else Outcome.RED
    lost = Outcome.RED if learner_blue else Outcome.BLUE
    return np.where(outcome == won, 1.0, np.where(outcome == lost, 0.0, 0.5))


def evaluate(
    arenas: Sequence[Arena],
    network: ActorCritic,
    inputs: Inputs,
    opponent: str,
    matches: int,
    max_steps: int | None = None,
    observability: Observability | str = Observability.FULL,
    timeout: float | None = None,
    rules: Rules = STAG_HUNT,
) -> Score:
    """The learner against `opponent` in colour-swapped pairs spread over `arenas`
    (pair k on map k mod their number, the same spawn both ways), on fixed seeds."""
    was_training = network.training
    network.eval()
    points, successes, played = 0.0, 0, 0
    try:
        for m, arena in enumerate(arenas):
            pairs = range(m, matches // 2, len(arenas))
            seeds = [match_seed(EVAL_BASE_SEED, m, k) for k in pairs]
            if not seeds:
                continue
            for learner_blue in (True, False):
                me, them = Actor(network, inputs), make_policy(opponent, timeout)
                blue, red = (me, them) if learner_blue else (them, me)
                result = play_batch(
                    arena,
                    blue,
                    red,
                    seeds,
                    max_steps=max_steps,
                    observability=observability,
                    timeout=timeout,
                    rules=rules,
                )
                points += float(learner_points(result.outcome, learner_blue).sum())
                ok = result.blue_success if learner_blue else result.red_success
                successes += int(ok.sum())
                played += len(seeds)
    finally:
        network.train(was_training)
    return Score(points, played, successes)
