"""Time in the hare's range: how much a team's path risks the enemy it is not hunting.

The paper's r2 reward exists to keep robots clear of the hare; this measure tells whether a
policy does. After each step, each of the team's robots counts as exposed when the hare can
attack it (the attack table: in range and in sight). The stag and the hare are the planner's
rule (`arena_cli.world.goals.choose_stag`), chosen on the positions before the step, as the rewards
choose them; the hare's position is the one after the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena_cli.base.codes import Team
from arena_cli.world.arena import Arena
from arena_cli.world.goals import choose_stag


@dataclass(frozen=True)
class Exposure:
    exposed: int  # robot-steps in the hare's attack range
    robot_steps: int

    @property
    def share(self) -> float:
        return self.exposed / self.robot_steps if self.robot_steps else 0.0

    def __add__(self, other: Exposure) -> Exposure:
        return Exposure(self.exposed + other.exposed, self.robot_steps + other.robot_steps)


def hare_exposure(arena: Arena, trace: np.ndarray, steps: np.ndarray, team: Team) -> Exposure:
    """Exposure of `team` over a traced batch: `trace` (T + 1, B, 4) cell ids, `steps` (B,)."""
    own, other = (slice(0, 2), slice(2, 4)) if team is Team.BLUE else (slice(2, 4), slice(0, 2))
    exposed = total = 0
    for t in range(1, int(steps.max(initial=0)) + 1):
        rows = np.flatnonzero(steps >= t)
        before, after = trace[t - 1, rows], trace[t, rows]
        stag = choose_stag(arena, before[:, own], before[:, other])
        hare = after[:, other][np.arange(len(rows)), 1 - stag]
        exposed += int(arena.attack[hare[:, None], after[:, own]].sum())
        total += 2 * len(rows)
    return Exposure(exposed, total)
