"""Map files (SPEC section 1): loading, validation, and the shipped maps."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from arena_cli.errors import MapError, UnknownMapError

DEFAULT_MAP = "icra2019"
KNOWN_KEYS = {
    "name",
    "description",
    "cell_size_m",
    "attack_range",
    "vision_range",
    "max_steps",
    "layout",
}
NAME_RE = re.compile(r"[a-z0-9_-]+")
LAYOUT_CHARS = ".#br"


@dataclass(frozen=True)
class MapSpec:
    """A validated map file. `walls[y, x]` is True on wall cells."""

    name: str
    description: str
    cell_size_m: float
    attack_range: float
    vision_range: float
    max_steps: int
    walls: np.ndarray
    blue_spawn: np.ndarray  # (k, 2) int (x, y) cells blue may spawn on
    red_spawn: np.ndarray
    source: str  # the file's path, or "<shipped>/name.yaml"
    sha256: str  # of the file's bytes: the map's content hash

    @property
    def width(self) -> int:
        return int(self.walls.shape[1])

    @property
    def height(self) -> int:
        return int(self.walls.shape[0])

    @property
    def free_cells(self) -> int:
        return int((~self.walls).sum())

    @property
    def spawn_rule(self) -> str:
        if len(self.blue_spawn) == self.free_cells and len(self.red_spawn) == self.free_cells:
            return "anywhere"
        return f"zones (blue {len(self.blue_spawn)}, red {len(self.red_spawn)} cells)"


def shipped_maps() -> dict[str, Path]:
    """Names of the shipped maps and their files inside the installed package."""
    root = resources.files("arena_cli.maps")
    found = {}
    for entry in root.iterdir():
        if entry.name.endswith(".yaml"):
            found[entry.name[: -len(".yaml")]] = Path(str(entry))
    return dict(sorted(found.items()))


def resolve_map(name_or_path: str) -> Path:
    """A shipped map's name or a path to a map file."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = shipped_maps()
    if name_or_path in shipped:
        return shipped[name_or_path]
    if path.suffix in {".yaml", ".yml"} or "/" in name_or_path:
        raise UnknownMapError(f"map file {name_or_path} not found")
    raise UnknownMapError(
        f"unknown map {name_or_path!r}: give a file path or one of {', '.join(shipped)}"
    )


def load_map(name_or_path: str | Path) -> MapSpec:
    """Load and validate a map; every violation raises MapError with one line."""
    path = resolve_map(str(name_or_path))
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise MapError(f"{path}: cannot read map file ({exc.strerror})") from None
    return parse_map(raw, str(path))


def parse_map(raw: bytes, source: str) -> MapSpec:
    where = source
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise MapError(f"{where}: not UTF-8 text, so not a map file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise MapError(f"{where}{at}: not valid YAML ({problem})") from None
    if not isinstance(data, dict):
        raise MapError(f"{where}: a map file must be a YAML mapping with name and layout keys")
    lines = text.splitlines()

    def key_line(key: str) -> str:
        for i, line in enumerate(lines):
            if re.match(rf"{re.escape(str(key))}\s*:", line):
                return f":{i + 1}:1"
        return ""

    unknown = sorted(set(map(str, data)) - KNOWN_KEYS)
    if unknown:
        k = unknown[0]
        raise MapError(
            f"{where}{key_line(k)}: unknown key {k!r} (known keys: {', '.join(sorted(KNOWN_KEYS))})"
        )
    for key in ("name", "layout"):
        if key not in data:
            raise MapError(f"{where}: missing required key {key!r}")
    name = data["name"]
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise MapError(f"{where}{key_line('name')}: name {name!r} must match [a-z0-9_-]+")
    description = data.get("description", "")
    if description is None:
        description = ""
    description = str(description)

    def number(key: str, default: float, integer: bool = False) -> float:
        value = data.get(key, default)
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if integer:
            ok = ok and float(value).is_integer()
        if not ok or not np.isfinite(value) or value <= 0:
            kind = "a positive integer" if integer else "a positive number"
            raise MapError(f"{where}{key_line(key)}: {key} must be {kind}, got {value!r}")
        return int(value) if integer else float(value)

    attack_range = number("attack_range", 6.0)
    vision_range = number("vision_range", 32.0)
    max_steps = number("max_steps", 200, integer=True)
    cell_size = number("cell_size_m", 0.25)

    layout = data["layout"]
    if not isinstance(layout, str) or not layout.strip():
        raise MapError(f"{where}{key_line('layout')}: layout must be a block of text lines")
    rows = layout.splitlines()
    while rows and not rows[-1].strip():
        rows.pop()
    first = _layout_first_line(lines)

    def at(r: int, c: int) -> str:
        return f"{where}:{first + r}:{c + 1 + _indent(lines, first + r)}" if first else where

    width = len(rows[0])
    for r, row in enumerate(rows):
        if not row:
            raise MapError(f"{at(r, 0)}: layout row {r} is empty; every row is a line of . # b r")
        if len(row) != width:
            raise MapError(
                f"{at(r, 0)}: layout row {r} has {len(row)} characters, row 0 has {width}; "
                "all rows must be the same length"
            )
        for c, ch in enumerate(row):
            if ch not in LAYOUT_CHARS:
                raise MapError(
                    f"{at(r, c)}: unknown layout character {ch!r} at column {c}, row {r} "
                    "(use . free, # wall, b blue spawn, r red spawn)"
                )
    grid = np.array([list(row) for row in rows])
    walls = grid == "#"
    free = ~walls
    if free.sum() < 4:
        raise MapError(f"{where}: only {int(free.sum())} free cells; a map needs at least 4")
    blue_mask, red_mask = grid == "b", grid == "r"
    if not blue_mask.any() and not red_mask.any():
        blue_mask = red_mask = free
    for team, mask in (("blue", blue_mask), ("red", red_mask)):
        if mask.sum() < 2:
            raise MapError(
                f"{where}: the {team} spawn zone has {int(mask.sum())} cells; it needs at least 2 "
                f"(mark them {team[0]!r}, or mark no spawn cells to spawn anywhere)"
            )
    stray = _disconnected_cell(free)
    if stray is not None:
        x, y = stray
        raise MapError(
            f"{at(y, x)}: free cell ({x}, {y}) is cut off from the rest; free cells must form one "
            "4-connected region"
        )
    return MapSpec(
        name=name,
        description=description,
        cell_size_m=cell_size,
        attack_range=attack_range,
        vision_range=vision_range,
        max_steps=max_steps,
        walls=walls,
        blue_spawn=_cells(blue_mask),
        red_spawn=_cells(red_mask),
        source=source,
        sha256=hashlib.sha256(raw).hexdigest(),
    )


def _cells(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)  # row-major order: a stable, documented cell order
    return np.stack([xs, ys], axis=1).astype(np.int64)


def _layout_first_line(lines: list[str]) -> int:
    """1-based file line of the layout's first row, for error positions (0 if unknown)."""
    for i, line in enumerate(lines):
        if re.match(r"layout\s*:\s*[|>][-+0-9]*\s*$", line):
            return i + 2
    return 0


def _indent(lines: list[str], line_no: int) -> int:
    if 0 < line_no <= len(lines):
        line = lines[line_no - 1]
        return len(line) - len(line.lstrip(" "))
    return 0


def _disconnected_cell(free: np.ndarray) -> tuple[int, int] | None:
    """The first free cell (row-major) outside the region of the first free cell, if any."""
    from scipy.ndimage import label

    labels, count = label(free)  # the default structure is 4-connectivity
    if count <= 1:
        return None
    first = labels[free][0]
    ys, xs = np.nonzero(free & (labels != first))
    return int(xs[0]), int(ys[0])
