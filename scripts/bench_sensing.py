"""Time the batched sensing pipeline: one engine step of 100 matches (400 scans) on a map.

    python scripts/bench_sensing.py [--map icra2019] [--scans 400] [--beams 800] [--repeats 30]

Prints the median (and best) milliseconds per batch for: detection (`Detector.sense`, all
scans), fusion + tracking (`fusion.fuse`, all teams), and the whole step (`MatchSensing.step`),
plus the per-scan cost and the one-off table build. Positions are the engine's spawns of seeds
0..B-1, moved one random step per repeat so that every repeat senses a new configuration.

Then a simulated round: B matches whose lengths are drawn geometric with mean `--mean-steps`
(50) and cut at the map's max_steps, every robot stepping at random; each step senses the
matches still running (`MatchSensing.step(cells, step, active)`). Prints the round's total
sensing time and scans.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from arena_cli.engine.lockstep import match_spawn
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map
from arena_cli.world.sensing.detect import Detector, DetectSettings
from arena_cli.world.sensing.fusion import MatchSensing, TrackState, fuse
from arena_cli.world.sensing.lidar import LidarSettings, lidar_tables, match_noise_key, scan_keys

OTHERS = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="icra2019")
    ap.add_argument("--scans", type=int, default=400, help="a multiple of 4 (4 robots a match)")
    ap.add_argument("--beams", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--paper", action="store_true", help="the paper pipeline (every point)")
    ap.add_argument("--mean-steps", type=float, default=50.0)
    args = ap.parse_args()

    arena = build_arena(load_map(args.map))
    lidar = LidarSettings.for_map(arena.spec)
    if args.beams:
        lidar = replace(lidar, beams=args.beams)
    t0 = time.perf_counter()
    tables = lidar_tables(arena, lidar)
    tables.disc_visible()
    tables.pool()
    settings = DetectSettings.paper() if args.paper else DetectSettings.for_map(arena.spec)
    det = Detector(tables, settings)
    det.candidate_pool()
    build = time.perf_counter() - t0

    b = args.scans // 4
    seeds = range(b)
    cells = np.array([match_spawn(arena, s) for s in seeds])
    mk = np.array([match_noise_key(s) for s in seeds], dtype=np.uint64)
    rng = np.random.default_rng(0)
    configs = []
    for _ in range(args.repeats):  # a random walk: each repeat senses new positions
        moved = arena.move[cells, rng.integers(0, 5, cells.shape)]
        ok = np.array([len(set(row)) == 4 for row in moved])
        cells = np.where(ok[:, None], moved, cells)
        configs.append(cells.copy())

    t_det, t_fuse, t_step = [], [], []
    state = TrackState.new(2 * b)
    sensing = MatchSensing(det, mk)
    for step, c in enumerate(configs):
        obs, oth = c.reshape(-1), c[:, OTHERS].reshape(-1, 3)
        keys = scan_keys(mk, step)
        t = time.perf_counter()
        d = det.sense(obs, oth, keys)
        t_det.append(time.perf_counter() - t)
        t = time.perf_counter()
        _, state = fuse(arena, d, np.arange(4 * b) // 2, c.reshape(2 * b, 2), state)
        t_fuse.append(time.perf_counter() - t)
        t = time.perf_counter()
        sensing.step(c, step)
        t_step.append(time.perf_counter() - t)

    def ms(xs):
        return f"median {1e3 * statistics.median(xs):6.2f} ms  best {1e3 * min(xs):6.2f} ms"

    print(
        f"map {arena.spec.name}, {4 * b} scans ({b} matches), {lidar.beams} beams, "
        f"{'paper pipeline' if args.paper else 'default pipeline'}, {args.repeats} repeats"
    )
    print(f"tables built once in {build:.2f} s")
    print(f"detect (Detector.sense)        {ms(t_det)}")
    print(f"fuse + track (fusion.fuse)     {ms(t_fuse)}")
    print(
        f"whole step (MatchSensing.step) {ms(t_step)}  "
        f"= {1e6 * statistics.median(t_step) / (4 * b):.1f} us a scan"
    )

    # a round: matches end at geometric lengths, only running ones are sensed
    lengths = np.random.default_rng(1).geometric(1.0 / args.mean_steps, size=b)
    lengths = np.minimum(lengths, arena.spec.max_steps)  # the rest time out
    cells = np.array([match_spawn(arena, s) for s in seeds])
    sensing = MatchSensing(det, mk)
    total, scans, step = 0.0, 0, 0
    while (active := lengths > step).any():
        moved = arena.move[cells, rng.integers(0, 5, cells.shape)]
        ok = np.array([len(set(row)) == 4 for row in moved]) & active
        cells = np.where(ok[:, None], moved, cells)
        t = time.perf_counter()
        sensing.step(cells, step, active)
        total += time.perf_counter() - t
        scans += 4 * int(active.sum())
        step += 1
    print(
        f"round of {b} matches, mean length {lengths.mean():.1f} steps: {scans} scans in "
        f"{step} steps, sensing {total:.3f} s = {1e6 * total / scans:.1f} us a scan"
    )


if __name__ == "__main__":
    main()
