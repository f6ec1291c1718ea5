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

    def is_free(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height and self.cell_id[y, x] >= 0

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

    Coordinates are doubled so centres are odd integers and wall squares have even corners; a
    closed segment and a closed square then meet unless a separating axis (x, y or the segment's
    normal) splits them strictly, which integer arithmetic decides exactly: touching a wall's
    edge or corner blocks, as SPEC section 2 requires.
    """
    n = len(cells)
    sight = np.zeros((n, n), dtype=bool)
    np.fill_diagonal(sight, True)
    wy, wx = np.nonzero(walls)
    iu, ju = np.triu_indices(n, k=1)
    keep = wanted[iu, ju]
    iu, ju = iu[keep], ju[keep]
    if len(wx) == 0:
        sight[iu, ju] = sight[ju, iu] = True
        return sight
    cx, cy = 2 * cells[:, 0] + 1, 2 * cells[:, 1] + 1
    ax, ay, bx, by = cx[iu], cy[iu], cx[ju], cy[ju]
    x0, y0 = 2 * wx, 2 * wy
    blocked = np.zeros(len(iu), dtype=bool)
    chunk = max(1, 4_000_000 // len(wx))
    for start in range(0, len(iu), chunk):
        s = slice(start, start + chunk)
        # Only wall squares that overlap the segment's bounding box can block it.
        near = (
            (np.maximum(ax[s], bx[s])[:, None] >= x0)
            & (np.minimum(ax[s], bx[s])[:, None] <= x0 + 2)
            & (np.maximum(ay[s], by[s])[:, None] >= y0)
            & (np.minimum(ay[s], by[s])[:, None] <= y0 + 2)
        )
        p, k = np.nonzero(near)
        p += start
        nx, ny = ay[p] - by[p], bx[p] - ax[p]  # the segment's normal
        dx0, dy0 = x0[k] - ax[p], y0[k] - ay[p]
        corners = np.stack(
            [
                nx * dx0 + ny * dy0,
                nx * (dx0 + 2) + ny * dy0,
                nx * dx0 + ny * (dy0 + 2),
                nx * (dx0 + 2) + ny * (dy0 + 2),
            ]
        )
        hit = (corners.min(axis=0) <= 0) & (corners.max(axis=0) >= 0)
        blocked[p[hit]] = True
    sight[iu, ju] = sight[ju, iu] = ~blocked
    return sight
