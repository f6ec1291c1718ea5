"""Drawing of one scan, like the paper's lidar figure: walls, beams, points, segments, circles.

`arena sense --map icra2019 --seed 3 --robot 0 --out scan.png` draws the scan of robot 0
(blue1) of the match with seed 3 at step 0. matplotlib is imported inside the functions only,
so importing this module costs nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from arena_cli.base.codes import ROBOT_TEAMS, ROBOTS, TEAMS
from arena_cli.world.arena import Arena
from arena_cli.world.sensing.detect import (
    KEPT,
    MAP,
    WALL,
    DetectionStages,
    Detector,
    DetectSettings,
)
from arena_cli.world.sensing.fusion import FusionSettings, TrackState, fuse
from arena_cli.world.sensing.lidar import LidarTables, match_noise_key, scan, scan_keys

_OTHERS = np.array([[j for j in range(len(ROBOTS)) if j != i] for i in range(len(ROBOTS))])
_TEAM_IDS = np.array([TEAMS.index(t) for t in ROBOT_TEAMS])  # as fuse numbers the teams
# The scanning robot's side and the enemy's, whichever team scans: not the team colours
# (arena_cli.base.palette), whose red is this figure's "dropped: centre in a wall" colour
OWN, ENEMY = "#1f77b4", "#e6550d"


def scan_stages(
    detector: Detector, cells: np.ndarray, robot: int, key: int
) -> tuple[np.ndarray, DetectionStages]:
    """Dense ranges (1, K) and every stage of one robot's scan of a match's cells (4,)."""
    cells = np.asarray(cells, dtype=np.int64)
    obs = cells[[robot]]
    others = cells[_OTHERS[robot]][None, :]
    noise = detector.tables.noise_from_keys(np.array([key], dtype=np.uint64))
    ranges = scan(detector.tables, obs, others, noise)
    return ranges, detector.detect_ranges(obs, ranges)


def draw_scan(
    ax,
    tables: LidarTables,
    cells: np.ndarray,
    robot: int,
    ranges: np.ndarray,
    stages: DetectionStages,
    estimate: np.ndarray | None = None,
    *,
    beam_every: int = 4,
    title: str | None = None,
) -> None:
    """Draw one scan on a matplotlib Axes (see `save_scan_figure` for the legend)."""
    from matplotlib.patches import Rectangle

    arena: Arena = tables.arena
    walls = arena.spec.walls
    h, w = walls.shape
    radius = tables.settings.robot_radius
    ax.add_patch(Rectangle((0, 0), w, h, fill=False, lw=2.0, ec="0.2"))
    for y, x in zip(*np.nonzero(walls), strict=True):
        ax.add_patch(Rectangle((x, y), 1, 1, fc="0.55", ec="0.35", lw=0.5))
    centres = arena.cells[np.asarray(cells)] + 0.5
    _draw_returns(ax, tables, centres[robot], ranges, stages, beam_every)
    _draw_circles(ax, stages, radius)
    _draw_robots(ax, centres, robot, radius)
    if estimate is not None:
        est = np.asarray(estimate).reshape(-1, 2)
        est = est[~np.isnan(est[:, 0])]
        ax.scatter(
            est[:, 0],
            est[:, 1],
            marker="x",
            s=60,
            c=ENEMY,
            lw=2,
            zorder=8,
            label="team's enemy estimate",
        )
    ax.set_xlim(-0.5, w + 0.5)
    ax.set_ylim(h + 0.5, -0.5)  # y grows downward, as in the layout
    ax.set_aspect("equal")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    if title:
        ax.set_title(title, fontsize=10)


def _draw_returns(
    ax, tables: LidarTables, me: np.ndarray, ranges: np.ndarray, stages: DetectionStages, every: int
) -> None:
    """The beams (every `every`-th returned one, to keep the fan readable), the points they
    return, and the segments the points form."""
    from matplotlib.collections import LineCollection

    r = ranges[0]
    ok = np.flatnonzero(np.isfinite(r))[::every]
    segs = np.stack(
        [
            np.broadcast_to(me, (len(ok), 2)),
            me + r[ok, None] * np.stack([tables.cos[ok], tables.sin[ok]], 1),
        ],
        1,
    )
    ax.add_collection(LineCollection(segs, colors="#f2b134", lw=0.3, alpha=0.6, zorder=1))
    # points: background (all returns) grey, foreground black
    if stages.all_points is not None and len(stages.all_points):
        ap = stages.all_points
        ax.scatter(ap.x, ap.y, s=2, c="0.45", lw=0, zorder=2, label="lidar points")
    pts = stages.points
    if stages.all_points is None or len(pts) != len(stages.all_points):
        ax.scatter(pts.x, pts.y, s=5, c="k", lw=0, zorder=3, label="foreground points")
    seg_xy = np.stack(
        [
            np.stack([pts.x[stages.segment_start], pts.y[stages.segment_start]], 1),
            np.stack([pts.x[stages.segment_end], pts.y[stages.segment_end]], 1),
        ],
        1,
    )
    ax.add_collection(LineCollection(seg_xy, colors="#1f9e89", lw=1.6, zorder=4))
    ax.plot([], [], c="#1f9e89", lw=1.6, label="segments")


def _draw_circles(ax, stages: DetectionStages, radius: float) -> None:
    """The circles fitted to segments: kept solid green, dropped dashed red (in a wall) or
    dotted purple (matches the map)."""
    from matplotlib.patches import Circle

    det = stages.detections
    styles = {
        KEPT: ("#2ca02c", "-", "circle kept"),
        WALL: ("#d62728", "--", "circle dropped: centre in a wall"),
        MAP: ("#9467bd", ":", "circle dropped: matches the map"),
    }
    for code, (colour, ls, label) in styles.items():
        sel = det.status == code
        for i, (x, y) in enumerate(det.xy[sel]):
            ax.add_patch(
                Circle(
                    (x, y),
                    radius,
                    fill=False,
                    ec=colour,
                    ls=ls,
                    lw=1.4,
                    zorder=5,
                    label=label if i == 0 else None,
                )
            )
        if sel.any():
            ax.scatter(det.xy[sel, 0], det.xy[sel, 1], marker="+", s=30, c=colour, zorder=6)


def _draw_robots(ax, centres: np.ndarray, robot: int, radius: float) -> None:
    """The true robots: the scanning one and its ally in OWN, enemies in ENEMY (faint discs)."""
    from matplotlib.patches import Circle

    team = ROBOT_TEAMS[robot]
    first_enemy = team.other.members[0]
    for i, (x, y) in enumerate(centres):
        mine = ROBOT_TEAMS[i] is team
        colour = OWN if mine else ENEMY
        ax.add_patch(Circle((x, y), radius, fc=colour, ec="none", alpha=0.25, zorder=2))
        label = "me" if i == robot else ("ally" if mine else "enemy (true)")
        ax.scatter(
            [x],
            [y],
            marker="o" if i == robot else "s",
            s=22,
            c=colour,
            zorder=7,
            label=label if mine or i == first_enemy else None,  # me, ally, one enemy
        )


def save_scan_figure(
    out: Path | str,
    arena: Arena,
    detector: Detector,
    seed: int,
    robot: int = 0,
    *,
    step: int = 0,
    extra: Sequence[tuple[Detector, str]] = (),
    cells: np.ndarray,
    shown_seed: str | None = None,
) -> Path:
    """A PNG of one robot's scan (and optionally the same scan under other detectors) of the
    four robots on `cells` (4,), with the noise of the match with this seed. `shown_seed`: how
    the title names it (the command's --seed, not the match seed derived from it)."""
    import io

    import matplotlib

    from arena_cli.base import atomic

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = np.asarray(cells, dtype=np.int64)
    mk = np.array([match_noise_key(seed)], dtype=np.uint64)
    keys = scan_keys(mk, step)
    panels = [(detector, _describe(detector.settings)), *extra]
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 6.6 * len(panels)), squeeze=False)
    for ax, (det, label) in zip(axes[:, 0], panels, strict=True):
        ranges, stages = scan_stages(det, cells, robot, int(keys[robot]))
        # the team's fused estimate this step (both robots' scans)
        team = int(_TEAM_IDS[robot])
        all_det = det.sense(cells, cells[_OTHERS], keys)
        est, _ = fuse(
            arena,
            all_det,
            _TEAM_IDS,
            cells.reshape(len(TEAMS), 2),
            TrackState.new(2),
            FusionSettings(),
        )
        title = (
            f"{arena.spec.name}, {shown_seed or f'match seed {seed}'}, robot {robot} "
            f"({ROBOTS[robot]}), {det.tables.beams} beams: {label}"
        )
        draw_scan(ax, det.tables, cells, robot, ranges, stages, est.xy[team], title=title)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    for ax in axes[1:, 0]:
        hs, ls = ax.get_legend_handles_labels()
        for hh, ll in zip(hs, ls, strict=True):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06 if len(panels) == 1 else 0.03, 1, 1))
    out = Path(out)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=130)
    plt.close(fig)
    atomic.write_bytes(out, buffer.getvalue())
    return out


def _describe(ds: DetectSettings) -> str:
    mode = "known-map background removed" if ds.background else "every point (paper)"
    filters = [
        n for n, on in (("wall filter", ds.wall_filter), ("map filter", ds.map_filter)) if on
    ]
    return f"{mode}, {' + '.join(filters) if filters else 'no filter'}"
