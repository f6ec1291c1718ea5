"""The lidar settings a user may change: in a map file's `lidar:` section or with `--lidar`.

Both take the same names and limits (docs/rules.md section 5); the command line's values are
laid over the map file's, which are laid over the defaults (`LidarSettings.for_map`). This
module holds only the names and their checks, so reading a map does not import the sensing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from arena_cli.base.limits import LIDAR_BYTES_PER_CELL_BEAM, MAX_LIDAR_BYTES, MAX_RANGE, gib

#: A sorted tuple of (name, value): hashable, so arenas and tables can be cached by it.
Overrides = tuple[tuple[str, float | int], ...]


@dataclass(frozen=True)
class Tunable:
    field: str  # the `LidarSettings` field it sets
    integer: bool
    low: float
    high: float
    low_open: bool  # the lower bound itself is not allowed
    high_open: bool


#: Each setting and its limits; docs/rules.md section 5 says what each means and its default.
TUNABLES: dict[str, Tunable] = {
    "beams": Tunable("beams", True, 8, 8192, False, False),
    "range": Tunable("max_range", False, 0, MAX_RANGE, True, False),  # cells
    # under a cell, so a disc never covers a neighbouring cell's centre, where a lidar sits
    "robot_radius": Tunable("robot_radius", False, 0, 1, True, True),  # cells
    "noise_scale": Tunable("noise_scale", False, 0, 10, False, False),
    "dropout": Tunable("dropout", False, 0, 1, False, True),
}

EXAMPLE = "beams=400,dropout=0.05"


def check_overrides(values: Mapping[Any, Any]) -> Overrides:
    """Known names and numbers within their limits, or ValueError with one line."""
    found = []
    for name, value in values.items():
        tunable = TUNABLES.get(name) if isinstance(name, str) else None
        if tunable is None:
            raise ValueError(
                f"unknown lidar setting {str(name)[:40]!r} (known: {', '.join(TUNABLES)})"
            )
        found.append((name, _checked(name, tunable, value)))
    return tuple(sorted(found))


def _checked(name: str, t: Tunable, value: Any) -> float | int:
    kind = "an integer" if t.integer else "a number"
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and isinstance(value, float):
        ok = math.isfinite(value) and (not t.integer or value.is_integer())
    if ok:
        too_low = value <= t.low if t.low_open else value < t.low
        too_high = value >= t.high if t.high_open else value > t.high
        ok = not (too_low or too_high)
    if not ok:
        low = f"{'over' if t.low_open else 'at least'} {t.low:g}"
        high = f"{'under' if t.high_open else 'at most'} {t.high:g}"
        shown = repr(value) if len(repr(value)) <= 40 else f"a {type(value).__name__}"
        raise ValueError(f"lidar {name} must be {kind}, {low} and {high}; got {shown}")
    return int(value) if t.integer else float(value)


#: The RPLIDAR A3 datasheet's minimum operating range (metres): a `range` must reach past it.
A3_MIN_RANGE_M = 0.2
#: The datasheet's 1600 samples a turn, halved (every second sample): 0.45 degrees. It is at
#: the engine's budget (about 5 ms for the 400 scans of a 100-match step, measured with
#: scripts/bench_sensing.py); the full 1600 costs about 40 % more, 400 beams about 20 % less
#: but one robot then finds 70 % instead of 88 % of the enemies beyond 6 m (24 cells).
DEFAULT_BEAMS = 800


def check_for_map(overrides: Overrides, free_cells: int, cell_size_m: float) -> None:
    """Settings that fit this map: a range past the minimum range, and tables within memory
    (ValueError with one line)."""
    values = dict(overrides)
    low = A3_MIN_RANGE_M / cell_size_m
    if "range" in values and values["range"] <= low:
        raise ValueError(
            f"lidar range {values['range']:g} cells is within the lidar's minimum range "
            f"({A3_MIN_RANGE_M:g} m, {low:g} cells at this map's cell size): it would see nothing"
        )
    need = LIDAR_BYTES_PER_CELL_BEAM * free_cells * int(values.get("beams", DEFAULT_BEAMS))
    if need > MAX_LIDAR_BYTES:
        raise ValueError(
            f"lidar beams {values.get('beams', DEFAULT_BEAMS)} on {free_cells:,} free cells "
            f"would need about {gib(need)} for the wall ranges, over the "
            f"{gib(MAX_LIDAR_BYTES)} limit: use fewer beams"
        )


def parse_option(text: str) -> Overrides:
    """`--lidar` text, NAME=VALUE pairs split by commas (an empty text changes nothing)."""
    values: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, sep, raw = part.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--lidar takes NAME=VALUE pairs, e.g. {EXAMPLE}; got {part[:40]!r}")
        if name not in TUNABLES:
            check_overrides({name: 0})  # the unknown-name message
        if name in values:
            raise ValueError(f"--lidar sets {name} twice")
        try:
            values[name] = float(raw) if not raw.strip().lstrip("+-").isdigit() else int(raw)
        except ValueError:
            raise ValueError(f"--lidar {name} must be a number, got {raw.strip()[:40]!r}") from None
    return check_overrides(values)


def show(overrides: Overrides) -> str:
    """The canonical `--lidar` text of overrides (what run.json records)."""
    return ",".join(f"{name}={value!r}" for name, value in overrides)


def merged(base: Overrides, top: Overrides) -> Overrides:
    """`top`'s values over `base`'s."""
    return tuple(sorted({**dict(base), **dict(top)}.items()))
