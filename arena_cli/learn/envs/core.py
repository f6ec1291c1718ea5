"""What the environments share over the one episode loop (`arena_cli.learn.episodes`): their
episodes, started from arena's match seeds, the check of the actions they are given, and the
robots' positions they report.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from arena_cli.base.codes import N_ACTIONS, Observability, Team
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import SeedChild, child_sequence
from arena_cli.engine.lockstep import match_spawn
from arena_cli.engine.registry import make_policy
from arena_cli.learn.dqn import Reward
from arena_cli.learn.episodes import OBS_SIZE, Episodes, Starts, features
from arena_cli.learn.views import POSITIONS, View
from arena_cli.world.arena import Arena

__all__ = ["OBS_SIZE", "TeamEpisodes", "checked_actions", "features", "positions"]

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


def positions(arena: Arena, cells: np.ndarray, row: int) -> list[list[int]]:
    """The four robots' cells [[x, y] x 4], blue1 blue2 red1 red2, of one row."""
    return arena.cells[cells[row]].tolist()


class TeamEpisodes(Episodes):
    """The environments' episodes: `start(rows, match_seeds)` begins the match of that seed in
    each row: the spawn of `arena run`'s match with that seed, and the opponent's generator
    from that seed's SeedSequence (its SeedChild.BLUE or RED), so an episode equals the
    arena match. The learner sees its robots' views side by side: (N, *view.team_shape),
    (N, 16) for the positions view.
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
        timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
        view: View = POSITIONS,
        rules: Rules = STAG_HUNT,
    ) -> None:
        super().__init__(
            n,
            arena,
            team,
            opponent,
            max_steps,
            observability,
            kind,
            timeout=timeout,
            view=view,
            rules=rules,
        )
        self.seeds = np.zeros(n, dtype=np.int64)
        make_policy(opponent, timeout)  # an unknown or broken spec fails here, not at reset

    def start(self, rows: np.ndarray, match_seeds: Sequence[int]) -> None:
        rows = np.asarray(rows, dtype=np.int64)
        spawns = np.stack([match_spawn(self.arena, int(s)) for s in match_seeds])
        self.seeds[rows] = match_seeds  # int64: a seed out of its range fails here
        child = SeedChild.RED if self.team.other is Team.RED else SeedChild.BLUE
        rngs = [np.random.default_rng(child_sequence(int(s), child)) for s in match_seeds]
        self.restart(rows, Starts(spawns, self.seeds[rows].astype(np.uint64), rngs))

    def observe(self) -> np.ndarray:
        """(N, *view.team_shape) float32: the two robots' views, robot 1's first."""
        return self.features().reshape(self.n, *self.view.team_shape)
