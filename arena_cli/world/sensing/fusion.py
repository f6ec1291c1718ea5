"""Fusion of a team's two lidars and tracking of the two enemies, batched over teams.

Design (the rules and their gates): docs/perception.md#fusion-and-tracking
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena_cli.world.arena import Arena
from arena_cli.world.sensing.detect import KEPT, Detections, Detector
from arena_cli.world.sensing.lidar import scan_keys


@dataclass(frozen=True)
class FusionSettings:
    """Fusion and tracking rules, in cells and steps (docs/perception.md#fusion-and-tracking).

    Attributes:
        ally_gate: a detection this close to one of the team's robots is that robot. A
            robot's estimate errs by well under 0.5 cells (p95 about 0.2), and an enemy
            cannot stand closer than one cell, so 1.2 loses almost no enemy.
        merge_distance: two robots' detections closer than this are one object (1.0: an
            enemy's two estimates differ by at most a few tenths; two enemies stand at least
            one cell apart, and enemies in neighbouring cells may merge).
        max_candidates: candidates kept a step, strongest first.
        track_gate: estimation error allowed on top of the enemy's possible movement.
        max_speed: cells an enemy can move a step (one: a 4-connected move).
        new_track_separation: an unknown slot only starts from a candidate farther than
            this from every known slot's estimate.
    """

    ally_gate: float = 1.2
    merge_distance: float = 1.0
    max_candidates: int = 4
    track_gate: float = 1.5
    max_speed: float = 1.0
    new_track_separation: float = 1.5


@dataclass
class TrackState:
    """The tracker's memory for T teams, kept between steps (and per match: rows are teams).

    Attributes:
        xy: (T, 2, 2) float64 each slot's last estimate, NaN while unknown.
        known: (T, 2) bool: the slot has had a detection since the match began.
        age: (T, 2) int64 steps since the slot's last detection (0: detected this step).
    """

    xy: np.ndarray
    known: np.ndarray
    age: np.ndarray

    @classmethod
    def new(cls, teams: int) -> TrackState:
        return cls(
            np.full((teams, 2, 2), np.nan),
            np.zeros((teams, 2), bool),
            np.zeros((teams, 2), np.int64),
        )

    def reset(self, rows: np.ndarray) -> None:
        """Forget everything for these teams (their matches restart)."""
        self.xy[rows] = np.nan
        self.known[rows] = False
        self.age[rows] = 0

    def copy(self) -> TrackState:
        return TrackState(self.xy.copy(), self.known.copy(), self.age.copy())


@dataclass(frozen=True)
class TeamEstimate:
    """What T teams know of their enemies after one step.

    Attributes:
        xy: (T, 2, 2) float64 world estimate of each enemy slot, NaN while unknown.
        cells: (T, 2) int64 the free cell nearest each estimate, -1 while unknown.
        known: (T, 2) bool.
        seen: (T, 2) bool: the slot was given a detection this step.
        candidates: (T, C, 2) float64 this step's fused candidates (NaN padding), strongest
            first: for evaluation and figures.
    """

    xy: np.ndarray
    cells: np.ndarray
    known: np.ndarray
    seen: np.ndarray
    candidates: np.ndarray


def team_candidates(
    det: Detections,
    scan_team: np.ndarray,
    own_xy: np.ndarray,
    settings: FusionSettings,
) -> tuple[np.ndarray, np.ndarray]:
    """Rules 1-3: each team's candidates, (T, C, 2) xy (NaN padding) and (T, C) weights.

    det: a batch's detections (only `kept` ones are used); scan_team: (S,) team of each scan;
    own_xy: (T, 2, 2) world positions of each team's two robots.
    """
    n_teams, cap = len(own_xy), settings.max_candidates
    out_xy = np.full((n_teams, cap, 2), np.nan)
    out_w = np.zeros((n_teams, cap))
    keep = np.flatnonzero(det.status == KEPT)
    scan_of = det.scan[keep]
    team = scan_team[scan_of]
    x, y = det.xy[keep, 0], det.xy[keep, 1]
    # 1. own robots
    own = own_xy[team]
    g2 = settings.ally_gate**2
    mine = ((x - own[:, 0, 0]) ** 2 + (y - own[:, 0, 1]) ** 2 < g2) | (
        (x - own[:, 1, 0]) ** 2 + (y - own[:, 1, 1]) ** 2 < g2
    )
    sel = ~mine
    if not sel.any():
        return out_xy, out_w
    team, scan_of, x, y = team[sel], scan_of[sel], x[sel], y[sel]
    w = det.points[keep][sel].astype(np.float64)
    if (np.diff(team) < 0).any():  # detections come by scan; scans need not come by team
        order = np.argsort(team, kind="stable")
        team, scan_of, x, y, w = team[order], scan_of[order], x[order], y[order], w[order]
    rank = np.arange(len(team)) - np.searchsorted(team, team)
    width = int(rank.max()) + 1
    px = np.full((n_teams, width), np.nan)
    py = np.full((n_teams, width), np.nan)
    pw = np.zeros((n_teams, width))
    ps = np.full((n_teams, width), -1)
    px[team, rank], py[team, rank], pw[team, rank], ps[team, rank] = x, y, w, scan_of
    # 2. merge: a detection and its mutual nearest detection of the other robot, if close
    d2 = (px[:, :, None] - px[:, None, :]) ** 2 + (py[:, :, None] - py[:, None, :]) ** 2
    d2 = np.where(ps[:, :, None] != ps[:, None, :], d2, np.inf)  # NaN padding: inf below
    d2 = np.nan_to_num(d2, nan=np.inf)
    nn = d2.argmin(axis=2)
    rows = np.arange(n_teams)[:, None]
    cols = np.arange(width)[None, :]
    close = d2[rows, cols, nn] < settings.merge_distance**2
    idx = np.arange(width)[None, :]
    mutual = close & (nn[rows, nn] == idx)
    head = mutual & (nn > idx)  # the pair's first member carries the merged detection
    wp = pw[rows, nn]
    xp, yp = px[rows, nn], py[rows, nn]
    wt = np.where(head, pw + wp, pw)
    with np.errstate(invalid="ignore"):
        mx = np.where(head, (pw * px + wp * xp) / wt, px)
        my = np.where(head, (pw * py + wp * yp) / wt, py)
    wt = np.where(mutual & ~head, 0.0, wt)  # the pair's second member is merged away
    # 3. strongest first (stable: ties keep detection order), at most `cap`
    order = np.argsort(-wt, axis=1, kind="stable")[:, :cap]
    k = order.shape[1]
    out_w[:, :k] = wt[rows, order]
    out_xy[:, :k, 0] = mx[rows, order]
    out_xy[:, :k, 1] = my[rows, order]
    out_xy[out_w <= 0] = np.nan
    return out_xy, out_w


def associate(
    cand_xy: np.ndarray, cand_w: np.ndarray, state: TrackState, settings: FusionSettings
) -> tuple[np.ndarray, np.ndarray]:
    """Rule 4: (T, 2) index of the candidate each slot takes, -1 for none, and the gates."""
    n_teams, cap = cand_w.shape
    valid = cand_w > 0
    gate = settings.track_gate + settings.max_speed * (state.age + 1.0)  # (T, 2)
    choice = np.full((n_teams, 2), -1)
    # phase 1: known slots, every assignment of at most one candidate each: option 0 is
    # "none" (costs the gate), option i + 1 is candidate i; the least total cost wins, ties
    # going to the earliest option
    rows = np.flatnonzero(state.known.any(axis=1) & valid.any(axis=1))
    if len(rows):
        diff = cand_xy[rows, None, :, :] - state.xy[rows, :, None, :]
        d = np.sqrt((diff**2).sum(axis=3))  # (R, 2, C), NaN where unknown or padding
        g = gate[rows]
        ok = valid[rows, None, :] & state.known[rows, :, None] & (d <= g[:, :, None])
        d = np.where(ok, d, np.inf)
        c0 = np.concatenate([g[:, :1], d[:, 0]], axis=1)  # (R, C + 1)
        c1 = np.concatenate([g[:, 1:], d[:, 1]], axis=1)
        total = c0[:, :, None] + c1[:, None, :]
        total[:, _SAME[cap]] = np.inf
        flat = total.reshape(len(rows), -1).argmin(axis=1)
        choice[rows] = np.stack([flat // (cap + 1), flat % (cap + 1)], axis=1) - 1
    # phase 2: unknown slots take the strongest remaining candidate clear of the known ones
    rows = np.flatnonzero(~state.known.all(axis=1) & valid.any(axis=1))
    if len(rows):
        ch = choice[rows]
        sub = np.arange(len(rows))
        xy = cand_xy[rows]
        taken = np.zeros((len(rows), cap), bool)
        anchor = np.where(state.known[rows, :, None], state.xy[rows], np.nan)  # (R, 2, 2)
        for k in range(2):
            has = ch[:, k] >= 0
            taken[sub[has], ch[has, k]] = True
            anchor[sub[has], k] = xy[sub[has], ch[has, k]]
        for k in range(2):
            d = np.sqrt(((xy[:, None, :, :] - anchor[:, :, None, :]) ** 2).sum(axis=3))
            clear = np.where(np.isnan(d), True, d > settings.new_track_separation).all(axis=1)
            eligible = valid[rows] & ~taken & clear
            want = ~state.known[rows, k] & eligible.any(axis=1)
            pick = np.argmax(eligible, axis=1)  # candidates are strongest first
            ch[want, k] = pick[want]
            taken[sub[want], pick[want]] = True
            anchor[sub[want], k] = xy[sub[want], pick[want]]
        choice[rows] = ch
    return choice, gate


def _same_option(cap: int) -> np.ndarray:
    same = np.eye(cap + 1, dtype=bool)
    same[0, 0] = False  # both slots may take nothing
    return same


class _SameOptions(dict):
    def __missing__(self, cap: int) -> np.ndarray:
        self[cap] = _same_option(cap)
        return self[cap]


#: [cap][i, j]: both slots would take the same candidate (options i, j), so not allowed
_SAME = _SameOptions()


def fuse(
    arena: Arena,
    det: Detections,
    scan_team: np.ndarray,
    own_cells: np.ndarray,
    state: TrackState,
    settings: FusionSettings | None = None,
) -> tuple[TeamEstimate, TrackState]:
    """One step of fusion and tracking for T teams (docs/perception.md#fusion-and-tracking).

    det: the batch's detections (`Detector.sense`); scan_team: (S,) the team row of each
    scan; own_cells: (T, 2) cell ids of each team's robots; state: the teams' `TrackState`
    from the previous step (`TrackState.new(T)` at the start). Returns this step's estimate
    and the new state (the given state is not modified).
    """
    settings = FusionSettings() if settings is None else settings
    own_xy = arena.cells[np.asarray(own_cells)].astype(np.float64) + 0.5
    cand_xy, cand_w = team_candidates(det, np.asarray(scan_team), own_xy, settings)
    choice, _ = associate(cand_xy, cand_w, state, settings)
    seen = choice >= 0
    rows = np.arange(len(own_xy))[:, None]
    new_xy = np.where(seen[:, :, None], cand_xy[rows, np.maximum(choice, 0)], state.xy)
    known = state.known | seen
    age = np.where(seen, 0, np.where(known, state.age + 1, 0))
    cells = np.full(known.shape, -1, dtype=np.int64)
    cells[known] = nearest_free_cell(arena, new_xy[known])
    est = TeamEstimate(new_xy, cells, known, seen, cand_xy)
    return est, TrackState(new_xy, known, age)


def nearest_free_cell(arena: Arena, xy: np.ndarray) -> np.ndarray:
    """Cell ids of the free cells whose centres are nearest to points (..., 2).

    A free cell's centre is nearest to every point of its own square, so a point in a free
    square takes that cell; points in walls or outside the layout search all free cells.
    """
    xy = np.asarray(xy, dtype=np.float64)
    flat = xy.reshape(-1, 2)
    h, w = arena.spec.walls.shape
    x, y = np.floor(flat[:, 0]).astype(np.int64), np.floor(flat[:, 1]).astype(np.int64)
    inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
    out = np.full(len(flat), -1, dtype=np.int64)
    out[inside] = arena.cell_id[y[inside], x[inside]]
    miss = out < 0
    if miss.any():
        centres = arena.cells + 0.5
        d = ((flat[miss, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
        out[miss] = d.argmin(axis=1)
    return out.reshape(xy.shape[:-1])


class MatchSensing:
    """Lidar sensing for B matches in lockstep: the engine's per-step entry point.

    Robots are in the engine's order (blue1, blue2, red1, red2). Every step the engine passes
    the true cells (B, 4) and the step index; the batch makes 4B scans (scan 4b + i is robot i
    of match b) and fuses both teams (team row 2b is blue, 2b + 1 red of match b).
    `match_keys` (B,) uint64 come from `lidar.match_noise_key(seed)`, one per match, so a
    match senses the same in any batch.
    """

    def __init__(
        self,
        detector: Detector,
        match_keys: np.ndarray,
        settings: FusionSettings | None = None,
    ) -> None:
        self.detector = detector
        self.arena = detector.tables.arena
        self.settings = FusionSettings() if settings is None else settings
        self.match_keys = np.asarray(match_keys, dtype=np.uint64)
        self.state = TrackState.new(2 * len(self.match_keys))
        self._cells = np.full((2 * len(self.match_keys), 2), -1, dtype=np.int64)
        robots = np.arange(4)
        # the other three robots of each robot's match, as indices into a row of cells
        self._others = np.array([[j for j in robots if j != i] for i in robots])

    def restart(self, rows: np.ndarray) -> None:
        """Matches `rows` begin again: both their teams forget the enemies."""
        rows = np.asarray(rows)
        teams = np.concatenate([2 * rows, 2 * rows + 1])
        self.state.reset(teams)
        self._cells[teams] = -1

    def step(
        self, cells: np.ndarray, step: int | np.ndarray, active: np.ndarray | None = None
    ) -> tuple[TeamEstimate, TeamEstimate, Detections]:
        """Sense and fuse one step: (blue's estimate, red's estimate, the raw detections).

        cells: (B, 4) true cell ids; step: the step index, or (B,) each match's (it picks the
        noise); active: (B,)
        bool, the matches still played (default all): only they scan, the others' estimates
        and state stay as they were. The detections' `scan` indexes the active matches'
        scans (4 per match, in order).
        """
        cells = np.asarray(cells, dtype=np.int64)
        n = len(cells)
        rows = np.arange(n) if active is None else np.flatnonzero(active)
        b = len(rows)
        sub = cells[rows]
        observer = sub.reshape(-1)
        others = sub[:, self._others].reshape(4 * b, 3)
        # a match's own step (an array, one per match) keeps its noise the same in any batch
        steps = np.asarray(step)
        keys = scan_keys(self.match_keys[rows], steps[rows] if steps.ndim else steps)
        det = self.detector.sense(observer, others, keys)
        teams = np.stack([2 * rows, 2 * rows + 1], axis=1).reshape(-1)
        old = TrackState(self.state.xy[teams], self.state.known[teams], self.state.age[teams])
        est, new = fuse(
            self.arena, det, np.arange(4 * b) // 2, sub.reshape(2 * b, 2), old, self.settings
        )
        self.state.xy[teams], self.state.known[teams], self.state.age[teams] = (
            new.xy,
            new.known,
            new.age,
        )
        st = self.state
        cand = np.full((2 * n, est.candidates.shape[1], 2), np.nan)
        cand[teams] = est.candidates
        seen = np.zeros((2 * n, 2), dtype=bool)
        seen[teams] = est.seen
        self._cells[teams] = est.cells
        cells_out = self._cells.copy()

        def team_rows(team: int) -> TeamEstimate:
            r = slice(team, None, 2)
            return TeamEstimate(st.xy[r].copy(), cells_out[r], st.known[r].copy(), seen[r], cand[r])

        return team_rows(0), team_rows(1), det
