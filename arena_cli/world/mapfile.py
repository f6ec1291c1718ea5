"""Map files (docs/rules.md, "Maps"): finding, loading and validating them; the shipped maps.

`parse_map` runs one check after another; each check raises MapError with one line that
names the file and, where there is one, the line and column.
"""

from __future__ import annotations

import hashlib
import re
import warnings
from collections import deque
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from arena_cli.base import safeyaml
from arena_cli.base.errors import ArenaWarning, MapError, UnknownMapError
from arena_cli.base.limits import (
    MAX_CELL_SIZE_M,
    MAX_FILE_BYTES,
    MAX_MAP_SIDE,
    MAX_RANGE,
    MAX_SEED,
    MAX_STEPS,
    gib,
    max_free_cells,
    table_bytes,
)
from arena_cli.base.readonly import read_only
from arena_cli.world.lidar_options import Overrides, check_overrides

DEFAULT_MAP = "icra2019"
KNOWN_KEYS = (
    "name",
    "description",
    "cell_size_m",
    "attack_range",
    "vision_range",
    "max_steps",
    "lidar",
    "layout",
)
NAME_RE = re.compile(r"[a-z0-9_-]+")


def valid_name(name: object) -> bool:
    """A map name as a map file may give it: [a-z0-9_-]+, at most 64 characters (it names
    files: a replay's, a suite's per-map figures)."""
    return isinstance(name, str) and bool(NAME_RE.fullmatch(name)) and len(name) <= 64


LAYOUT_CHARS = ".#br"


@dataclass(frozen=True)
class MapSpec:
    """A validated map file. `walls[y, x]` is True on wall cells (a read-only array)."""

    name: str
    description: str
    cell_size_m: float
    attack_range: float
    vision_range: float
    max_steps: int
    walls: np.ndarray
    blue_spawn: np.ndarray  # (k, 2) int (x, y) cells blue may spawn on
    red_spawn: np.ndarray
    source: str  # the path the file was read from, as given (for messages)
    sha256: str  # of the file's bytes: the map's content hash
    lidar: Overrides = ()  # the file's `lidar:` settings, then any `--lidar` laid over them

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
    """A shipped map's name, or a path to a map file.

    A shipped name always means the shipped map, even when a file of that name lies in the
    working directory (a warning says how to choose the file: `./NAME`).
    """
    shipped = shipped_maps()
    if name_or_path in shipped:
        if Path(name_or_path).exists():
            warnings.warn(
                f"--map {name_or_path}: using the shipped map {name_or_path}; "
                f"write ./{name_or_path} for the file in this folder",
                ArenaWarning,
                stacklevel=2,
            )
        return shipped[name_or_path]
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.exists():
        raise UnknownMapError(f"map {name_or_path} is not a file")
    if path.suffix in {".yaml", ".yml"} or "/" in name_or_path:
        raise UnknownMapError(f"map file {name_or_path} not found")
    raise UnknownMapError(
        f"unknown map {name_or_path!r}: give a file path or one of {', '.join(shipped)}"
    )


def read_map_bytes(path: Path) -> bytes:
    """The file's bytes, refusing one over the size limit before reading it whole."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise MapError(f"{path}: cannot read map file ({exc.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise MapError(f"{path}: over {MAX_FILE_BYTES:,} bytes, too large for a map file")
    return raw


def load_map(name_or_path: str | Path) -> MapSpec:
    """Load and validate a map; every violation raises MapError with one line."""
    raw, where, _ = map_bytes(str(name_or_path))
    return parse_map(raw, where)


def map_bytes(name_or_path: str) -> tuple[bytes, str, str]:
    """(the map file's bytes, how messages name it, where to find it again): a shipped map's
    name, a file, or `gen:N` (the generated map of seed N, made here: it has no file)."""
    from arena_cli.world.generate import PREFIX, generate, generated_seed, is_suite

    if is_suite(name_or_path):
        raise UnknownMapError(
            f"map {name_or_path} is a suite of generated maps, not one map: arena run, "
            "tournament, duel, check, plot-paths and league create take a suite (--map "
            "gen:A..B); this command takes one (gen:N)"
        )
    seed = generated_seed(name_or_path)
    if seed is not None and seed <= MAX_SEED:
        return generate(seed), name_or_path, name_or_path
    if name_or_path.startswith(PREFIX) and not Path(name_or_path).exists():
        raise UnknownMapError(
            f"unknown map {name_or_path[:40]!r}: a generated map is gen:N, N a seed from 0 to "
            "2^63 - 1, and a suite of them gen:A..B"
        )
    path = resolve_map(name_or_path)
    return read_map_bytes(path), shown(path, name_or_path), str(path.resolve())


def shown(path: Path, given: str) -> str:
    """How messages name a map file: as the user wrote it (`./icra2019` is not the shipped
    `icra2019`, though pathlib prints both alike)."""
    return given if Path(given) == path and not path.is_absolute() else str(path)


def parse_map(raw: bytes, source: str) -> MapSpec:
    """Validate a map file's bytes (rules section "Maps") and return the map."""
    doc = _Document.read(raw, source)
    doc.check_keys()
    name = doc.check_name()
    description = doc.check_description()
    numbers = {
        "attack_range": doc.number("attack_range", 6.0, MAX_RANGE),
        "vision_range": doc.number("vision_range", 32.0, MAX_RANGE),
        "max_steps": int(doc.number("max_steps", 200, MAX_STEPS, integer=True)),
        "cell_size_m": doc.number("cell_size_m", 0.25, MAX_CELL_SIZE_M),
    }
    lidar = doc.check_lidar()
    rows = doc.layout_rows()
    walls, blue_mask, red_mask = doc.check_cells(rows)
    doc.check_size(walls)
    _check_spawn_zones(source, walls, blue_mask, red_mask)
    doc.check_connected(walls)
    return MapSpec(
        name=name,
        description=description,
        walls=read_only(walls),
        blue_spawn=read_only(_cells(blue_mask)),
        red_spawn=read_only(_cells(red_mask)),
        source=source,
        sha256=hashlib.sha256(raw).hexdigest(),
        lidar=lidar,
        **numbers,
    )


@dataclass
class _Document:
    """A map file being checked: its mapping and its text lines, for error positions."""

    data: dict[str, Any]
    lines: list[str]
    where: str

    @classmethod
    def read(cls, raw: bytes, where: str) -> _Document:
        try:
            data = safeyaml.load(raw)
        except safeyaml.YamlRefused as exc:
            raise MapError(f"{where}{exc.at}: {exc}") from None
        if not isinstance(data, dict):
            raise MapError(f"{where}: a map file must be a YAML mapping with name and layout keys")
        return cls(data, raw.decode("utf-8").splitlines(), where)

    def key_at(self, key: str) -> str:
        for i, line in enumerate(self.lines):
            if re.match(rf"{re.escape(key)}\s*:", line):
                return f"{self.where}:{i + 1}:1"
        return self.where

    def check_keys(self) -> None:
        unknown = sorted(k for k in map(str, self.data) if k not in KNOWN_KEYS)
        if unknown:
            key = unknown[0]
            raise MapError(
                f"{self.key_at(key)}: unknown key {_short(key)} "
                f"(known keys: {', '.join(sorted(KNOWN_KEYS))})"
            )
        for key in ("name", "layout"):
            if key not in self.data:
                raise MapError(f"{self.where}: missing required key {key!r}")

    def check_name(self) -> str:
        name = self.data["name"]
        if not valid_name(name):
            raise MapError(
                f"{self.key_at('name')}: name {_short(name)} must match "
                "[a-z0-9_-]+ (at most 64 characters)"
            )
        return name

    def check_description(self) -> str:
        text = self.data.get("description", "")
        if text is None:
            return ""
        if isinstance(text, bool) or not isinstance(text, str | int | float):
            raise MapError(
                f"{self.key_at('description')}: description must be text, "
                f"got a {type(text).__name__}"
            )
        return str(text)

    def number(self, key: str, default: float, limit: float, integer: bool = False) -> float:
        """A positive number (an integer if asked) no larger than `limit`."""
        value = self.data.get(key, default)
        kind = "a positive integer" if integer else "a positive number"
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if ok and isinstance(value, float):
            ok = bool(np.isfinite(value)) and (not integer or value.is_integer())
        if not ok or not 0 < value <= limit:
            raise MapError(
                f"{self.key_at(key)}: {key} must be {kind} no larger than "
                f"{limit:,g}, got {_short(value)}"
            )
        return float(value)

    def check_lidar(self) -> Overrides:
        section = self.data.get("lidar")
        if section is None:
            return ()
        if not isinstance(section, dict):
            raise MapError(
                f"{self.key_at('lidar')}: lidar must be a mapping of settings, e.g. "
                "'lidar: {beams: 400, dropout: 0.05}'"
            )
        try:
            return check_overrides(section)
        except ValueError as exc:
            raise MapError(f"{self.key_at('lidar')}: {exc}") from None

    def layout_rows(self) -> list[str]:
        layout = self.data["layout"]
        if not isinstance(layout, str) or not layout.strip():
            raise MapError(f"{self.key_at('layout')}: layout must be a block of text lines")
        rows = layout.splitlines()
        while rows and not rows[-1].strip():
            rows.pop()
        if len(rows) > MAX_MAP_SIDE or max(map(len, rows)) > MAX_MAP_SIDE:
            raise MapError(
                f"{self.key_at('layout')}: the layout is {max(map(len, rows))} x "
                f"{len(rows)} cells; at most {MAX_MAP_SIDE} x {MAX_MAP_SIDE}"
            )
        return rows

    def cell_at(self, row: int, col: int) -> str:
        """file:line:col of a layout character (the file when the layout is not a block)."""
        first = _layout_first_line(self.lines)
        if not first:
            return self.where
        line_no = first + row
        line = self.lines[line_no - 1] if 0 < line_no <= len(self.lines) else ""
        return f"{self.where}:{line_no}:{col + 1 + len(line) - len(line.lstrip(' '))}"

    def check_cells(self, rows: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows of one length and known characters: (walls, blue spawn, red spawn) masks."""
        width = len(rows[0])
        for r, row in enumerate(rows):
            if not row:
                raise MapError(
                    f"{self.cell_at(r, 0)}: layout row {r} is empty; every row is a line of . # b r"
                )
            if len(row) != width:
                raise MapError(
                    f"{self.cell_at(r, 0)}: layout row {r} has {len(row)} "
                    f"characters, row 0 has {width}; all rows must be the same "
                    "length"
                )
            bad = next((c for c, ch in enumerate(row) if ch not in LAYOUT_CHARS), None)
            if bad is not None:
                raise MapError(
                    f"{self.cell_at(r, bad)}: unknown layout character "
                    f"{row[bad]!r} at column {bad}, row {r} (use . free, # wall, "
                    "b blue spawn, r red spawn)"
                )
        grid = np.frombuffer("".join(rows).encode("ascii"), dtype="S1").reshape(len(rows), width)
        walls = grid == b"#"
        blue, red = grid == b"b", grid == b"r"
        if not blue.any() and not red.any():
            blue = red = ~walls
        return walls, blue, red

    def check_size(self, walls: np.ndarray) -> None:
        free = int((~walls).sum())
        if free < 4:
            raise MapError(f"{self.where}: only {free} free cells; a map needs at least 4")
        if free > max_free_cells():
            raise MapError(
                f"{self.where}: {free:,} free cells; the arena's tables would need "
                f"about {gib(table_bytes(free))}, over the {gib(table_bytes(max_free_cells()))} "
                f"limit (at most {max_free_cells():,} free cells)"
            )

    def check_connected(self, walls: np.ndarray) -> None:
        stray = _disconnected_cell(~walls)
        if stray is not None:
            x, y = stray
            raise MapError(
                f"{self.cell_at(y, x)}: free cell ({x}, {y}) is cut off from the "
                "rest; free cells must form one 4-connected region"
            )


def _check_spawn_zones(where: str, walls: np.ndarray, blue: np.ndarray, red: np.ndarray) -> None:
    for team, mask in (("blue", blue), ("red", red)):
        if mask.sum() < 2:
            raise MapError(
                f"{where}: the {team} spawn zone has {int(mask.sum())} cells; it needs at least 2 "
                f"(mark them {team[0]!r}, or mark no spawn cells to spawn anywhere)"
            )


def _short(value: Any) -> str:
    """repr of a value a user wrote, cut to one short line (it may be huge or hostile)."""
    text = (
        repr(value) if isinstance(value, str | int | float | bool | None) else type(value).__name__
    )
    text = " ".join(text.split())
    return text if len(text) <= 60 else text[:57] + "..."


def _cells(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)  # row-major order: a stable, documented cell order
    return np.stack([xs, ys], axis=1).astype(np.int64)


def _layout_first_line(lines: list[str]) -> int:
    """1-based file line of the layout's first row, for error positions (0 if unknown)."""
    for i, line in enumerate(lines):
        if re.match(r"layout\s*:\s*[|>][-+0-9]*\s*$", line):
            return i + 2
    return 0


def _disconnected_cell(free: np.ndarray) -> tuple[int, int] | None:
    """The first free cell (row-major) outside the region of the first free cell, if any."""
    # A breadth-first flood fill over the flattened grid, in plain Python: linear in the free
    # cells (check_size has bounded them by then), and it keeps scipy out of every map load.
    h, w = free.shape
    flat = free.ravel().tolist()
    try:
        start = flat.index(True)
    except ValueError:  # no free cell at all
        return None
    reached = bytearray(h * w)
    reached[start] = 1
    queue = deque([start])
    while queue:
        i = queue.popleft()
        x = i % w
        # 4-neighbours: up and down (off the grid fall outside 0..h*w-1), left, right
        for j in (i - w, i + w, i - 1 if x > 0 else -1, i + 1 if x < w - 1 else -1):
            if 0 <= j < h * w and flat[j] and not reached[j]:
                reached[j] = 1
                queue.append(j)
    stray = np.flatnonzero(free.ravel() & ~np.frombuffer(reached, dtype=bool))
    if not len(stray):
        return None
    y, x = divmod(int(stray[0]), w)
    return x, y
