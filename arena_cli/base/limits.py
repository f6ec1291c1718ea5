"""Every bound arena puts on what it reads and what it is asked to do, in one place.

Each limit is far above any real use and far below what would exhaust the machine, so a
hostile or mistyped input gets one clear line instead of a hang, a MemoryError or a traceback.
docs/rules.md lists them for users.
"""

from __future__ import annotations

MIB = 1 << 20
GIB = 1 << 30

# Files read back: maps, baselines, run.json, chunk files, training logs.
MAX_FILE_BYTES = 1 * MIB
MAX_CHUNK_FILE_BYTES = 256 * MIB  # a traced chunk of 100 long matches is a few MB
MAX_LOG_BYTES = 64 * MIB  # a training log (plot-training): 100,000 rows are about 10 MB
MAX_LOG_VALUE = 1e100  # plot-training leaves larger values out: an axis cannot span them
# a tournament's matches.csv read back whole (a report, a league import): a million matches
# are about 90 MB
MAX_MATCHES_CSV_BYTES = 1 * GIB
MAX_YAML_DEPTH = 32  # nesting of mappings and lists; a map file needs 2

# Maps.
MAX_MAP_SIDE = 512  # cells, width or height
MAX_RANGE = 10_000.0  # attack_range and vision_range, in cells
MAX_CELL_SIZE_M = 1_000.0
MAX_STEPS = 100_000  # a match's max_steps (the map's, --max-steps, plot-paths --steps)
# The N x N tables (sight, attack, distance, paths) and their temporaries while being built:
# about 50 bytes per pair of free cells was measured on maps of 620 to 4,668 free cells.
TABLE_BYTES_PER_PAIR = 64
MAX_TABLE_BYTES = 4 * GIB
# The lidar's precomputed wall ranges, while being built: about 16 float64 arrays of one value
# per (free cell, beam) (measured: 930 MB peak for 640 cells x 8,192 beams).
LIDAR_BYTES_PER_CELL_BEAM = 128
MAX_LIDAR_BYTES = 2 * GIB

# Runs.
MAX_ROUNDS = 1_000_000
MAX_MATCHES = 10_000_000  # per round
MAX_TOTAL_MATCHES = 1_000_000_000
MAX_SEED = 2**63 - 1
MAX_WORKERS = 1024
DEFAULT_POLICY_TIMEOUT_S = 60.0  # per call into a policy: creating it, reset, one act
MAX_POLICY_TIMEOUT_S = 86_400.0
MIN_POLICY_TIMEOUT_S = 0.001
MAX_BOOTSTRAP = 100_000  # a tournament's --bootstrap resamples
MAX_SUITE = 10_000  # generated maps in one gen:A..B, or one arena map generate --count

# Training (arena train).
MAX_TRAIN_BYTES = 8 * GIB  # the network with its optimizer state, and the replay buffer
MAX_TRAIN_STEPS = 10**12
MAX_ENVS = 1_000_000
# A network's hidden layers: `--hidden`, a dqn: checkpoint's metadata, an sb3: net_arch.
MAX_HIDDEN_LAYERS = 32
MAX_LAYER_UNITS = 1 << 16


def table_bytes(free_cells: int) -> int:
    """Memory that building an arena's tables takes for a map with this many free cells."""
    return TABLE_BYTES_PER_PAIR * free_cells * free_cells


def max_free_cells() -> int:
    """The largest number of free cells whose tables fit under MAX_TABLE_BYTES."""
    return int((MAX_TABLE_BYTES // TABLE_BYTES_PER_PAIR) ** 0.5)


def gib(n_bytes: float) -> str:
    return f"{n_bytes / GIB:.1f} GiB"
