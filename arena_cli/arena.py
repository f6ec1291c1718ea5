"""The one arena representation that the engine, policies, plots and tests read.

Free cells are numbered 0..N-1 in row-major order. Every rule of SPEC section 2 becomes an
N x N table computed once per map, so that a match step does table look-ups, never geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from arena_cli.mapfile import MapSpec

# SPEC section 3: 0 Stop, 1 Up (y-1), 2 Down (y+1), 3 Left (x-1), 4 Right (x+1).
ACTIONS = ("stop", "up", "down", "left", "right")
ACTION_DELTAS = np.array([[0, 0], [0, -1], [0, 1], [-1, 0], [1, 0]], dtype=np.int64)


@dataclass(eq=False)
class Arena:
    spec: MapSpec
    cell_id: np.ndarray = field(init=False)  # (H, W) int, -1 on walls
    cells: np.ndarray = field(init=False)  # (N, 2) int (x, y) of each free cell
    move: np.ndarray = field(init=False)  # (N, 5) the cell each action leads to
    dist: np.ndarray = field(init=False)  # (N, N) Euclidean distance between centres
    sight: np.ndarray = field(init=False)  # (N, N) line of sight (SPEC 2)
    attack: np.ndarray = field(init=False)  # (N, N) sight and dist <= attack_range
    vision: np.ndarray = field(init=False)  # (N, N) sight and dist <= vision_range

    def __post_init__(self) -> None:
        walls = self.spec.walls
        h, w = walls.shape
        self.cell_id = np.full((h, w), -1, dtype=np.int64)
        ys, xs = np.nonzero(~walls)
        self.cell_id[ys, xs] = np.arange(len(xs))
        self.cells = np.stack([xs, ys], axis=1).astype(np.int64)
        self.move = self._move_table()
        diff = self.cells[:, None, :] - self.cells[None, :, :]
        self.dist = np.sqrt((diff**2).sum(axis=2).astype(np.float64))
        reach = max(self.spec.attack_range, self.spec.vision_range)
        self.sight = line_of_sight_table(walls, self.cells, self.dist <= reach)
        self.attack = self.sight & (self.dist <= self.spec.attack_range)
        self.vision = self.sight & (self.dist <= self.spec.vision_range)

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

    @cached_property
    def path(self) -> np.ndarray:
        """(N, N) shortest 4-connected path lengths in steps (walls count)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import shortest_path

        n = self.n_cells
        src = np.repeat(np.arange(n), 4)
        dst = self.move[:, 1:].reshape(-1)
        keep = src != dst
        graph = csr_matrix((np.ones(keep.sum()), (src[keep], dst[keep])), shape=(n, n))
        return shortest_path(graph, unweighted=True, directed=False).astype(np.int32)

    @cached_property
    def goal_path(self) -> np.ndarray:
        """(N, N): [s, c] = steps from c to the nearest cell other than s that attacks s."""
        goals = self.attack.copy()
        np.fill_diagonal(goals, False)
        path = self.path
        big = np.iinfo(np.int32).max
        out = np.empty((self.n_cells, self.n_cells), dtype=np.int32)
        for s in range(self.n_cells):
            g = np.flatnonzero(goals[s])
            out[s] = path[:, g].min(axis=1) if len(g) else big
        return out

    @cached_property
    def neighbours(self) -> list[tuple[int, ...]]:
        """Each cell's free 4-neighbours, as Python ints: for searches that walk cell by cell."""
        # in action order (up, down, left, right), so searches break ties as the fast path does
        return [
            tuple(dict.fromkeys(c for c in row[1:] if c != cell))
            for cell, row in enumerate(self.move.tolist())
        ]

    @cached_property
    def unit_cells(self) -> np.ndarray:
        """(N, 2) float32: each cell's (x / (W - 1), y / (H - 1)), for learned policies."""
        scale = np.array([max(self.width - 1, 1), max(self.height - 1, 1)], dtype=np.float64)
        return (self.cells / scale).astype(np.float32)


_CACHE: dict[str, Arena] = {}


def build_arena(spec: MapSpec) -> Arena:
    """The arena of a map, built once per process and map content."""
    key = spec.sha256
    if key not in _CACHE:
        _CACHE[key] = Arena(spec)
    return _CACHE[key]


def line_of_sight_table(walls: np.ndarray, cells: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Exact line of sight between free cells, for the pairs where `wanted` is True.

    Coordinates are doubled, so centres are odd integers and cell edges even. Each segment is
    walked one strip (column or row, whichever it crosses fewer of) at a time: within a strip
    it covers a closed interval, found in exact integer arithmetic, and a per-strip prefix
    count of walls says whether any wall square meets it. Closed squares mean that touching a
    wall's edge or corner blocks, as SPEC section 2 requires.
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
