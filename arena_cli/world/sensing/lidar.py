"""Simulated 360-degree lidar (RPLIDAR A3) for robots standing on the arena's grid: beams, noise
and the per-map tables that spare ray-casting at run time.

Design: docs/perception.md#the-lidar
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from arena_cli.base.seeds import SeedChild, child_sequence
from arena_cli.world.arena import Arena
from arena_cli.world.lidar_options import A3_MIN_RANGE_M, DEFAULT_BEAMS, TUNABLES

# --- RPLIDAR A3 (Slamtec RPLIDAR A3M1 datasheet rev 1.0, enhanced mode) ---------------------
#: 16 000 samples/s at the typical 10 Hz scan rate: 1600 samples a turn, 0.225 degrees apart.
A3_SAMPLES_PER_TURN = 1600
# A3_MIN_RANGE_M, the datasheet's minimum operating range, lives with the user's settings
# (arena_cli.world.lidar_options), which check a range against it.
#: Operating range 25 m on white, 10 m on black objects: beyond the arena's 32-cell (8 m)
#: vision range, which the paper uses as the lidar's range, so the map's vision range binds.
A3_MAX_RANGE_M = 25.0
#: Range accuracy as the Slamtec A2/A3 datasheets tabulate it: 1 % of the range up to 3 m,
#: 2 % from 3 to 5 m, 2.5 % from 5 to 25 m (quoted from the datasheet's table; not re-checked
#: against the PDF here). Pairs (upper end of the band in metres, fraction).
A3_ACCURACY = ((3.0, 0.01), (5.0, 0.02), (float("inf"), 0.025))
#: The datasheet gives accuracy as a bound, not a standard deviation; reading it as a 2-sigma
#: (about 95 %) bound gives sigma = half of it. Raise to 1.0 for the pessimistic reading.
A3_SIGMA_PER_ACCURACY = 0.5

# --- RoboMaster AI robot (DJI RoboMaster AI Challenge 2019/2020 rules: 600 x 450 x 460 mm) -
#: Half the chassis width: the largest disc inside the footprint, which is what a lidar sees
#: of a robot side-on. 0.225 m is under the 0.25 m cell pitch, so a robot's disc never covers
#: a neighbouring cell's centre, where another robot's lidar sits (the grid packs robots
#: closer than real ones could stand; the half-diagonal, 0.375 m, would put one lidar inside
#: its neighbour's disc).
ROBOT_HALF_WIDTH_M = 0.225

#: No return at all (the A3 reports a failed sample as range 0; here a dropout). The
#: datasheet gives no rate; 2 % of beams is an assumption (dark or glossy armour, grazing
#: beams).
DEFAULT_DROPOUT = 0.02

# DEFAULT_BEAMS (800: the datasheet's 1600 samples a turn, halved) lives with the user's
# settings too (arena_cli.world.lidar_options), which estimate the tables' memory from it.

#: Size of the pooled noise (normals and dropouts) that keyed scans take windows of.
POOL_SIZE = 1 << 20
#: The pool's fixed seed: the pool is part of the simulator, the same in every process.
POOL_SEED = 20_190_527


@dataclass(frozen=True)
class LidarSettings:
    """A lidar in cell units. `LidarSettings.for_map(spec)` converts the defaults' metres.

    Attributes:
        beams: beams a turn, evenly spaced over 360 degrees.
        max_range: no return beyond this (cells); `for_map` uses the map's vision range.
        min_range: no return below this (cells).
        robot_radius: radius of the disc a robot presents to the lidar (cells).
        noise_bands: ((upper end of the band in cells, accuracy as a fraction of range), ...),
            bands in increasing order, the last one open-ended.
        noise_scale: sigma = noise_scale * fraction * range.
        dropout: probability that a beam returns nothing.
    """

    beams: int = DEFAULT_BEAMS
    max_range: float = 32.0
    min_range: float = A3_MIN_RANGE_M / 0.25
    robot_radius: float = ROBOT_HALF_WIDTH_M / 0.25
    noise_bands: tuple[tuple[float, float], ...] = tuple(
        (limit / 0.25, frac) for limit, frac in A3_ACCURACY
    )
    noise_scale: float = A3_SIGMA_PER_ACCURACY
    dropout: float = DEFAULT_DROPOUT

    @classmethod
    def for_map(cls, spec, **overrides) -> LidarSettings:
        """The A3 defaults for a map (metres over `spec.cell_size_m`, range = vision range),
        then the map's own `lidar` settings (`spec.lidar`: its file's, with `--lidar` laid
        over them), then `overrides` (LidarSettings fields)."""
        cell = float(spec.cell_size_m)
        base = cls(
            max_range=float(spec.vision_range),
            min_range=A3_MIN_RANGE_M / cell,
            robot_radius=ROBOT_HALF_WIDTH_M / cell,
            noise_bands=tuple((limit / cell, frac) for limit, frac in A3_ACCURACY),
        )
        chosen = {TUNABLES[name].field: value for name, value in getattr(spec, "lidar", ())}
        return replace(base, **{**chosen, **overrides})

    @property
    def beam_step(self) -> float:
        """Angle between neighbouring beams (radians)."""
        return 2.0 * np.pi / self.beams

    def angles(self) -> np.ndarray:
        """(K,) float64 beam angles."""
        return (np.arange(self.beams) + 0.5) * self.beam_step

    def sigma(self, r: np.ndarray) -> np.ndarray:
        """Noise sigma at true ranges `r` (float32 in, float32 out; `inf` for `inf`)."""
        r = np.asarray(r, dtype=np.float32)
        limits, coefs = self._bands
        c = np.full(r.shape, coefs[-1], dtype=np.float32)
        for limit, coef in zip(limits[::-1], coefs[-2::-1], strict=True):
            c = np.where(r <= limit, coef, c)  # narrowest band last: it wins
        with np.errstate(invalid="ignore"):  # a zero coefficient times inf (no noise, no wall)
            return c * r

    @cached_property
    def _bands(self) -> tuple[np.ndarray, np.ndarray]:
        """Band upper limits and sigma coefficients, float32 (r <= limit is in the band)."""
        limits = np.array([lim for lim, _ in self.noise_bands[:-1]], dtype=np.float32)
        coefs = np.array([self.noise_scale * f for _, f in self.noise_bands], dtype=np.float32)
        return limits, coefs


@dataclass(frozen=True)
class ScanNoise:
    """The randomness of S scans: standard normals and dropout flags, both (S, K)."""

    normal: np.ndarray  # (S, K) float32
    dropout: np.ndarray  # (S, K) bool: beam returns nothing

    @classmethod
    def draw(cls, rngs: Sequence[np.random.Generator], settings: LidarSettings) -> ScanNoise:
        """One Generator per scan (a Python loop over scans: for tests and figures)."""
        k = settings.beams
        normal = np.empty((len(rngs), k), dtype=np.float32)
        drop = np.empty((len(rngs), k), dtype=bool)
        for i, rng in enumerate(rngs):
            normal[i] = rng.standard_normal(k, dtype=np.float32)
            drop[i] = rng.random(k) < settings.dropout
        return cls(normal, drop)

    @classmethod
    def none(cls, scans: int, settings: LidarSettings) -> ScanNoise:
        """Noise-free, dropout-free scans (exact ranges)."""
        k = settings.beams
        return cls(np.zeros((scans, k), np.float32), np.zeros((scans, k), bool))


@dataclass(eq=False)
class LidarTables:
    """Everything a lidar computes once per map and settings. Build with `lidar_tables`."""

    arena: Arena
    settings: LidarSettings
    angles: np.ndarray  # (K,) float64
    cos: np.ndarray  # (K,) float64
    sin: np.ndarray  # (K,) float64
    centres: np.ndarray  # (N, 2) float64 cell centres
    static: np.ndarray  # (N, K) float32 true wall range, inf if none within max_range
    sigma_static: np.ndarray  # (N, K) float32 noise sigma at the wall range
    # disc windows, indexed by offset id (dy + H - 1) * (2W - 1) + (dx + W - 1)
    win_start: np.ndarray  # (O,) int64 first beam of the run that hits the disc
    win_len: np.ndarray  # (O,) int64 beams in the run (0: out of range)
    win_ptr: np.ndarray  # (O,) int64 where the run's ranges start in win_vals
    win_vals: np.ndarray  # (sum len,) float32 ranges of the run's beams
    _visible: np.ndarray | None = field(default=None, repr=False)
    _pool: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def beams(self) -> int:
        return self.settings.beams

    def offset_ids(self, observer: np.ndarray, other: np.ndarray) -> np.ndarray:
        """Offset ids of robots at cells `other` seen from cells `observer` (same shapes)."""
        d = self.arena.cells[other] - self.arena.cells[observer]
        w, h = self.arena.width, self.arena.height
        return (d[..., 1] + h - 1) * (2 * w - 1) + (d[..., 0] + w - 1)

    def disc_runs(
        self, scans: np.ndarray, observer: np.ndarray, other: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Flat beam indices ``scan * K + beam`` and ranges of every beam that hits a disc.

        `scans`, `observer`, `other`: (Q,) scan index, observer cell and the other robot's
        cell of Q (scan, robot) pairs. Within one pair the beams are distinct.
        """
        k = self.beams
        oid = self.offset_ids(observer, other)
        lens = self.win_len[oid]
        total = int(lens.sum())
        pair = np.repeat(np.arange(len(oid)), lens)
        first = np.cumsum(lens) - lens
        j = np.arange(total) - first[pair]
        beam = (self.win_start[oid][pair] + j) % k
        vals = self.win_vals[self.win_ptr[oid][pair] + j]
        return scans[pair] * k + beam, vals

    def disc_visible(self) -> np.ndarray:
        """(N, N) bool: [c, d] is True when a robot at d is in front of a wall on some beam
        from c, so it can change a scan from c. Made on first use (about 0.2 s on icra2019).
        """
        if self._visible is None:
            n = self.arena.n_cells
            vis = np.zeros((n, n), dtype=bool)
            cells = np.arange(n)
            for lo in range(0, n, 32):  # blocks of observers keep the expansion small
                obs = np.repeat(cells[lo : lo + 32], n)
                other = np.tile(cells, len(obs) // n)
                keep = obs != other
                obs, other = obs[keep], other[keep]
                pair = np.arange(len(obs))
                idx, vals = self.disc_runs(pair, obs, other)
                k = self.beams
                p, beam = idx // k, idx % k
                front = vals < self.static[obs[p], beam]
                seen = np.zeros(len(obs), dtype=bool)
                seen[p[front]] = True
                vis[obs, other] = seen
            self._visible = vis
        return self._visible

    # --- noise ---------------------------------------------------------------------------
    def pool(self) -> tuple[np.ndarray, np.ndarray]:
        """(normal, dropout) pools, each POOL_SIZE + K long, made on first use."""
        if self._pool is None:
            rng = np.random.default_rng(POOL_SEED)
            n = POOL_SIZE + self.beams
            normal = rng.standard_normal(n, dtype=np.float32)
            drop = rng.random(n, dtype=np.float32) < np.float32(self.settings.dropout)
            self._pool = (normal, drop)
        return self._pool

    def pool_offsets(self, keys: np.ndarray) -> np.ndarray:
        """(S,) int64 offsets into the pool for (S,) uint64 scan keys."""
        return (_splitmix64(np.asarray(keys, dtype=np.uint64)) % np.uint64(POOL_SIZE)).astype(
            np.int64
        )

    def noise_from_keys(self, keys: np.ndarray) -> ScanNoise:
        """Dense noise of keyed scans: each scan reads K consecutive pool entries.

        Two scans share entries only if their windows overlap, with probability about
        2K / POOL_SIZE (0.15 % at 800 beams) for a pair; even then the shared values fall on
        different beams. That is the price of drawing no random numbers at run time.
        """
        normal, drop = self.pool()
        off = self.pool_offsets(keys)
        k = self.beams
        return ScanNoise(sliding_window_view(normal, k)[off], sliding_window_view(drop, k)[off])


def lidar_tables(arena: Arena, settings: LidarSettings | None = None) -> LidarTables:
    """The tables of a map and settings, built once per process (about a second on icra2019)."""
    settings = LidarSettings.for_map(arena.spec) if settings is None else settings
    key = (arena.spec.sha256, settings)
    if key not in _TABLES:
        _TABLES[key] = _build_tables(arena, settings)
    return _TABLES[key]


_TABLES: dict[tuple[str, LidarSettings], LidarTables] = {}


def _build_tables(arena: Arena, settings: LidarSettings) -> LidarTables:
    angles = settings.angles()
    cos, sin = np.cos(angles), np.sin(angles)
    centres = arena.cells.astype(np.float64) + 0.5
    static = static_ranges(arena.spec.walls, centres, angles, settings.max_range)
    static = static.astype(np.float32)
    sigma_static = settings.sigma(static)
    w, h = arena.width, arena.height
    dy, dx = np.mgrid[-(h - 1) : h, -(w - 1) : w]
    offsets = np.stack([dx.ravel(), dy.ravel()], axis=1).astype(np.float64)
    start, length, ptr, vals = _disc_windows(offsets, angles, settings)
    return LidarTables(
        arena, settings, angles, cos, sin, centres, static, sigma_static, start, length, ptr, vals
    )


def _disc_windows(offsets: np.ndarray, angles: np.ndarray, settings: LidarSettings):
    """Per offset, the circular run of beams that hit a disc there, and their ranges."""
    k = len(angles)
    starts, lens, chunks = [], [], []
    for lo in range(0, len(offsets), 256):  # chunks keep the (O, K) temporaries small
        block = offsets[lo : lo + 256]
        r = disc_ranges(np.zeros((len(block), 2)), angles, block, settings.robot_radius)
        r = np.where(r <= settings.max_range, r, np.inf).astype(np.float32)
        hit = np.isfinite(r)
        # the hits form one circular run; it starts where a hit follows a miss
        begin = hit & ~np.roll(hit, 1, axis=1)
        first = np.where(begin.any(axis=1), begin.argmax(axis=1), 0)
        n = hit.sum(axis=1)
        idx = (first[:, None] + np.arange(k)[None, :]) % k
        rolled = np.take_along_axis(r, idx, axis=1)
        starts.append(first)
        lens.append(n)
        chunks.extend(rolled[i, : n[i]] for i in range(len(block)))
    start = np.concatenate(starts).astype(np.int64)
    length = np.concatenate(lens).astype(np.int64)
    ptr = np.cumsum(length) - length
    vals = np.concatenate(chunks) if chunks else np.zeros(0, np.float32)
    return start, length, ptr, vals.astype(np.float32)


# --- geometry --------------------------------------------------------------------------------
def static_ranges(
    walls: np.ndarray, origins: np.ndarray, angles: np.ndarray, max_range: float
) -> np.ndarray:
    """(N, K) float64 distance from each origin along each angle to the first wall square.

    Exact grid traversal (Amanatides-Woo): the ray visits the cells it crosses in order, and
    the range is the parameter where it first enters a wall cell or leaves the layout.
    Squares are closed, but no beam of `LidarSettings.angles` runs along an edge or through a
    lattice corner from a cell centre, so open and closed squares give the same ranges there.
    `inf` where no wall lies within `max_range`.
    """
    h, w = walls.shape
    n, k = len(origins), len(angles)
    ox = np.repeat(origins[:, 0], k)
    oy = np.repeat(origins[:, 1], k)
    dx = np.tile(np.cos(angles), n)
    dy = np.tile(np.sin(angles), n)
    with np.errstate(divide="ignore"):
        inv_x, inv_y = 1.0 / dx, 1.0 / dy
    cx, cy = np.floor(ox).astype(np.int64), np.floor(oy).astype(np.int64)
    sx, sy = np.where(dx > 0, 1, -1), np.where(dy > 0, 1, -1)
    # parameter of the next vertical (x) and horizontal (y) grid line the ray meets
    tx = np.where(dx != 0, (cx + (dx > 0) - ox) * inv_x, np.inf)
    ty = np.where(dy != 0, (cy + (dy > 0) - oy) * inv_y, np.inf)
    step_x, step_y = np.abs(inv_x), np.abs(inv_y)
    out = np.full(n * k, np.inf)
    live = np.arange(n * k)
    while len(live):
        go_x = tx[live] <= ty[live]
        t = np.where(go_x, tx[live], ty[live])
        cx[live] += np.where(go_x, sx[live], 0)
        cy[live] += np.where(go_x, 0, sy[live])
        tx[live] += np.where(go_x, step_x[live], 0.0)
        ty[live] += np.where(go_x, 0.0, step_y[live])
        x, y = cx[live], cy[live]
        inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
        wall = ~inside
        wall[inside] = walls[y[inside], x[inside]]
        hit = wall & (t <= max_range)
        out[live[hit]] = t[hit]
        live = live[~wall & (t <= max_range)]
    return out.reshape(n, k)


def disc_ranges(
    origins: np.ndarray, angles: np.ndarray, centres: np.ndarray, radius: float
) -> np.ndarray:
    """(N, K) distance from origin i along angle k to disc i (centre `centres[i]`), or inf.

    The first root of |o + t u - c| = radius: t = b - sqrt(b^2 - |c - o|^2 + radius^2) with
    b = u . (c - o); no hit if the discriminant is negative or the disc lies behind.
    """
    rel = np.asarray(centres, float) - np.asarray(origins, float)
    u = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (K, 2)
    b = rel @ u.T  # (N, K)
    disc = b**2 - (rel**2).sum(axis=1, keepdims=True) + radius**2
    with np.errstate(invalid="ignore"):
        t = b - np.sqrt(disc)
    return np.where((disc >= 0) & (t > 0), t, np.inf)


# --- scans -----------------------------------------------------------------------------------
def true_ranges(tables: LidarTables, observer: np.ndarray, others: np.ndarray) -> np.ndarray:
    """(S, K) float32 noise-free ranges: walls and the other robots' discs.

    observer: (S,) cell ids of the scanning robots; others: (S, M) cell ids of the other
    robots in each scan's match, -1 where absent (the observer itself must not be listed).
    """
    observer = np.asarray(observer, dtype=np.int64)
    others = np.asarray(others, dtype=np.int64)
    others = others.reshape(len(observer), others.shape[-1] if others.ndim > 1 else -1)
    r = tables.static[observer]  # fancy indexing: a fresh copy
    flat = r.reshape(-1)
    scans = np.arange(len(observer))
    for m in range(others.shape[1]):  # a handful of robots a scan
        ok = others[:, m] >= 0
        idx, vals = tables.disc_runs(scans[ok], observer[ok], others[ok, m])
        flat[idx] = np.minimum(flat[idx], vals)
    return r


def apply_noise(settings: LidarSettings, r_true: np.ndarray, noise: ScanNoise) -> np.ndarray:
    """Measured ranges: true + sigma(true) * normal, `inf` where no return."""
    r_true = np.asarray(r_true, dtype=np.float32)
    r = noise_ranges(settings, r_true, noise.normal)
    ok = ~noise.dropout & (r >= np.float32(settings.min_range))
    ok &= r <= np.float32(settings.max_range)
    return np.where(ok, r, np.float32(np.inf))


def noise_ranges(settings: LidarSettings, r_true: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """r + sigma(r) * z in float32, one expression shared by the dense and the sparse path.

    Where r is `inf` (no wall) the result is `inf` or NaN; both fail the callers' range test.
    """
    with np.errstate(invalid="ignore"):
        return r_true + settings.sigma(r_true) * normal


def scan(
    tables: LidarTables, observer: np.ndarray, others: np.ndarray, noise: ScanNoise
) -> np.ndarray:
    """(S, K) float32 measured ranges of S scans, `inf` where a beam returns nothing."""
    return apply_noise(tables.settings, true_ranges(tables, observer, others), noise)


# --- keys --------------------------------------------------------------------------------------
_MASK = np.uint64(0xFFFFFFFFFFFFFFFF)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser, elementwise on uint64 (wrapping arithmetic)."""
    x = np.asarray(x, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = x + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def match_noise_key(seed: int) -> int:
    """A match's sensing key from its seed: the SENSING child of the match's SeedSequence
    (arena_cli.base.seeds.SeedChild), which nothing else draws from, so sensing noise stays
    independent of everything else the match draws."""
    seq = child_sequence(int(seed), SeedChild.SENSING)
    return int(seq.generate_state(1, np.uint64)[0])


def scan_keys(match_keys: np.ndarray, step: int | np.ndarray, robots: int = 4) -> np.ndarray:
    """(B * robots,) uint64 keys of every robot's scan at one step, match-major.

    The key of (match, step, robot) mixes the three, so it is the same in any batch.
    """
    mk = np.asarray(match_keys, dtype=np.uint64).reshape(-1, 1)
    st = np.asarray(step, dtype=np.uint64).reshape(-1, 1)
    rob = np.arange(robots, dtype=np.uint64).reshape(1, -1)
    with np.errstate(over="ignore"):
        inner = _splitmix64(st * np.uint64(robots) + rob + np.uint64(1))
    return _splitmix64(mk ^ inner).reshape(-1) & _MASK
