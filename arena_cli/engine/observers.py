"""What each team knows of the enemies, step by step: the observability rules (docs/rules.md
"Observability").

An observer keeps one team's knowledge for every match of a batch and turns the true cells
into what the team's policy is told. Knowledge is per match (per row), so a match plays the
same alone or in any batch; the lidar's noise comes from each match's own seed and step.

Under every observability but `full`, an enemy the team has never located is unknown: `known`
is False and its cell is the arena's centre cell, a placeholder that carries no information
(never the enemy's spawn). Once located it stays known, at its last seen (or, under `lidar`,
last estimated) cell.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arena_cli.base.codes import Observability, Team
from arena_cli.world.arena import Arena


class Observer:
    """`full`: every enemy's true cell, always known."""

    exact = True  # the enemy cells are the true ones: the engine shows its own copy of them

    def __init__(self, arena: Arena, team: Team, n: int) -> None:
        self.arena, self.team = arena, Team(team)
        self.own, self.enemy = self.team.robots, self.team.other.robots

    def restart(self, rows: np.ndarray, cells: np.ndarray, seeds: np.ndarray | None) -> None:
        """New matches begin in `rows` from these (len(rows), 4) cells, with these match
        seeds: forget what was known."""

    def observe(
        self, cells: np.ndarray, t: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(enemy cells as known, enemies visible now or None, enemies known or None: all),
        for the (B, 4) true cells at each match's step `t` (B,); `active` (B,) the rows
        still played (the others keep what they knew)."""
        return cells[:, self.enemy], None, None


class _Remembering(Observer):
    """Seen enemies are known at their true cell, then at the cell where they were last
    seen; `sees(cells)` (B, 2 own robots, 2 enemies) is the team's sensor."""

    exact = False

    def __init__(self, arena: Arena, team: Team, n: int) -> None:
        super().__init__(arena, team, n)
        self.last = np.full((n, 2), arena.centre_cell, dtype=np.int64)
        self.known = np.zeros((n, 2), dtype=bool)

    def restart(self, rows: np.ndarray, cells: np.ndarray, seeds: np.ndarray | None) -> None:
        self.last[rows] = self.arena.centre_cell
        self.known[rows] = False

    def sees(self, cells: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def observe(
        self, cells: np.ndarray, t: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        seen = self.sees(cells).any(axis=1) & active[:, None]
        self.known |= seen
        self.last = np.where(seen, cells[:, self.enemy], self.last)
        return self.last, seen, self.known


class FusedObserver(_Remembering):
    """`fused`: an enemy is known while either of the team's robots sees it (line of sight
    within vision range), then at the cell where it was last seen."""

    def sees(self, cells: np.ndarray) -> np.ndarray:
        own, enemy = cells[:, self.own], cells[:, self.enemy]
        return self.arena.vision[own[:, :, None], enemy[:, None, :]]


class CameraObserver(_Remembering):
    """`camera`: each robot sees only what lies in a CAMERA_FOV_DEG cone around its heading,
    in line of sight within vision range. A robot's heading is its last move's direction; at
    the spawn it faces the axis direction closest to the map's centre (a robot turns towards
    the arena before the match)."""

    def __init__(self, arena: Arena, team: Team, n: int) -> None:
        super().__init__(arena, team, n)
        self.heading = np.zeros((n, 2), dtype=np.int64)  # up, down, left, right (camera_cone)
        self.prev = np.full((n, 2), -1, dtype=np.int64)

    def restart(self, rows: np.ndarray, cells: np.ndarray, seeds: np.ndarray | None) -> None:
        super().restart(rows, cells, seeds)
        self.prev[rows] = -1

    def _towards_centre(self, own: np.ndarray) -> np.ndarray:
        xy = self.arena.cells[own] + 0.5
        d = np.array([self.arena.width / 2, self.arena.height / 2]) - xy
        # up, down, left, right as unit vectors (y grows downwards)
        units = np.array([[0.0, -1.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]])
        return np.argmax(d @ units.T, axis=-1)

    def sees(self, cells: np.ndarray) -> np.ndarray:
        own, enemy = cells[:, self.own], cells[:, self.enemy]
        fresh = self.prev < 0
        if fresh.any():
            self.heading[fresh] = self._towards_centre(own[fresh])
        xy, before = self.arena.cells[own], self.arena.cells[np.maximum(self.prev, 0)]
        delta = xy - before
        moved = ~fresh & (np.abs(delta).sum(axis=-1) > 0)
        # a move is one step along one axis: up, down, left, right
        step = np.select(
            [delta[..., 1] < 0, delta[..., 1] > 0, delta[..., 0] < 0], [0, 1, 2], default=3
        )
        self.heading = np.where(moved, step, self.heading)
        self.prev = own.copy()
        cone = self.arena.camera_cone
        return cone[self.heading[:, :, None], own[:, :, None], enemy[:, None, :]]


class LidarObserver(Observer):
    """`lidar`: the enemies as the simulated lidar, the detector and the team's fusion
    estimate them (arena_cli.world.sensing). One sensing pass serves both teams of a step."""

    exact = False

    def __init__(self, arena: Arena, team: Team, n: int, shared: LidarSensing) -> None:
        super().__init__(arena, team, n)
        self.shared = shared

    def restart(self, rows: np.ndarray, cells: np.ndarray, seeds: np.ndarray | None) -> None:
        if self.team is Team.BLUE:  # once per restart: the sensing is shared
            if seeds is None:
                raise ValueError("lidar observability needs the new matches' seeds")
            self.shared.restart(rows, seeds)

    def observe(
        self, cells: np.ndarray, t: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        est = self.shared.estimates(cells, t, active)[self.team]
        known = est.known & (est.cells >= 0)
        return np.where(known, est.cells, self.arena.centre_cell), est.seen, known


class LidarSensing:
    """Both teams' lidar estimates, made once per step of a batch; noise from each match's
    seed (`seeds`), so a match senses the same in any batch and on any worker."""

    def __init__(self, arena: Arena, seeds: np.ndarray) -> None:
        from arena_cli.world.sensing import Detector, MatchSensing, lidar_tables, match_noise_key

        self.arena = arena
        self.keys = np.array([match_noise_key(int(s)) for s in seeds], dtype=np.uint64)
        self.sensing = MatchSensing(_detector(arena, Detector, lidar_tables), self.keys)
        self._at: tuple[np.ndarray, np.ndarray] | None = None  # the cells and clocks sensed
        self._estimates: dict[Team, Any] = {}
        self._fresh = np.zeros(len(seeds), dtype=bool)  # restarted since the last sensing

    def restart(self, rows: np.ndarray, seeds: np.ndarray) -> None:
        from arena_cli.world.sensing import match_noise_key

        self.keys[rows] = [match_noise_key(int(s)) for s in seeds]
        self.sensing.match_keys = self.keys
        self.sensing.restart(rows)
        self._fresh[rows] = True

    def estimates(self, cells: np.ndarray, t: np.ndarray, active: np.ndarray) -> dict:
        """Both teams' estimates at these cells and clocks, each match sensed once a step:
        asked again at the same step after some matches restarted, only those are sensed
        (sensing a match twice at one step would age its tracks twice)."""
        if self._at is not None:
            same = (cells == self._at[0]).all(axis=1) & (t == self._at[1])
            if same.all() and not self._fresh.any():
                return self._estimates
            if (same | self._fresh).all():  # only restarted matches are new
                rows = self._fresh & active
                blue, red, _ = self.sensing.step(cells, t, rows)
                self._estimates = {
                    Team.BLUE: _merged(self._estimates[Team.BLUE], blue, rows),
                    Team.RED: _merged(self._estimates[Team.RED], red, rows),
                }
                self._at, self._fresh[:] = (cells.copy(), t.copy()), False
                return self._estimates
        blue, red, _ = self.sensing.step(cells, t, active)
        self._estimates = {Team.BLUE: blue, Team.RED: red}
        self._at, self._fresh[:] = (cells.copy(), t.copy()), False
        return self._estimates


def _merged(old: Any, new: Any, rows: np.ndarray) -> Any:
    """A team estimate: `new`'s in the (B,) `rows`, `old`'s elsewhere (candidates padded
    with NaN to the wider of the two)."""
    width = max(old.candidates.shape[1], new.candidates.shape[1])

    def padded(c: np.ndarray) -> np.ndarray:
        out = np.full((len(c), width, 2), np.nan)
        out[:, : c.shape[1]] = c
        return out

    pick = rows[:, None]
    return type(old)(
        np.where(pick[..., None], new.xy, old.xy),
        np.where(pick, new.cells, old.cells),
        np.where(pick, new.known, old.known),
        np.where(pick, new.seen, old.seen),
        np.where(pick[..., None], padded(new.candidates), padded(old.candidates)),
    )


_DETECTORS: dict[tuple, object] = {}
_MAX_DETECTORS = 16  # about 15 MB each on a 32 x 20 map


def _detector(arena: Arena, detector_class, tables):
    """The map's detector, built once per process (its tables take about a second)."""
    key = (arena.spec.sha256, arena.spec.lidar)
    if key not in _DETECTORS:
        if len(_DETECTORS) >= _MAX_DETECTORS:  # a training over a suite meets many maps
            _DETECTORS.pop(next(iter(_DETECTORS)))
        _DETECTORS[key] = detector_class(tables(arena))
    return _DETECTORS[key]


def make_observers(
    observability: Observability | str, arena: Arena, n: int, seeds: np.ndarray | None
) -> dict[Team, Observer]:
    """Both teams' observers for a batch of n matches (`seeds`: their match seeds, which the
    lidar's noise needs)."""
    kind = Observability(observability)
    if kind is Observability.LIDAR:
        if seeds is None:
            raise ValueError("lidar observability needs the batch's match seeds")
        shared = LidarSensing(arena, np.asarray(seeds))
        return {team: LidarObserver(arena, team, n, shared) for team in Team}
    kinds = {
        Observability.FULL: Observer,
        Observability.FUSED: FusedObserver,
        Observability.CAMERA: CameraObserver,
    }
    return {team: kinds[kind](arena, team, n) for team in Team}
