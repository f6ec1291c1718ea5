"""Generated maps: RoboMaster-like arenas from a seed (`arena map generate`, `--map gen:N`),
and the two fixed suites, one to tune and train on and one that no tuning may touch.

Design: docs/maps.md#generated-maps.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from arena_cli.base.errors import UsageError
from arena_cli.base.limits import MAX_MAP_SIDE, MAX_RANGE, MAX_STEPS, MAX_SUITE, max_free_cells
from arena_cli.world.mapfile import MapSpec, _disconnected_cell, parse_map

# Bumped whenever the same seed and options would draw another map: a map's description
# names the version that drew it, and `gen:N` always means this version's map N.
GENERATOR_VERSION = 1
PREFIX = "gen:"
# The suites (docs/maps.md#the-suites): tune and train only on TRAIN; publish only from TEST.
TEST_SUITE = range(0, 50)
TRAIN_SUITE = range(1000, 2000)
MAX_TRIES = 200  # layouts drawn for one map before its options are called impossible


class Symmetry(StrEnum):
    POINT = "point"  # (c, r) <-> (W-1-c, H-1-r), as the 2019 arena: both teams see one arena
    MIRROR = "mirror"  # (c, r) <-> (W-1-c, r): left against right


class Spawn(StrEnum):
    CORNERS = "corners"  # blue in the top-left corner, red in its symmetric corner
    ANYWHERE = "anywhere"  # every free cell, for both teams, as the paper's runs


class Shape(StrEnum):
    BARS = "bars"  # 1 x K walls, K 3 to 5, either way round (the 2019 arena's)
    BLOCKS = "blocks"  # 2 x 2 to 2 x 4 blocks, either way round (its centre piece)


PIECE_CELLS = 8  # the largest piece's cells: a 2 x 4 block


@dataclass(frozen=True)
class GeneratorOptions:
    """What draws a map besides its seed; the defaults give a 2019-like 32 x 20 arena."""

    width: int = 32
    height: int = 20
    density: float = 0.08  # the share of cells that are walls, at least (icra2019: 0.07)
    shapes: tuple[Shape, ...] = (Shape.BARS, Shape.BLOCKS)
    symmetry: Symmetry = Symmetry.POINT
    spawn: Spawn = Spawn.CORNERS
    attack_range: float = 6.0
    vision_range: float = 32.0
    max_steps: int = 200

    def check(self) -> None:
        """UsageError naming the option of the first value out of its limits."""
        for value in (self.width, self.height):
            if not 8 <= value <= MAX_MAP_SIDE:
                raise UsageError(f"--size must give sides from 8 to {MAX_MAP_SIDE}, got {value}")
        if not 1 <= self.max_steps <= MAX_STEPS:
            raise UsageError(f"--max-steps must be from 1 to {MAX_STEPS:,}, got {self.max_steps}")
        if not 0 <= self.density <= 0.3:
            raise UsageError(f"--density must be from 0 to 0.3, got {self.density:g}")
        ranges = (("--attack-range", self.attack_range), ("--vision-range", self.vision_range))
        for name, value in ranges:
            if not 0 < value <= MAX_RANGE:
                raise UsageError(f"{name} must be over 0 and at most {MAX_RANGE:g}, got {value:g}")
        if not self.shapes:
            raise UsageError("--shapes needs at least one of bars, blocks")
        # walls stop at the first piece (and its twin) that reaches the density
        least_free = self.width * self.height - self.walls() - 2 * PIECE_CELLS
        if least_free > max_free_cells():
            raise UsageError(
                f"--size {self.width}x{self.height} at --density {self.density:g} leaves at least "
                f"{least_free:,} free cells, and a map holds at most {max_free_cells():,}: "
                "give a smaller --size or a higher --density (at most 0.3)"
            )

    def walls(self) -> int:
        """The wall cells a layout lays at least."""
        return int(np.ceil(self.density * self.width * self.height))

    def described(self) -> str:
        shapes = ",".join(s.value for s in self.shapes)
        return (
            f"size {self.width}x{self.height}, density {self.density:g}, shapes {shapes}, "
            f"symmetry {self.symmetry}, spawn {self.spawn}, attack_range {self.attack_range:g}, "
            f"vision_range {self.vision_range:g}, max_steps {self.max_steps}"
        )


DEFAULTS = GeneratorOptions()


def generate(seed: int, options: GeneratorOptions = DEFAULTS) -> bytes:
    """The map file of this seed and these options: the same bytes every time, a map that
    passes every check of the map format (free cells connected, spawn zones of free cells)."""
    options.check()
    if not 0 <= seed < 2**63:
        raise UsageError(f"--seed must be from 0 to 2^63 - 1, got {seed}")
    blue, red = _zones(options)
    if not _apart(blue, red, options.attack_range):
        raise UsageError(
            f"--attack-range {options.attack_range:g} reaches across the spawn corners of a "
            f"{options.width}x{options.height} map: lower it, or give --spawn anywhere"
        )
    for attempt in range(MAX_TRIES):
        rng = np.random.default_rng(np.random.SeedSequence([GENERATOR_VERSION, seed, attempt]))
        walls = _layout(rng, options)
        if walls is not None:
            raw = _file(seed, options, walls)
            parse_map(raw, f"{PREFIX}{seed}")  # a generator fault fails here, not in a match
            return raw
    raise UsageError(
        f"no map with these options in {MAX_TRIES} draws ({options.described()}): "
        "lower --density or enlarge --size"
    )


def generated_spec(seed: int) -> MapSpec:
    return parse_map(generate(seed), f"{PREFIX}{seed}")


_SEED = re.compile(r"gen:([0-9]{1,19})")  # ASCII digits only: \d takes any script's
_RANGE = re.compile(r"gen:([0-9]{1,19})\.\.([0-9]{1,19})")


def generated_seed(name: str) -> int | None:
    """N for a map named `gen:N` (the default options' map of seed N), else None."""
    found = _SEED.fullmatch(name)
    return int(found.group(1)) if found else None


def is_suite(name: str) -> bool:
    return _RANGE.fullmatch(name) is not None


def expand_suites(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Map names with every suite written out, one map a name: `gen:A..B` (both ends
    included) as gen:A, ..., gen:B; a folder as its *.yaml files and a glob (`maps/*.yaml`)
    as the files it matches, each in sorted order; other names as they are."""
    out: list[str] = []
    for name in names:
        found = _RANGE.fullmatch(name)
        if found is None:
            out.extend(_files(name))
        else:
            first, last = int(found.group(1)), int(found.group(2))
            if last < first or last - first + 1 > MAX_SUITE:
                raise UsageError(
                    f"--map {name}: a range gen:A..B needs A <= B and at most {MAX_SUITE:,} maps"
                )
            out.extend(f"{PREFIX}{k}" for k in range(first, last + 1))
        if len(out) > MAX_SUITE:
            raise UsageError(f"--map: over {MAX_SUITE:,} maps in all; give fewer")
    return tuple(out)


def _files(name: str) -> list[str]:
    """A folder's map files, or a glob's matches, or the name itself."""
    import glob
    from pathlib import Path

    if Path(name).is_file():
        return [name]  # a file is itself, even if its name holds a glob's * ? or [
    if Path(name).is_dir():
        found = sorted(
            str(p) for p in Path(name).iterdir() if p.suffix.lower() in (".yaml", ".yml")
        )
        if not found:
            raise UsageError(f"--map {name}: a folder of maps, but it holds no .yaml file")
        return found[: MAX_SUITE + 1]
    if any(c in name for c in "*?["):
        found = sorted(glob.glob(name))
        if not found:
            raise UsageError(f"--map {name}: no file matches")
        return found[: MAX_SUITE + 1]
    return [name]


# -- drawing ----------------------------------------------------------------------------------


def _pieces(rng: np.random.Generator, shapes: tuple[Shape, ...]) -> np.ndarray:
    """One obstacle's wall mask, drawn from the allowed shapes."""
    shape = shapes[int(rng.integers(len(shapes)))]
    if shape is Shape.BARS:
        long, short = int(rng.integers(3, 6)), 1
    else:
        long, short = int(rng.integers(2, 5)), 2
    return np.ones((short, long) if rng.random() < 0.5 else (long, short), dtype=bool)


def _mirror(options: GeneratorOptions, walls: np.ndarray) -> np.ndarray:
    return walls[::-1, ::-1] if options.symmetry is Symmetry.POINT else walls[:, ::-1]


def _zones(options: GeneratorOptions) -> tuple[np.ndarray, np.ndarray]:
    """(blue, red) spawn masks: blue's corner and its symmetric one, each a quarter of the
    shorter side across, far enough apart that no robot can attack across them at spawn."""
    w, h = options.width, options.height
    blue = np.zeros((h, w), dtype=bool)
    if options.spawn is Spawn.CORNERS:
        side = max(2, min(w, h) // 4)
        blue[:side, :side] = True
    return blue, _mirror(options, blue)


def _layout(rng: np.random.Generator, options: GeneratorOptions) -> np.ndarray | None:
    """Walls laid piece by piece, each with its symmetric twin, never on a spawn zone and
    never cutting the free cells apart; None if the density cannot be reached."""
    w, h = options.width, options.height
    blue, red = _zones(options)
    keep = blue | red
    walls = np.zeros((h, w), dtype=bool)
    target = options.walls()
    for _ in range(50 * max(target, 1)):
        if walls.sum() >= target:
            break
        piece = _pieces(rng, options.shapes)
        ph, pw = piece.shape
        if ph > h or pw > w:
            continue
        y, x = int(rng.integers(h - ph + 1)), int(rng.integers(w - pw + 1))
        trial = walls.copy()
        trial[y : y + ph, x : x + pw] |= piece
        trial |= _mirror(options, trial)
        if (trial & keep).any() or _disconnected_cell(~trial) is not None:
            continue
        walls = trial
    return walls if walls.sum() >= target else None


def _apart(blue: np.ndarray, red: np.ndarray, attack_range: float) -> bool:
    """Corner zones farther apart than the attack range: no spawn can hold a 2 vs 1."""
    if not blue.any():
        return True  # anywhere: the engine's draws find a spawn (checked when the map is read)
    # the zones are rectangles: their nearest cells are a corner's or an edge's apart (a
    # table of every pair of cells took gigabytes on a large map)
    (by, bx), (ry, rx) = np.nonzero(blue), np.nonzero(red)
    dx = max(0, int(rx.min() - bx.max()), int(bx.min() - rx.max()))
    dy = max(0, int(ry.min() - by.max()), int(by.min() - ry.max()))
    return bool(np.hypot(dx, dy) > attack_range)


def _file(seed: int, options: GeneratorOptions, walls: np.ndarray) -> bytes:
    """The map file's text, written by hand so that its bytes never depend on a YAML library."""
    blue, red = _zones(options)
    rows = []
    for y in range(options.height):
        row = []
        for x in range(options.width):
            row.append("#" if walls[y, x] else "b" if blue[y, x] else "r" if red[y, x] else ".")
        rows.append("".join(row))
    layout = "".join(f"  {row}\n" for row in rows)
    description = (
        f"Generated by arena map generate (generator {GENERATOR_VERSION}): seed {seed}, "
        f"{options.described()}."
    )
    return (
        f"name: gen-{seed}\n"
        f"description: >-\n  {description}\n"
        f"cell_size_m: 0.25\n"
        f"attack_range: {_yaml_float(options.attack_range)}\n"
        f"vision_range: {_yaml_float(options.vision_range)}\n"
        f"max_steps: {options.max_steps}\n"
        f"layout: |\n{layout}"
    ).encode("ascii")


def _yaml_float(x: float) -> str:
    """A float as YAML reads a float back: `1.0e-05`, never `1e-05`, which it reads as text."""
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def options_from(
    size: str,
    density: float,
    shapes: str,
    symmetry: str,
    spawn: str,
    attack_range: float,
    vision_range: float,
    max_steps: int,
) -> GeneratorOptions:
    """Checked options from the command line's text; UsageError names the option."""
    found = re.fullmatch(r"(\d{1,4})x(\d{1,4})", size.strip().lower())
    if found is None:
        raise UsageError(f"--size must be WIDTHxHEIGHT such as 32x20, got {size!r}")
    named = []
    for text in (t.strip() for t in shapes.split(",")):
        if text not in {s.value for s in Shape}:
            raise UsageError(f"--shapes takes bars, blocks or both, got {text!r}")
        named.append(Shape(text))
    for option, value, kind in (("--symmetry", symmetry, Symmetry), ("--spawn", spawn, Spawn)):
        if value not in {k.value for k in kind}:
            choices = ", ".join(k.value for k in kind)
            raise UsageError(f"{option} must be one of {choices}, got {value!r}")
    options = GeneratorOptions(
        int(found.group(1)),
        int(found.group(2)),
        density,
        # in the order given: it draws the pieces, so it is one of the options the map's
        # description records (putting them in one order would change maps made before)
        tuple(dict.fromkeys(named)),
        Symmetry(symmetry),
        Spawn(spawn),
        attack_range,
        vision_range,
        max_steps,
    )
    options.check()
    return options
