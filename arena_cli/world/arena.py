"""The one arena representation that the engine, policies, plots and tests read.

Free cells are numbered 0..N-1 in row-major order. Every rule of docs/rules.md "Sight and
attack" becomes an N x N table computed once per map, so that a match step does table
look-ups, never geometry. Every table is an array over immutable bytes, and the arena
refuses attribute writes. Each policy is handed its own `view()`: a plugin that forces an
attribute onto its arena anyway (`object.__setattr__`) changes only what it reads itself,
never the engine's tables or its opponent's.
"""

from __future__ import annotations

from collections import deque
from functools import cached_property
from typing import Any

import numpy as np

from arena_cli.base.actions import ACTION_DELTAS
from arena_cli.base.readonly import read_only
from arena_cli.world.lidar_options import Overrides
from arena_cli.world.mapfile import MapSpec

CAMERA_FOV_DEG = 90.0  # observability `camera`: the field of view, centred on the heading


class _shared(cached_property):  # used as a decorator, like cached_property
    """A table built once per arena on first use: a view builds it on the arena it was made
    from (so views share the work), then keeps it for itself."""

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        if instance is None:
            return self
        origin = instance.__dict__.get("_origin")
        if origin is None:
            return super().__get__(instance, owner)
        value = getattr(origin, self.attrname)
        instance.__dict__[self.attrname] = value
        return value


class Arena:
    """A map's tables. Attributes are read-only arrays; the lazily built ones too."""

    spec: MapSpec
    cell_id: np.ndarray  # (H, W) int, -1 on walls
    cells: np.ndarray  # (N, 2) int (x, y) of each free cell
    move: np.ndarray  # (N, 5) the cell each action leads to
    dist: np.ndarray  # (N, N) Euclidean distance between centres
    sight: np.ndarray  # (N, N) line of sight
    attack: np.ndarray  # (N, N) sight and dist <= attack_range
    vision: np.ndarray  # (N, N) sight and dist <= vision_range

    def __init__(self, spec: MapSpec) -> None:
        set_ = object.__setattr__
        set_(self, "spec", spec)
        walls = spec.walls
        h, w = walls.shape
        cell_id = np.full((h, w), -1, dtype=np.int64)
        ys, xs = np.nonzero(~walls)
        cell_id[ys, xs] = np.arange(len(xs))
        cells = np.stack([xs, ys], axis=1).astype(np.int64)
        set_(self, "cell_id", read_only(cell_id))
        set_(self, "cells", read_only(cells))
        set_(self, "move", read_only(self._move_table()))
        diff = cells[:, None, :] - cells[None, :, :]
        dist = np.sqrt((diff**2).sum(axis=2).astype(np.float64))
        del diff
        reach = max(spec.attack_range, spec.vision_range)
        sight = line_of_sight_table(walls, cells, dist <= reach)
        set_(self, "dist", read_only(dist))
        set_(self, "sight", read_only(sight))
        set_(self, "attack", read_only(sight & (dist <= spec.attack_range)))
        set_(self, "vision", read_only(sight & (dist <= spec.vision_range)))

    def view(self) -> Arena:
        """A new arena object over the same immutable tables, for one policy to hold."""
        copy = object.__new__(Arena)
        copy.__dict__.update(
            {k: v for k, v in self.__dict__.items() if k != "_origin"},
            _origin=self.__dict__.get("_origin", self),
        )
        return copy

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"the arena is read-only: cannot set {name}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"the arena is read-only: cannot delete {name}")

    @property
    def width(self) -> int:
        return self.spec.width

    @property
    def height(self) -> int:
        return self.spec.height

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    def ids(self, xy: np.ndarray) -> np.ndarray:
        """Cell ids of (..., 2) integer (x, y) positions (all must be free cells)."""
        xy = np.asarray(xy)
        return self.cell_id[xy[..., 1], xy[..., 0]]

    def _move_table(self) -> np.ndarray:
        h, w = self.spec.walls.shape
        target = self.cells[:, None, :] + ACTION_DELTAS[None, :, :]
        tx, ty = target[..., 0], target[..., 1]
        inside = (tx >= 0) & (tx < w) & (ty >= 0) & (ty < h)
        ids = np.where(inside, self.cell_id[np.clip(ty, 0, h - 1), np.clip(tx, 0, w - 1)], -1)
        own = np.arange(len(self.cells))[:, None]
        return np.where(ids >= 0, ids, own)  # into a wall or off the map: stay

    @_shared
    def path(self) -> np.ndarray:
        """(N, N) shortest 4-connected path lengths in steps (walls count); UNREACHABLE between
        cells that no path joins (a map that loads has none)."""
        if self._search_in_numpy:
            return read_only(steps_to_sets(self.move, np.eye(self.n_cells, dtype=bool)))
        from scipy.sparse.csgraph import shortest_path

        steps = shortest_path(_grid_graph(self.move), unweighted=True, directed=False)
        steps[~np.isfinite(steps)] = UNREACHABLE
        return read_only(steps.astype(np.int32))

    @_shared
    def _search_in_numpy(self) -> bool:
        """Whether `path` and `goal_path` are searched in numpy (see _NUMPY_CELLS)."""
        return self.n_cells <= _NUMPY_CELLS or _diameter_estimate(self.move) <= _NUMPY_STEPS

    @_shared
    def attack_in_one(self) -> np.ndarray:
        """(N, N): some move of each robot (one step, or staying) leads to an attack."""
        # In two passes of whole-row gathers (attack is symmetric): reach[e, x] = some move of
        # e attacks x, then out[c, e] = reach.T[move[c, a], e] for some a. Gathering columns,
        # 25 times, took 54 s on a 90 x 90 map; this takes 2 s.
        n, moves = self.n_cells, self.move.shape[1]
        reach = np.zeros((n, n), dtype=bool)
        for b in range(moves):
            reach |= self.attack[self.move[:, b]]
        reach = np.ascontiguousarray(reach.T)
        out = np.zeros((n, n), dtype=bool)
        for a in range(moves):
            out |= reach[self.move[:, a]]
        return read_only(out)

    @_shared
    def goal_path(self) -> np.ndarray:
        """(N, N): [s, c] = steps from c to the nearest cell other than s that attacks s."""
        goals = self.attack.copy()
        np.fill_diagonal(goals, False)
        if self._search_in_numpy:
            # attack is symmetric, so column s of goals is the goal set of s: the search gives
            # [c, s], and the table is its transpose
            return read_only(np.ascontiguousarray(steps_to_sets(self.move, goals).T))
        from scipy.sparse.csgraph import dijkstra

        path = self.path  # symmetric: row g, read in order, is the steps from g to every cell
        graph = _grid_graph(self.move)
        out = np.empty((self.n_cells, self.n_cells), dtype=np.int32)
        for s in range(self.n_cells):
            g = np.flatnonzero(goals[s])
            if len(g) > _GOAL_ROWS:  # a wide goal set: one search from all of it is cheaper
                steps = dijkstra(graph, directed=False, indices=g, min_only=True)
                out[s] = np.where(np.isfinite(steps), steps, UNREACHABLE)
            else:
                out[s] = path[g].min(axis=0) if len(g) else UNREACHABLE
        return read_only(out)

    @_shared
    def camera_cone(self) -> np.ndarray:
        """(4, N, N): [h, c, e] = from c, heading h (up, down, left, right), e is in sight
        within vision range and within CAMERA_FOV_DEG / 2 of the heading."""
        half = np.cos(np.radians(CAMERA_FOV_DEG / 2)) - 1e-9  # the cone's edges count as in
        c = self.cells.astype(np.float64)
        dx = c[None, :, 0] - c[:, None, 0]
        dy = c[None, :, 1] - c[:, None, 1]
        out = np.empty((4, self.n_cells, self.n_cells), dtype=bool)
        for h, (ux, uy) in enumerate(((0, -1), (0, 1), (-1, 0), (1, 0))):  # y grows down
            out[h] = self.vision & ((dx * ux + dy * uy) >= half * self.dist)
        return read_only(out)

    @_shared
    def neighbours(self) -> tuple[tuple[int, ...], ...]:
        """Each cell's free 4-neighbours, as Python ints: for searches that walk cell by cell."""
        # in action order (up, down, left, right), so searches break ties as the fast path does
        return tuple(
            tuple(dict.fromkeys(c for c in row[1:] if c != cell))
            for cell, row in enumerate(self.move.tolist())
        )

    @_shared
    def unit_cells(self) -> np.ndarray:
        """(N, 2) float32: each cell's (x / (W - 1), y / (H - 1)), for learned policies."""
        scale = np.array([max(self.width - 1, 1), max(self.height - 1, 1)], dtype=np.float64)
        return read_only((self.cells / scale).astype(np.float32))

    @_shared
    def centre_cell(self) -> int:
        """The free cell nearest the map's centre (ties: the first in row-major order)."""
        centre = np.array([self.width / 2, self.height / 2])
        return int(np.argmin(((self.cells + 0.5 - centre) ** 2).sum(axis=1)))


UNREACHABLE = np.iinfo(np.int32).max  # path and goal_path where no path leads

# path and goal_path come from a breadth-first search over all sources at once in numpy
# (steps_to_sets) on maps of up to _NUMPY_CELLS free cells, or of a diameter of up to
# _NUMPY_STEPS steps; from scipy's C search, one source at a time, on the others. The numpy
# search costs about diameter x N^2 / 8 byte operations, scipy's about N^2 each whatever the
# diameter: on maps of 1,000 to 8,192 cells they meet near 350 steps (an open 128 x 64 map,
# 190 steps: 3.4 s against 6.0 s; a 512 x 16 strip, 526 steps: 8.0 s against 4.6 s). A small
# map needs no scipy at all, whose import alone takes a quarter of a second: on one of 1,000
# cells even a single winding corridor (diameter N - 1) takes 85 ms in numpy.
_NUMPY_CELLS = 1000
_NUMPY_STEPS = 300

# In scipy's goal_path, goal sets up to this size take the nearest of their rows of `path`
# (|g| x N reads, fast in numpy); larger ones one multi-source search (N + E, whatever |g|).
# Both meet near 300 cells.
_GOAL_ROWS = 256


def steps_to_sets(move: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(N, S) int32: [c, s] = the fewest moves from cell c to a cell where column s of the
    (N, S) bool `start` is True; UNREACHABLE where none can be reached."""
    # Breadth-first, all columns at once, packed 8 to a byte: the cells one step from the
    # frontier are those with a move onto it, so each level is 4 whole-row gathers and ORs of
    # N x S / 8 bytes. Each cell's distance is kept in bit planes (plane b holds bit b of the
    # levels at which cells were reached), unpacked once at the end.
    n, s = start.shape
    frontier = np.ascontiguousarray(np.packbits(start, axis=1))
    unseen = ~frontier
    moves = [np.ascontiguousarray(move[:, a]) for a in range(1, move.shape[1])]  # not staying
    nxt, tmp = np.empty_like(frontier), np.empty_like(frontier)
    planes: list[np.ndarray] = []
    level = 0
    while True:
        level += 1
        # mode="clip" (the ids are all valid): take writes straight into nxt and tmp, unbuffered
        np.take(frontier, moves[0], axis=0, out=nxt, mode="clip")
        for m in moves[1:]:
            np.take(frontier, m, axis=0, out=tmp, mode="clip")
            nxt |= tmp
        nxt &= unseen
        if not nxt.any():
            break
        unseen ^= nxt
        for b in range(level.bit_length()):
            if b == len(planes):
                planes.append(np.zeros_like(frontier))
            if level >> b & 1:
                planes[b] |= nxt
        frontier, nxt = nxt, frontier
    out = np.zeros((n, s), dtype=np.int32)
    bits = np.empty((n, s), dtype=np.int32)
    for b, plane in enumerate(planes):
        np.left_shift(np.unpackbits(plane, axis=1, count=s), np.int32(b), out=bits)
        out |= bits
    np.copyto(out, UNREACHABLE, where=np.unpackbits(unseen, axis=1, count=s).view(bool))
    return out


def _diameter_estimate(move: np.ndarray) -> int:
    """The longest of the shortest paths, in moves, from below, at least half of it (exact on
    most grids): the eccentricity of the cell farthest from cell 0 (a double sweep)."""
    neighbours = move[:, 1:].tolist()

    def farthest(source: int) -> tuple[int, int]:
        steps = [-1] * len(neighbours)
        steps[source] = 0
        queue = deque([source])
        cell = source
        while queue:
            cell = queue.popleft()
            for m in neighbours[cell]:
                if steps[m] < 0:
                    steps[m] = steps[cell] + 1
                    queue.append(m)
        return cell, steps[cell]  # the last cell reached is a farthest one

    return farthest(farthest(0)[0])[1]


def _grid_graph(move: np.ndarray) -> Any:
    """The free cells' 4-connected moves as a sparse graph (scipy.sparse.csr_matrix)."""
    from scipy.sparse import csr_matrix

    n = len(move)
    src = np.repeat(np.arange(n), 4)
    dst = move[:, 1:].reshape(-1)
    keep = src != dst
    return csr_matrix((np.ones(keep.sum()), (src[keep], dst[keep])), shape=(n, n))


_CACHE: dict[tuple[str, Overrides], Arena] = {}


def build_arena(spec: MapSpec) -> Arena:
    """The arena of a map, built once per process and map content (and lidar settings)."""
    key = (spec.sha256, spec.lidar)
    if key not in _CACHE:
        _CACHE[key] = Arena(spec)
    return _CACHE[key]


def cached_arena(sha256: str, lidar: Overrides = ()) -> Arena | None:
    """The arena already built in this process for the map with this content hash and these
    `--lidar` settings, if any."""
    return _CACHE.get((sha256, lidar))


def line_of_sight_table(walls: np.ndarray, cells: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Exact line of sight between free cells, for the pairs where `wanted` is True.

    Coordinates are doubled, so centres are odd integers and cell edges even. Each segment is
    walked one strip (column or row, whichever it crosses fewer of) at a time: within a strip
    it covers a closed interval, found in exact integer arithmetic, and a per-strip prefix
    count of walls says whether any wall square meets it. Closed squares mean that touching a
    wall's edge or corner blocks (docs/rules.md section 2).
    """
    n = len(cells)
    sight = np.zeros((n, n), dtype=bool)
    np.fill_diagonal(sight, True)
    iu, ju = np.triu_indices(n, k=1)
    keep = wanted[iu, ju]
    iu, ju = iu[keep], ju[keep]
    cx, cy = 2 * cells[:, 0] + 1, 2 * cells[:, 1] + 1
    blocked = np.zeros(len(iu), dtype=bool)
    if walls.any():
        by_columns = np.abs(cx[iu] - cx[ju]) <= np.abs(cy[iu] - cy[ju])
        for mask, grid, (u, v) in ((by_columns, walls, (cx, cy)), (~by_columns, walls.T, (cy, cx))):
            i, j = iu[mask], ju[mask]
            blocked[mask] = _blocked_by_strips(grid, u[i], v[i], u[j], v[j])
    sight[iu, ju] = sight[ju, iu] = ~blocked
    return sight


def _blocked_by_strips(walls: np.ndarray, ax, ay, bx, by) -> np.ndarray:
    """For doubled segments (ax, ay)-(bx, by): does one meet a wall square? Walks x strips."""
    h, w = walls.shape
    swap = ax > bx  # orient every segment left to right
    ax, bx = np.where(swap, bx, ax), np.where(swap, ax, bx)
    ay, by = np.where(swap, by, ay), np.where(swap, ay, by)
    prefix = np.zeros((w, h + 1), dtype=np.int64)  # walls in column c, rows < r
    prefix[:, 1:] = np.cumsum(walls.T, axis=1)
    span = (bx - ax) // 2  # strips after the first
    order = np.argsort(-span, kind="stable")  # the pairs still walking are always a prefix
    ax, ay, bx, by, span = ax[order], ay[order], bx[order], by[order], span[order]
    dx, dy = bx - ax, by - ay
    flat = dx == 0
    den = np.where(flat, 1, dx)
    first = (ax - 1) // 2
    hit = np.zeros(len(ax), dtype=bool)
    for k in range(int(span.max()) + 1 if len(span) else 0):
        m = int(np.searchsorted(-span, -k, side="right"))
        c = first[:m] + k
        x1, x2 = np.maximum(2 * c, ax[:m]), np.minimum(2 * c + 2, bx[:m])
        # y * den at the strip's two ends; a segment along the strip spans its own two ends
        y1 = np.where(flat[:m], ay[:m], ay[:m] * den[:m] + (x1 - ax[:m]) * dy[:m])
        y2 = np.where(flat[:m], by[:m], ay[:m] * den[:m] + (x2 - ax[:m]) * dy[:m])
        lo, hi = np.minimum(y1, y2), np.maximum(y1, y2)
        # rows r whose closed square [2r, 2r + 2] meets [lo, hi] / den
        r0 = np.clip(-((-lo) // (2 * den[:m])) - 1, 0, h - 1)
        r1 = np.clip(hi // (2 * den[:m]), 0, h - 1)
        hit[:m] |= prefix[c, r1 + 1] > prefix[c, r0]
    out = np.empty_like(hit)
    out[order] = hit
    return out
