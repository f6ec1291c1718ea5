"""Enemy detection from lidar scans: points, clusters, segments, circles, filters, batched over
scans (after tysik/obstacle_detector).

Design (each stage and its thresholds): docs/perception.md#detecting-robots
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from arena_cli.world.sensing.lidar import LidarTables, noise_ranges, scan

KEPT, WALL, MAP = 0, 1, 2
STATUS_NAMES = ("kept", "wall", "map")


@dataclass(frozen=True)
class DetectSettings:
    """Detector thresholds, in cells (defaults for 0.25 m cells: `for_map` converts).

    docs/perception.md#detecting-robots says what each stage does. Origins: obstacle_detector's
    defaults, in metres, give the distances: max_group_distance 0.1 m (group_distance 0.4),
    max_split_distance 0.2 m (here 0.1 m = 0.4 plus the noise term: a robot's arc is only
    0.9 cells deep), max_merge_separation 0.2 m (0.8), max_merge_spread 0.2 m (here 0.05 m
    plus noise), min_group_points 5 (here 3: a robot 8 m away spans about 7 beams at 0.45
    degrees, fewer when partly hidden). The sigma multiples are the usual 2-3 sigma
    tolerances of the lidar's own noise model; circle_merge is the robot radius.
    """

    background: bool = True
    background_sigmas: float = 2.5
    group_distance: float = 0.4
    group_beams: float = 2.0
    group_sigmas: float = 3.0
    min_points: int = 3
    max_beam_gap: int = 2
    split_distance: float = 0.4
    split_sigmas: float = 3.0
    max_split_rounds: int = 16
    merge_separation: float = 0.8
    merge_spread: float = 0.2
    merge_sigmas: float = 2.0
    chord_slack: float = 0.4
    split_robots: bool = True
    refine: bool = True
    refine_steps: int = 2
    refine_points: int = 16
    circle_merge: float = 0.9
    wall_filter: bool = True
    wall_margin: float = 0.0
    map_filter: bool = False
    map_sigmas: float = 2.5
    map_fraction: float = 0.5

    @classmethod
    def for_map(cls, spec, **overrides) -> DetectSettings:
        """Defaults with the metre-based distances converted by `spec.cell_size_m`."""
        scale = 0.25 / float(spec.cell_size_m)
        base = cls()
        metric = (
            "group_distance",
            "split_distance",
            "merge_separation",
            "merge_spread",
            "chord_slack",
            "circle_merge",
            "wall_margin",
        )
        base = replace(base, **{name: getattr(base, name) * scale for name in metric})
        return replace(base, **overrides)

    @classmethod
    def paper(cls, **overrides) -> DetectSettings:
        """The paper's pipeline: every point (no known-map background test), wall filter only."""
        return replace(cls(background=False, map_filter=False, wall_filter=True), **overrides)


@dataclass(frozen=True)
class Points:
    """Flat points of a batch of scans, sorted by (scan, beam) up to the wrap rotation."""

    scan: np.ndarray  # (P,) int64
    beam: np.ndarray  # (P,) int64
    r: np.ndarray  # (P,) float64 measured range
    x: np.ndarray  # (P,) float64 world coordinates
    y: np.ndarray  # (P,) float64
    sigma: np.ndarray  # (P,) float64 the lidar's noise sigma at the measured range

    @property
    def xy(self) -> np.ndarray:
        """(P, 2) world coordinates."""
        return np.stack([self.x, self.y], axis=1)

    def take(self, idx: np.ndarray) -> Points:
        return Points(
            self.scan[idx], self.beam[idx], self.r[idx], self.x[idx], self.y[idx], self.sigma[idx]
        )

    def __len__(self) -> int:
        return len(self.scan)


@dataclass(frozen=True)
class Detections:
    """Circles found in a batch of scans (every circle, `status` says which were kept).

    Attributes:
        scan: (C,) index of the scan that saw the circle (into the batch).
        xy: (C, 2) world coordinates of the centre (cells).
        points: (C,) number of points behind the circle (a weight for fusion).
        status: (C,) KEPT, WALL (centre inside a wall) or MAP (points agree with the map).
        segment: (C,) index into the stages' segments of the first segment merged into it.
    """

    scan: np.ndarray
    xy: np.ndarray
    points: np.ndarray
    status: np.ndarray
    segment: np.ndarray

    @property
    def kept(self) -> np.ndarray:
        return self.status == KEPT

    def only_kept(self) -> Detections:
        k = self.kept
        return Detections(self.scan[k], self.xy[k], self.points[k], self.status[k], self.segment[k])

    def __len__(self) -> int:
        return len(self.scan)


@dataclass(frozen=True)
class DetectionStages:
    """Every intermediate of one batch, for figures and evaluation.

    `points` are the points the clusters were made of (foreground only with `background`);
    `all_points` every returned beam (dense path only, else None). Clusters and segments are
    inclusive index ranges [start, end] into `points`.
    """

    points: Points
    all_points: Points | None
    cluster_start: np.ndarray
    cluster_end: np.ndarray
    segment_start: np.ndarray
    segment_end: np.ndarray
    detections: Detections


class Detector:
    """A lidar's tables plus detector settings, with the tables the detector derives from them.

    Build once per map and settings: ``Detector(lidar_tables(arena))``, the settings then
    being ``DetectSettings.for_map(arena.spec)``; ``DetectSettings.paper()`` gives the paper's
    pipeline. Building takes about half a second (the disc visibility table).
    """

    def __init__(self, tables: LidarTables, settings: DetectSettings | None = None) -> None:
        self.tables = tables
        self.settings = DetectSettings.for_map(tables.arena.spec) if settings is None else settings
        st = tables.static
        k = np.float32(self.settings.background_sigmas)
        with np.errstate(invalid="ignore"):
            thr = st - k * tables.sigma_static
        # no wall within range: any return is foreground
        self.threshold = np.where(np.isfinite(st), thr, np.float32(np.inf)).astype(np.float32)
        self._static_flat = st.reshape(-1)
        self._cx = np.ascontiguousarray(tables.centres[:, 0])
        self._cy = np.ascontiguousarray(tables.centres[:, 1])
        self._threshold_flat = self.threshold.reshape(-1)
        self._candidates: np.ndarray | None = None
        if self.settings.background:  # built now, so that no step pays for it
            tables.disc_visible()
            self.candidate_pool()

    def with_settings(self, **changes) -> Detector:
        """The same lidar with some settings changed (``with_settings(wall_filter=False)``)."""
        return Detector(self.tables, replace(self.settings, **changes))

    # --- batched entry points ----------------------------------------------------------
    def sense(
        self,
        observer: np.ndarray,
        others: np.ndarray,
        keys: np.ndarray,
        *,
        stages: bool = False,
    ) -> Detections | DetectionStages:
        """Detections of S scans, the engine's per-step call.

        observer: (S,) cell ids of the scanning robots; others: (S, M) cell ids of every
        other robot of the scan's match (ally and enemies), -1 where absent; keys: (S,) uint64
        noise keys (`lidar.scan_keys`). Returns `Detections` (every circle; `.kept` marks
        the ones that passed the filters), or the `DetectionStages` with `stages=True`.
        """
        observer = np.asarray(observer, dtype=np.int64)
        others = np.asarray(others, dtype=np.int64)
        others = others.reshape(len(observer), others.shape[-1] if others.ndim > 1 else -1)
        if not self.settings.background:  # every point is needed: the dense path
            noise = self.tables.noise_from_keys(keys)
            ranges = scan(self.tables, observer, others, noise)
            out = self.detect_ranges(observer, ranges)
            return out if stages else out.detections
        pts = self._foreground_sparse(observer, others, np.asarray(keys, dtype=np.uint64))
        out = self._run(observer, pts, None)
        return out if stages else out.detections

    def detect_ranges(self, observer: np.ndarray, ranges: np.ndarray) -> DetectionStages:
        """All stages on dense (S, K) measured ranges (`inf`: no return)."""
        observer = np.asarray(observer, dtype=np.int64)
        ranges = np.asarray(ranges, dtype=np.float32)
        valid = np.isfinite(ranges)
        flat_r = ranges.reshape(-1)
        idx = np.flatnonzero(valid)
        all_pts = self._points(observer, idx, flat_r[idx])
        if self.settings.background:
            idx = np.flatnonzero(valid & (ranges < self.threshold[observer]))
            pts = self._points(observer, idx, flat_r[idx])
        else:
            pts = all_pts
        return self._run(observer, pts, all_pts)

    # --- stage 1: points -------------------------------------------------------------------
    def _points(self, observer: np.ndarray, flat: np.ndarray, r: np.ndarray, sb=None) -> Points:
        """Points of the beams `flat` (scan * K + beam) with measured ranges `r`."""
        tb = self.tables
        if sb is None:
            s = flat // tb.beams
            b = flat - s * tb.beams
        else:
            s, b = sb
        r64 = r.astype(np.float64)
        o = observer[s]
        x = self._cx[o] + r64 * tb.cos[b]
        y = self._cy[o] + r64 * tb.sin[b]
        sig = tb.settings.sigma(r).astype(np.float64)
        return Points(s, b, r64, x, y, sig)

    def candidate_pool(self) -> np.ndarray:
        """Pool entries whose noise could make a wall beam foreground (a superset)."""
        if self._candidates is None:
            normal, drop = self.tables.pool()
            # 1e-3 of margin: the exact float32 test on the candidates decides
            z = np.float32(-self.settings.background_sigmas + 1e-3)
            self._candidates = (normal < z) & ~drop
        return self._candidates

    def _foreground_sparse(
        self, observer: np.ndarray, others: np.ndarray, keys: np.ndarray
    ) -> Points:
        """Foreground points exactly as `detect_ranges(scan(...))` finds them, sparsely.

        A wall beam (no robot on it) is foreground only where its normal deviate is below
        -background_sigmas, so only those beams (a fraction of a percent) and the beams on a
        robot's disc are ever evaluated.
        """
        tb, lidar = self.tables, self.tables.settings
        n_scans, k = len(observer), tb.beams
        off = tb.pool_offsets(keys)
        normal, drop = tb.pool()
        cand = sliding_window_view(self.candidate_pool(), k)[off].reshape(-1)
        disc = np.full(n_scans * k, np.inf, dtype=np.float32)
        # every (scan, other robot) pair at once; a robot wholly behind walls changes nothing
        m = others.shape[1]
        pair_scan = np.repeat(np.arange(n_scans), m)
        other = others.reshape(-1)
        ok = other >= 0
        ok[ok] = tb.disc_visible()[observer[pair_scan[ok]], other[ok]]
        pair_scan = pair_scan[ok]
        idx, vals = tb.disc_runs(pair_scan, observer[pair_scan], other[ok])
        np.minimum.at(disc, idx, vals)  # a beam may cross several robots: the nearest counts
        cand[idx] = True
        flat = np.flatnonzero(cand)
        s = flat // k
        b = flat - s * k
        cell_beam = observer[s] * k + b
        r_true = np.minimum(self._static_flat[cell_beam], disc[flat])
        pos = off[s] + b
        r = noise_ranges(lidar, r_true, normal[pos])
        ok = ~drop[pos] & (r >= np.float32(lidar.min_range))
        ok &= r <= np.float32(lidar.max_range)
        ok &= r < self._threshold_flat[cell_beam]
        return self._points(observer, flat[ok], r[ok], (s[ok], b[ok]))

    # --- stages 2-5 --------------------------------------------------------------------------
    def _run(self, observer: np.ndarray, pts: Points, all_pts: Points | None) -> DetectionStages:
        ds, lidar = self.settings, self.tables.settings
        chord_max = 2 * lidar.robot_radius + ds.chord_slack
        link = (
            ds.group_distance
            + pts.r * (ds.group_beams * lidar.beam_step)
            + ds.group_sigmas * np.sqrt(2.0) * pts.sigma
        )
        # only background subtraction leaves beam gaps that mean "something else was there"
        max_gap = ds.max_beam_gap if ds.background else 0
        pts, brk = _wrap_rotate(pts, link, lidar.beams, max_gap)
        cs, ce = _clusters(brk, ds.min_points)
        split_thr = ds.split_distance + ds.split_sigmas * pts.sigma
        ss, se = _split(
            pts.x, pts.y, split_thr, cs, ce, ds.min_points, ds.max_split_rounds, chord_max
        )
        spread = ds.merge_spread + ds.merge_sigmas * pts.sigma
        ss, se = _merge_segments(pts, ss, se, ds.merge_separation, spread)
        if ds.split_robots and ds.background:
            origin = self.tables.centres[observer]
            ss, se = _split_robots(
                pts, origin, ss, se, lidar.robot_radius, chord_max, ds.min_points
            )
        det = self._circles(observer, pts, ss, se, chord_max)
        return DetectionStages(pts, all_pts, cs, ce, ss, se, det)

    def _circles(
        self, observer: np.ndarray, pts: Points, ss: np.ndarray, se: np.ndarray, chord_max: float
    ) -> Detections:
        ds, tb = self.settings, self.tables
        radius = tb.settings.robot_radius
        ax, ay, bx, by = pts.x[ss], pts.y[ss], pts.x[se], pts.y[se]
        chord = np.hypot(bx - ax, by - ay)
        n_pts = se - ss + 1
        seg = np.flatnonzero((chord <= chord_max) & (n_pts >= ds.min_points))
        ax, ay, bx, by, chord = ax[seg], ay[seg], bx[seg], by[seg], chord[seg]
        scan_of = pts.scan[ss[seg]]
        origin = tb.centres[observer[scan_of]]
        cx, cy = secant_centre(ax, ay, bx, by, origin[:, 0], origin[:, 1], radius)
        if ds.refine and len(seg):
            fx, fy = _refine(
                pts.x, pts.y, ss[seg], se[seg], cx, cy, radius, ds.refine_steps, ds.refine_points
            )
            # the lidar sees a robot's near side: a fit whose centre crossed to the sensor's
            # side of the chord (a flat wall fits a circle on either side) keeps the secant's
            mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
            nx, ny = mx - origin[:, 0], my - origin[:, 1]  # away from the sensor
            far = (fx - mx) * (-(by - ay)) + (fy - my) * (bx - ax)
            far *= np.sign(nx * (-(by - ay)) + ny * (bx - ax))
            cx, cy = np.where(far > 0, fx, cx), np.where(far > 0, fy, cy)
        centre = np.stack([cx, cy], axis=1)
        centre, scan_of, weight, first = _merge_circles(
            centre, scan_of, n_pts[seg].astype(np.float64), seg, ds.circle_merge
        )
        status = np.full(len(centre), KEPT, dtype=np.int64)
        if ds.map_filter and len(centre):
            status[self._matches_map(observer, pts, ss[first], se[first])] = MAP
        if ds.wall_filter and len(centre):
            status[in_wall(tb.arena.spec.walls, centre, ds.wall_margin)] = WALL
        return Detections(scan_of, centre, weight.astype(np.int64), status, first)

    def _matches_map(self, observer, pts: Points, ss, se) -> np.ndarray:
        """Circles most of whose points agree with the known map's static ranges."""
        tb, ds = self.tables, self.settings
        cell_beam = observer[pts.scan] * tb.beams + pts.beam
        static = self._static_flat[cell_beam].astype(np.float64)
        sig = tb.sigma_static.reshape(-1)[cell_beam].astype(np.float64)
        with np.errstate(invalid="ignore"):
            agree = np.abs(pts.r - static) <= ds.map_sigmas * sig
        csum = np.concatenate([[0], np.cumsum(agree)])
        frac = (csum[se + 1] - csum[ss]) / (se - ss + 1)
        return frac >= ds.map_fraction


# --- stage helpers (flat arrays, no per-point loops) --------------------------------------------
def secant_centre(ax, ay, bx, by, ox, oy, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of the circle of `radius` with chord a-b, on the far side from the sensor o.

    The centre lies on the chord's perpendicular bisector, sqrt(R^2 - (L/2)^2) from the
    chord's midpoint (0 for a chord longer than the diameter: noise), away from o.
    """
    vx, vy = bx - ax, by - ay
    chord = np.sqrt(vx * vx + vy * vy)
    inv = 1.0 / np.maximum(chord, 1e-12)
    nx, ny = -vy * inv, vx * inv
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    flip = np.where((mx - ox) * nx + (my - oy) * ny < 0, -1.0, 1.0)
    depth = np.sqrt(np.maximum(radius * radius - 0.25 * chord * chord, 0.0)) * flip
    return mx + depth * nx, my + depth * ny


def _ranges_expand(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For inclusive ranges: (range id per element, point index per element, first element)."""
    lens = end - start + 1
    rid = np.repeat(np.arange(len(start)), lens)
    first = np.cumsum(lens) - lens
    idx = np.arange(int(lens.sum())) + (start - first)[rid]
    return rid, idx, first


def _breaks(pts: Points, link: np.ndarray, beams: int, max_gap: int) -> np.ndarray:
    """True where a point starts a new cluster: a new scan, or too far from the previous.

    `link` is each point's linking distance; a pair uses the larger of its two. With
    max_gap > 0, more than max_gap beams between two points also breaks (the beams between
    returned background points, or several dropped out in a row).
    """
    n = len(pts)
    brk = np.ones(n, dtype=bool)
    if n > 1:
        dx, dy = pts.x[1:] - pts.x[:-1], pts.y[1:] - pts.y[:-1]
        lim = np.maximum(link[1:], link[:-1])
        brk[1:] = (dx * dx + dy * dy > lim * lim) | (pts.scan[1:] != pts.scan[:-1])
        if max_gap > 0:
            brk[1:] |= (pts.beam[1:] - pts.beam[:-1]) % beams > max_gap
    return brk


def _wrap_rotate(
    pts: Points, link: np.ndarray, beams: int, max_gap: int
) -> tuple[Points, np.ndarray]:
    """Rotate each scan's points so that no cluster straddles the end of the turn.

    Where a scan's last and first points are neighbours and the scan holds more than one
    cluster, its last cluster moves to the front: it continues the first one. Returns the
    points and their cluster breaks.
    """
    n = len(pts)
    brk = _breaks(pts, link, beams, max_gap)
    if n < 2:
        return pts, brk
    starts = np.flatnonzero(np.concatenate([[True], pts.scan[1:] != pts.scan[:-1]]))
    ends = np.append(starts[1:], n) - 1
    last_break = np.maximum.reduceat(np.where(brk, np.arange(n), -1), starts)
    gap2 = (pts.x[ends] - pts.x[starts]) ** 2 + (pts.y[ends] - pts.y[starts]) ** 2
    joined = gap2 <= np.maximum(link[ends], link[starts]) ** 2
    if max_gap > 0:
        joined &= (pts.beam[starts] - pts.beam[ends]) % beams <= max_gap
    shift = np.where(joined & (last_break > starts), ends - last_break + 1, 0)
    if not shift.any():
        return pts, brk
    # rotate only the scans that need it: order[new position] = old position
    rot = np.flatnonzero(shift)
    size = ends[rot] - starts[rot] + 1
    sid = np.repeat(np.arange(len(rot)), size)
    local = np.arange(int(size.sum())) - (np.cumsum(size) - size)[sid]
    order = np.arange(n)
    order[starts[rot][sid] + (local + shift[rot][sid]) % size[sid]] = starts[rot][sid] + local
    brk = brk[order]
    # pairs keep their breaks; the old first point now continues the moved cluster
    brk[starts[rot] + shift[rot]] = False
    brk[starts[rot]] = True
    return pts.take(order), brk


def _clusters(brk: np.ndarray, min_points: int) -> tuple[np.ndarray, np.ndarray]:
    n = len(brk)
    starts = np.flatnonzero(brk)
    ends = np.append(starts[1:], n) - 1
    keep = ends - starts + 1 >= min_points
    return starts[keep], ends[keep]


def _split(
    x: np.ndarray,
    y: np.ndarray,
    thr: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    min_points: int,
    rounds: int,
    chord_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Iterative end-point fit on all clusters at once; returns segments sorted by start.

    A part whose chord is short enough to be one robot is not split further: its pieces
    would only make circles that merge back into one.
    """
    done_s, done_e = [], []
    s, e = start, end
    for _ in range(rounds):
        vx, vy = x[e] - x[s], y[e] - y[s]
        length = np.sqrt(vx * vx + vy * vy)
        # both parts keep min_points, sharing the split point
        can = (e - s + 1 >= 2 * min_points - 1) & (length > chord_max)
        done_s.append(s[~can])
        done_e.append(e[~can])
        s, e, vx, vy, length = s[can], e[can], vx[can], vy[can], length[can]
        if not len(s):
            break
        rid, p, first = _ranges_expand(s, e)
        wx, wy = x[p] - x[s][rid], y[p] - y[s][rid]
        dist = np.abs(vx[rid] * wy - vy[rid] * wx) / length[rid]
        local = p - s[rid]
        size = (e - s + 1)[rid]
        ok = (local >= min_points - 1) & (local <= size - min_points) & (dist > thr[p])
        score = np.where(ok, dist, -1.0)
        best = np.maximum.reduceat(score, first)
        do = best > 0
        at = np.where((score == best[rid]) & do[rid], p, np.iinfo(np.int64).max)
        k = np.minimum.reduceat(at, first)
        done_s.append(s[~do])
        done_e.append(e[~do])
        s = np.concatenate([s[do], k[do]])
        e = np.concatenate([k[do], e[do]])
    done_s.append(s)
    done_e.append(e)
    ss, se = np.concatenate(done_s), np.concatenate(done_e)
    order = np.lexsort((se, ss))
    return ss[order], se[order]


def _merge_segments(
    pts: Points, ss: np.ndarray, se: np.ndarray, separation: float, spread: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Merge runs of neighbouring, nearly collinear segments of a scan (one pass)."""
    if len(ss) < 2:
        return ss, se
    x, y = pts.x, pts.y
    i_end, i_start = se[:-1], ss[1:]  # the inner end points of each neighbouring pair
    same = pts.scan[i_start] == pts.scan[i_end]
    gap = np.hypot(x[i_start] - x[i_end], y[i_start] - y[i_end])
    ax, ay = x[ss[:-1]], y[ss[:-1]]
    vx, vy = x[se[1:]] - ax, y[se[1:]] - ay
    length = np.maximum(np.hypot(vx, vy), 1e-12)

    def off_line(p):
        return np.abs(vx * (y[p] - ay) - vy * (x[p] - ax)) / length

    join = same & (gap < separation)
    join &= (off_line(i_end) < spread[i_end]) & (off_line(i_start) < spread[i_start])
    head = np.concatenate([[True], ~join])
    first = np.flatnonzero(head)
    last = np.append(first[1:], len(ss)) - 1
    return ss[first], se[last]


def _split_robots(
    pts: Points,
    origin: np.ndarray,
    ss: np.ndarray,
    se: np.ndarray,
    radius: float,
    chord_max: float,
    min_points: int,
    rounds: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Split segments too long for one robot into two robots' arcs, at the best point.

    Background subtraction leaves robots only, so a segment whose chord exceeds
    `chord_max` is robots touching (the end-point fit does not split two arcs that meet
    in a shallow notch). Each candidate split point k gives two secant circles, (first, k)
    and (k, last); the split with the least algebraic residual of all points against their
    circle, sum ((|p - c|^2 - R^2)^2), wins. The residuals come from prefix sums of the
    points' moments, so every candidate costs O(1); the sums run along each segment alone
    (one row each), so a segment's split never depends on the rest of the batch. Segments up
    to three robots long are tried; a part still too long is tried again next round.
    """
    for _ in range(rounds):
        vx, vy = pts.x[se] - pts.x[ss], pts.y[se] - pts.y[ss]
        chord = np.sqrt(vx * vx + vy * vy)
        n = se - ss + 1
        todo = np.flatnonzero(
            (chord > chord_max) & (chord <= 3 * chord_max) & (n >= 2 * min_points - 1)
        )
        if not len(todo):
            break
        s0, e0 = ss[todo], se[todo]
        size = e0 - s0 + 1
        width = int(size.max())
        col = np.arange(width)[None, :]
        inside = col < size[:, None]
        p = np.where(inside, s0[:, None] + col, s0[:, None])  # padding repeats the first point
        qx = np.where(inside, pts.x[p] - pts.x[s0][:, None], 0.0)
        qy = np.where(inside, pts.y[p] - pts.y[s0][:, None], 0.0)
        rho = qx * qx + qy * qy
        moments = np.stack(
            [
                inside.astype(np.float64),
                qx,
                qy,
                qx * qx,
                qx * qy,
                qy * qy,
                rho,
                rho * qx,
                rho * qy,
                rho * rho,
            ]
        )
        prefix = np.zeros((10, len(todo), width + 1))
        np.cumsum(moments, axis=2, out=prefix[:, :, 1:])
        rows = np.arange(len(todo))[:, None]
        scan_of = pts.scan[s0]
        ox = (origin[scan_of, 0] - pts.x[s0])[:, None]  # the sensor in each segment's frame
        oy = (origin[scan_of, 1] - pts.y[s0])[:, None]
        last = (size - 1)[:, None]
        ex, ey = qx[rows, last], qy[rows, last]

        k = np.broadcast_to(col, qx.shape)
        c1x, c1y = secant_centre(0.0, 0.0, qx, qy, ox, oy, radius)
        c2x, c2y = secant_centre(qx, qy, ex, ey, ox, oy, radius)
        to_end = np.broadcast_to(last, k.shape)
        total = _circle_cost(prefix, rows, np.zeros_like(k), k, c1x, c1y, radius)
        total += _circle_cost(prefix, rows, k, to_end, c2x, c2y, radius)
        cand = (col >= min_points - 1) & (col <= last - (min_points - 1))
        fits = (rho <= chord_max**2) & ((ex - qx) ** 2 + (ey - qy) ** 2 <= chord_max**2)
        total = np.where(cand & fits, total, np.inf)
        ok = np.isfinite(total).any(axis=1)
        if not ok.any():
            break
        split = s0 + total.argmin(axis=1)  # the first of equal costs
        keep = np.ones(len(ss), dtype=bool)
        keep[todo[ok]] = False
        ss = np.concatenate([ss[keep], s0[ok], split[ok]])
        se = np.concatenate([se[keep], split[ok], e0[ok]])
        order = np.lexsort((se, ss))
        ss, se = ss[order], se[order]
    return ss, se


def _circle_cost(prefix, rows, lo, hi, cx, cy, radius: float) -> np.ndarray:
    """Sum of (|q - c|^2 - R^2)^2 over points lo..hi of each row, from moment prefix sums.

    prefix[:, row, j] holds the sums over the row's first j points of
    (1, x, y, xx, xy, yy, rho, rho x, rho y, rho^2), rho = x^2 + y^2.
    """
    m = prefix[:, rows, hi + 1] - prefix[:, rows, lo]
    a = cx * cx + cy * cy - radius * radius
    return (
        m[9]
        + 4 * (cx * cx * m[3] + 2 * cx * cy * m[4] + cy * cy * m[5])
        + a * a * m[0]
        - 4 * (cx * m[7] + cy * m[8])
        + 2 * a * m[6]
        - 4 * a * (cx * m[1] + cy * m[2])
    )


def _refine(
    x: np.ndarray,
    y: np.ndarray,
    ss: np.ndarray,
    se: np.ndarray,
    cx: np.ndarray,
    cy: np.ndarray,
    radius: float,
    steps: int,
    max_points: int = 16,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped Gauss-Newton fit of known-radius circles to their segments' points.

    A segment of more than `max_points` points is fitted to `max_points` of them, evenly
    spread (end points included): a near robot's hundred points add nothing to its accuracy.
    """
    n = se - ss + 1
    m = np.minimum(n, max_points)
    rid = np.repeat(np.arange(len(ss)), m)
    first = np.cumsum(m) - m
    j = np.arange(int(m.sum())) - first[rid]
    # j-th of m evenly spread points of the segment (j * (n - 1) / (m - 1), rounded)
    p = ss[rid] + (j * (n - 1)[rid] + (m - 1)[rid] // 2) // np.maximum(m - 1, 1)[rid]
    px, py = x[p], y[p]
    damp = 0.05 * m  # keeps the tangent direction of a short arc near the chord's
    x0, y0 = cx, cy
    for _ in range(steps):
        dx, dy = px - cx[rid], py - cy[rid]
        dist = np.sqrt(dx * dx + dy * dy)
        inv = 1.0 / np.maximum(dist, 1e-9)
        ux, uy = dx * inv, dy * inv
        res = dist - radius
        axx = np.add.reduceat(ux * ux, first) + damp
        axy = np.add.reduceat(ux * uy, first)
        ayy = np.add.reduceat(uy * uy, first) + damp
        gx = np.add.reduceat(ux * res, first)
        gy = np.add.reduceat(uy * res, first)
        det = axx * ayy - axy * axy
        cx = cx + (ayy * gx - axy * gy) / det
        cy = cy + (axx * gy - axy * gx) / det
    # a fit that wandered off (a degenerate arc) falls back to the chord's centre
    moved = (cx - x0) ** 2 + (cy - y0) ** 2 > radius**2
    return np.where(moved, x0, cx), np.where(moved, y0, cy)


def _merge_circles(
    centre: np.ndarray, scan_of: np.ndarray, weight: np.ndarray, seg: np.ndarray, dist: float
):
    """Merge runs of consecutive circles of a scan with centres within `dist` of the previous."""
    if len(centre) < 2:
        return centre, scan_of, weight, seg
    step = centre[1:] - centre[:-1]
    close = (scan_of[1:] == scan_of[:-1]) & (np.hypot(step[:, 0], step[:, 1]) < dist)
    head = np.concatenate([[True], ~close])
    if head.all():
        return centre, scan_of, weight, seg
    first = np.flatnonzero(head)
    w = np.add.reduceat(weight, first)
    c = np.add.reduceat(centre * weight[:, None], first) / w[:, None]
    # a circle merged with nothing keeps its centre bit for bit ((c * w) / w may not be c),
    # so that a scan's result never depends on what else is in the batch
    alone = np.diff(np.append(first, len(centre))) == 1
    c[alone] = centre[first[alone]]
    return c, scan_of[first], w, seg[first]


def in_wall(walls: np.ndarray, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """(C,) True where a point lies inside a wall square (outside the layout counts as wall).

    margin > 0 asks for more: the point must be deeper than `margin` inside (it and the eight
    points at distance `margin` around it all in wall squares). margin < 0 asks for less:
    a point within -margin of a wall square counts (any of the nine in a wall square).
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    h, w = walls.shape

    def wall_at(p):
        x, y = np.floor(p[:, 0]).astype(np.int64), np.floor(p[:, 1]).astype(np.int64)
        inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
        out = ~inside
        out[inside] = walls[y[inside], x[inside]]
        return out

    hit = wall_at(xy)
    if margin != 0:
        for ang in np.arange(8) * (np.pi / 4):
            around = wall_at(xy + abs(margin) * np.array([np.cos(ang), np.sin(ang)]))
            hit = hit & around if margin > 0 else hit | around
    return hit
