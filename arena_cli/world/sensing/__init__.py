"""Lidar sensing: simulated RPLIDAR A3 scans (`lidar`), enemy detection (`detect`), two-robot
fusion and tracking (`fusion`), and the detector's evaluation (`evaluate`).

Design and engine use: docs/perception.md#the-simulated-chain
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
