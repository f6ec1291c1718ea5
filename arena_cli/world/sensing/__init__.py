"""Lidar sensing: simulated RPLIDAR A3 scans, enemy detection, two-robot fusion and tracking.

The pipeline of Zhang & Rosendo, "Tactical Reward Shaping", after tysik/obstacle_detector:

* `lidar`: beams from each robot's cell centre to walls and other robots' discs, with
  range noise and dropouts; wall ranges precomputed per map (`lidar_tables`).
* `detect`: points, clusters, split-and-merge segments, circles of the robot's radius,
  wall filter; batched over scans (`Detector.sense`).
* `fusion`: each team merges its two robots' detections, drops its own robots and tracks
  two enemy slots (`fuse`, or `MatchSensing` for the engine's B matches at once).
* `evaluate`: precision, recall and error over random spawns; `figure`: one scan drawn.

Typical engine use, once per batch and then every step::

    detector = Detector(lidar_tables(arena))
    sensing = MatchSensing(detector, [match_noise_key(seed) for seed in seeds])
    blue, red, _ = sensing.step(cells, step)      # cells: (B, 4) cell ids
    blue.cells, blue.known                        # (B, 2) enemy cells (-1 unknown), mask
"""

from arena_cli.world.sensing.detect import Detections, DetectionStages, Detector, DetectSettings
from arena_cli.world.sensing.fusion import (
    FusionSettings,
    MatchSensing,
    TeamEstimate,
    TrackState,
    fuse,
    nearest_free_cell,
    team_candidates,
)
from arena_cli.world.sensing.lidar import (
    LidarSettings,
    LidarTables,
    ScanNoise,
    lidar_tables,
    match_noise_key,
    scan,
    scan_keys,
    true_ranges,
)

__all__ = [
    "DetectSettings",
    "DetectionStages",
    "Detections",
    "Detector",
    "FusionSettings",
    "LidarSettings",
    "LidarTables",
    "MatchSensing",
    "ScanNoise",
    "TeamEstimate",
    "TrackState",
    "fuse",
    "lidar_tables",
    "match_noise_key",
    "nearest_free_cell",
    "scan",
    "scan_keys",
    "team_candidates",
    "true_ranges",
]
