"""A policy that plays one team of a batch whose matches restart one at a time.

Environments (the DQN trainer's, the vector environments) restart a match in a row as soon as
it ends. A policy with `reset_rows` is told so and keeps playing the whole batch; one without
it is played as one object per row, each reset on its own, which is slower but exactly what
a single-match environment would do.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from arena_cli.engine import guard
from arena_cli.engine.lockstep import BadActions, checked_actions
from arena_cli.engine.policy import Observation, Policy
from arena_cli.engine.registry import make_policy
from arena_cli.world.arena import Arena


class OpponentFailure(Exception):
    """The opponent raised, hung or returned bad actions; `row` is the match it concerns."""

    def __init__(self, row: int, detail: str) -> None:
        super().__init__(detail)
        self.row, self.detail = row, detail


class BatchedOpponent:
    def __init__(
        self,
        spec: str,
        arena: Arena,
        team: str,
        rngs: Sequence[np.random.Generator],
        timeout: float | None,
    ) -> None:
        # the policies' own arena object: what they force onto it reaches nobody else
        self.spec, self.arena, self.team, self.timeout = spec, arena.view(), team, timeout
        first = make_policy(spec, timeout)
        self.batched = callable(getattr(first, "reset_rows", None))
        self.steps = np.zeros(len(rngs), dtype=np.int64)  # each row's steps in its match
        if self.batched:
            self.policies: list[Policy] = [first]
            self._call(first.reset, self.arena, team, rngs, row=0)
        else:
            self.policies = [first, *(make_policy(spec, timeout) for _ in rngs[1:])]
            for row, (policy, rng) in enumerate(zip(self.policies, rngs, strict=True)):
                self._call(policy.reset, self.arena, team, [rng], row=row)

    def restart(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """New matches begin in `rows`, each with its own generator."""
        self.steps[rows] = 0
        if self.batched:
            self._call(
                self.policies[0].reset_rows, rows, rngs, row=int(rows[0]) if len(rows) else 0
            )  # type: ignore[attr-defined]
            return
        for row, rng in zip(rows.tolist(), rngs, strict=True):
            self.policies[row] = make_policy(self.spec, self.timeout)
            self._call(self.policies[row].reset, self.arena, self.team, [rng], row=row)

    def act(self, obs: Observation) -> np.ndarray:
        """(B, 2) checked actions; OpponentFailure if the policy fails."""
        if self.batched:
            try:
                actions = checked_actions(self.policies[0], obs, self.timeout)
            except BadActions as bad:
                raise OpponentFailure(bad.row, bad.detail) from None
        else:
            actions = np.zeros((obs.batch, 2), dtype=np.int64)
            for row, policy in enumerate(self.policies):
                one = _row(obs, row, int(self.steps[row]))
                try:
                    actions[row] = checked_actions(policy, one, self.timeout)[0]
                except BadActions as bad:
                    raise OpponentFailure(row, bad.detail) from None
        self.steps += obs.active
        return actions

    def _call(self, fn, *args, row: int) -> None:
        try:
            guard.call(fn, *args, timeout=self.timeout)
        except guard.PolicyCallError as exc:
            raise OpponentFailure(row, f"in {fn.__name__} {exc.detail}") from None


def _row(obs: Observation, row: int, step: int) -> Observation:
    """One match of a batch's observation, as a batch of one (for one object per row)."""
    one = slice(row, row + 1)

    def cut(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[one]

    return replace(
        obs,
        step=step,
        own_cells=obs.own_cells[one],
        enemy_cells=obs.enemy_cells[one],
        active=obs.active[one],
        visible=cut(obs.visible),
        known=cut(obs.known),
    )
