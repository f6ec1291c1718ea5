"""Watching a match: an animated GIF, and a self-contained HTML replay player.

Both show the same picture, drawn from the same facts (computed here, once, from the arena's
attack table): walls, both teams' robots (robot 1 a disc, robot 2 a rounded square, each with
its number), each robot's trail so far (robot 1 solid, robot 2 dashed), a line for every robot
that attacks an enemy, the 2 vs 1 on the frame where it happens (the match's last), and a
caption: the match, the two policies, the step, and the outcome on the final frame.

The player follows the pattern Kaggle's environments use for their replays: an HTML template
(assets/player.html), the matches embedded as JSON, and a small JavaScript renderer
(assets/player.js) inlined into the page. Nothing is ever loaded from the network.

Pillow and the fonts are imported inside the functions, so that importing this module (and so
the CLI) stays cheap.
"""

from __future__ import annotations

import hashlib
import html
import io
import json
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from arena_cli.base import atomic
from arena_cli.world.arena import Arena

if TYPE_CHECKING:
    from PIL import Image as PILImage
    from PIL import ImageFont

OUTCOMES = ("blue", "red", "draw", "timeout")
ROBOTS = ("blue 1", "blue 2", "red 1", "red 2")  # the engine's robot order
TEAM_OF = ("blue", "blue", "red", "red")
ENEMIES = {"blue": (2, 3), "red": (0, 1)}
MATES = {"blue": (0, 1), "red": (2, 3)}

# One palette for the GIF, the player (it is embedded in the page) and the report's figures.
# The team colours are plots.py's.
STYLE: dict[str, str] = {
    "page": "#ffffff",
    "floor": "#f6f6f3",
    "gridline": "#e2e2dc",
    "wall": "#4a5059",
    "wall_edge": "#353a41",
    "border": "#9a9a92",
    "blue": "#1f4fd6",
    "red": "#d62728",
    "trail_blue1": "#7f9bea",
    "trail_blue2": "#5fb7e8",
    "trail_red1": "#ec8a8a",
    "trail_red2": "#f2a35e",
    "attack": "#7a7a7a",
    "label": "#ffffff",
    "text": "#222222",
    "muted": "#666666",
}
TRAILS = ("trail_blue1", "trail_blue2", "trail_red1", "trail_red2")

# Geometry, in cell units where it scales with the cell (shared with player.js via the JSON).
GEOMETRY: dict[str, float] = {
    "pad": 12,  # pixels around the grid
    "robot_radius": 0.44,
    "trail_width": 0.16,
    "attack_width": 0.06,
    "catch_width": 0.16,
    "ring_radius": 0.72,
    "ring_width": 0.12,
    "spawn_radius": 0.16,
}
SUPERSAMPLE = 2  # the GIF is drawn at twice the size and reduced: smooth edges, cheaply
CAPTION_LINE = 19  # pixels per caption line in the GIF


@dataclass(frozen=True, eq=False)  # eq=False: arrays have no single truth value
class ReplayMatch:
    """One match to watch: its positions and what to call it.

    `positions` is (steps + 1, 4, 2) int (x, y), spawn first, robots blue1, blue2, red1, red2
    (what `BatchResult.positions` and a trace.jsonl line hold). `outcome` is the engine's.
    """

    positions: np.ndarray
    outcome: str
    blue: str  # the blue policy's spec
    red: str
    title: str = ""  # e.g. "icra2019 · round 0 · match 3 · seed 123"

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.int64)
        if pos.ndim != 3 or pos.shape[1:] != (4, 2) or len(pos) == 0:
            raise ValueError(
                f"positions must have shape (steps + 1, 4, 2), got {np.shape(self.positions)}"
            )
        if self.outcome not in OUTCOMES:
            raise ValueError(f"outcome must be one of {', '.join(OUTCOMES)}, got {self.outcome!r}")
        object.__setattr__(self, "positions", pos)

    @property
    def steps(self) -> int:
        return len(self.positions) - 1

    @classmethod
    def from_trace(
        cls, entry: Mapping[str, Any], blue: str, red: str, *, map_name: str = ""
    ) -> ReplayMatch:
        """A match from one parsed trace.jsonl line (round, match, seed, outcome, positions)."""
        parts = [map_name] if map_name else []
        for key in ("round", "match", "seed"):
            if key in entry:
                parts.append(f"{key} {entry[key]}")
        return cls(entry["positions"], entry["outcome"], blue, red, " · ".join(parts))


@dataclass(frozen=True)
class Catch:
    """A 2 vs 1: both robots of `team` attack the enemy robot `target` (index 0-3)."""

    team: str
    target: int

    @property
    def attackers(self) -> tuple[int, int]:
        return MATES[self.team]


@dataclass(frozen=True, eq=False)
class MatchFacts:
    """What each frame shows besides positions, from the arena's attack table."""

    attacks: np.ndarray  # (steps + 1, 4, 4) bool: [t, i, j] robot i attacks enemy robot j
    catches: tuple[tuple[Catch, ...], ...]  # per frame: every 2 vs 1 that holds there

    def attack_pairs(self, step: int) -> list[tuple[int, int]]:
        """(blue robot, red robot) pairs joined by an attack line (either way) at `step`."""
        a = self.attacks[step]
        return [(i, j) for i in (0, 1) for j in (2, 3) if a[i, j] or a[j, i]]


def match_facts(arena: Arena, match: ReplayMatch) -> MatchFacts:
    """Attacks and 2 vs 1s of every frame; checks that every position is a free cell."""
    pos = match.positions
    xs, ys = pos[..., 0], pos[..., 1]
    inside = (xs >= 0) & (xs < arena.width) & (ys >= 0) & (ys < arena.height)
    free = np.zeros_like(inside)
    free[inside] = ~arena.spec.walls[ys[inside], xs[inside]]
    if not free.all():
        t, robot = (int(v) for v in np.argwhere(~free)[0])
        where = "a wall" if inside[t, robot] else f"outside the {arena.width}x{arena.height} map"
        raise ValueError(
            f"{ROBOTS[robot]} at step {t} is at {tuple(pos[t, robot].tolist())}, {where} "
            f"of {arena.spec.name}: these positions are not from this map"
        )
    ids = arena.ids(pos)  # (T + 1, 4)
    attacks = arena.attack[ids[:, :, None], ids[:, None, :]]
    attacks &= np.array([[TEAM_OF[i] != TEAM_OF[j] for j in range(4)] for i in range(4)])
    catches = []
    for a in attacks:
        found = []
        for team in ("blue", "red"):
            r1, r2 = MATES[team]
            found += [Catch(team, e) for e in ENEMIES[team] if a[r1, e] and a[r2, e]]
        catches.append(tuple(found))
    return MatchFacts(attacks, tuple(catches))


def outcome_text(match: ReplayMatch, facts: MatchFacts) -> str:
    """The final frame's verdict, e.g. "blue wins: 2 vs 1 on red 2"."""
    final = facts.catches[-1]

    def on(team: str) -> str:
        caught = [ROBOTS[c.target] for c in final if c.team == team]
        return f"{team} 2 vs 1 on {' and '.join(caught)}" if caught else f"{team} 2 vs 1"

    if match.outcome == "blue":
        return f"blue wins: {on('blue').removeprefix('blue ')}"
    if match.outcome == "red":
        return f"red wins: {on('red').removeprefix('red ')}"
    if match.outcome == "draw":
        return f"draw: {on('blue')}, {on('red')}"
    return f"timeout: no 2 vs 1 in {match.steps} steps"


def caption_lines(match: ReplayMatch, facts: MatchFacts, step: int) -> tuple[str, str, str]:
    """(title, "blue: A  vs  red: B", status) for a frame; the player shows the same text."""
    status = f"step {step} / {match.steps}"
    if step == match.steps:
        status += f" · {outcome_text(match, facts)}"
    return match.title, f"blue: {match.blue}  vs  red: {match.red}", status


@dataclass(frozen=True)
class GifInfo:
    """What write_gif made, with the geometry needed to find a cell's pixels in a frame."""

    path: Path
    frames: int
    width: int
    height: int
    cell_px: int
    pad: int
    seconds: float  # wall time spent rendering and encoding
    captions: tuple[tuple[str, ...], ...] = field(repr=False)  # per frame: its caption lines
    status_box: tuple[int, int, int, int] = (0, 0, 0, 0)  # (x0, y0, x1, y1) of the status line

    def cell_centre(self, x: int, y: int) -> tuple[int, int]:
        """The pixel at the centre of cell (x, y) in every frame."""
        return (self.pad + int((x + 0.5) * self.cell_px), self.pad + int((y + 0.5) * self.cell_px))


def default_cell_px(arena: Arena) -> int:
    """A cell size that makes the grid about 720 pixels wide (icra2019: 22 px a cell)."""
    cell = max(12, min(48, round(720 / arena.width)))
    return max(6, min(cell, 640 // arena.height))


def render_frame(
    arena: Arena,
    match: ReplayMatch,
    step: int,
    *,
    cell_px: int | None = None,
    facts: MatchFacts | None = None,
) -> PILImage.Image:
    """One frame (RGB) exactly as the GIF shows it: for a thumbnail, or to look at."""
    if not 0 <= step <= match.steps:
        raise ValueError(f"step must be in 0..{match.steps}, got {step}")
    painter = _Painter(arena, match, cell_px or default_cell_px(arena), facts)
    return painter.frame(step)


def write_gif(
    arena: Arena,
    match: ReplayMatch,
    out_path: Path | str,
    *,
    fps: float = 8.0,
    hold_s: float = 2.0,
    cell_px: int | None = None,
) -> GifInfo:
    """An animated GIF of one match, one frame per step (spawn first: steps + 1 frames).

    The last frame stays `hold_s` seconds before the GIF loops, so the outcome can be read.
    Written atomically. Frames are kept in memory until written (about 0.4 MB each on
    icra2019). Browsers show delays under 20 ms as 100 ms, so fps is at most 50.
    """
    if not 0 < fps <= 50:
        raise ValueError(f"fps must be in (0, 50], got {fps}")
    started = time.perf_counter()
    cell = cell_px or default_cell_px(arena)
    painter = _Painter(arena, match, cell, None)
    # One palette for every frame: every style colour, then the final frame's own colours (it
    # holds every trail, the 2 vs 1 and the longest caption)
    quantize = _Quantizer(_Painter(arena, match, cell, painter.facts).frame(match.steps))
    frames, captions = [], []
    for t in range(match.steps + 1):
        frames.append(quantize(painter.frame(t)))
        captions.append(painter.last_caption)
    # GIF delays are whole centiseconds: cut the clock, not each delay, so that 8 fps stays
    # 8 fps on average (12 and 13 cs in turn) instead of drifting to 8.3
    clock = [round(k * 100 / fps) for k in range(len(frames) + 1)]
    durations = [10 * max(2, b - a) for a, b in zip(clock, clock[1:], strict=False)]
    durations[-1] = max(durations[-1], round(1000 * hold_s))
    buffer = io.BytesIO()
    # every frame differs from the last (the step counter), so Pillow merges none of them
    frames[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=durations,
        loop=0,
        optimize=False,
    )
    atomic.write_bytes(Path(out_path), buffer.getvalue())
    width, height = frames[0].size
    seconds = time.perf_counter() - started
    top = painter.status_top // painter.s
    box = (painter.pad, top, painter.pad + painter.grid_w, top + CAPTION_LINE)
    return GifInfo(
        Path(out_path), len(frames), width, height, cell, painter.pad, seconds, tuple(captions), box
    )


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    value = int(hex_colour.lstrip("#"), 16)
    return (value >> 16) & 255, (value >> 8) & 255, value & 255


class _Quantizer:
    """RGB frames onto one fixed palette of at most 255 colours, exactly.

    A colour in the palette keeps its own index and any other goes to its nearest entry.
    (Pillow's quantize(palette=...) works at 6 bits a channel, so it moves even the floor's
    colour by a few levels.) A lookup table over all 2^24 colours fills up as colours turn up:
    after the first frame, a frame costs a few array operations.
    """

    UNKNOWN = 255  # an index the palette never uses

    def __init__(self, final: PILImage.Image) -> None:
        from PIL import Image

        keys = np.array(list(dict.fromkeys(_rgb(c) for c in STYLE.values())), dtype=np.int64)
        room = self.UNKNOWN - len(keys)
        adaptive = final.quantize(room, method=Image.Quantize.MEDIANCUT)
        rest = np.array(adaptive.getpalette() or [], dtype=np.int64).reshape(-1, 3)[:room]
        self.colours = np.vstack([keys, rest])
        self.lut = np.full(1 << 24, self.UNKNOWN, dtype=np.uint8)
        codes = self._codes(self.colours)
        order = np.arange(len(codes))[::-1]  # written last to first: the first copy wins
        self.lut[codes[order]] = order.astype(np.uint8)
        flat = self.colours.astype(np.uint8).ravel().tolist()
        self.palette = flat + [0] * (768 - len(flat))

    @staticmethod
    def _codes(rgb: np.ndarray) -> np.ndarray:
        """24-bit codes, r + g << 8 + b << 16: the byte order of an RGBX pixel read as <u4."""
        rgb = rgb.astype(np.uint32)
        return rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)

    def __call__(self, frame: PILImage.Image) -> PILImage.Image:
        from PIL import Image

        # RGBX in C, then one mask: several times faster than combining channels in numpy
        pixels = np.frombuffer(frame.convert("RGBX").tobytes(), dtype="<u4")
        codes = pixels & np.uint32(0xFFFFFF)
        index = self.lut[codes]
        unknown = index == self.UNKNOWN
        if unknown.any():
            new = np.unique(codes[unknown])
            rgb = np.stack([new & 255, (new >> 8) & 255, (new >> 16) & 255], axis=1)
            d = ((rgb[:, None, :].astype(np.int64) - self.colours[None, :, :]) ** 2).sum(axis=2)
            self.lut[new] = d.argmin(axis=1).astype(np.uint8)
            index = self.lut[codes]
        out = Image.frombytes("P", frame.size, np.ascontiguousarray(index).tobytes())
        out.putpalette(self.palette)
        return out


@cache
def _font(size: int, bold: bool = False) -> ImageFont.FreeTypeFont:
    """DejaVu Sans from matplotlib's own fonts (always installed with it), else Pillow's."""
    import importlib.util

    from PIL import ImageFont

    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin is not None:
        name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
        path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / name
        if path.is_file():
            return ImageFont.truetype(str(path), size)
    return ImageFont.load_default(size)


class _Painter:
    """Draws the frames of one match at SUPERSAMPLE x size; trails are kept between frames."""

    def __init__(self, arena: Arena, match: ReplayMatch, cell_px: int, facts: MatchFacts | None):
        self.arena, self.match = arena, match
        self.facts = facts if facts is not None else match_facts(arena, match)
        self.cell, self.pad = cell_px, int(GEOMETRY["pad"])
        self.s = SUPERSAMPLE
        lines = 3 if match.title else 2
        self.grid_w, self.grid_h = arena.width * cell_px, arena.height * cell_px
        self.width = self.grid_w + 2 * self.pad
        self.caption_top = self.pad + self.grid_h + 8
        self.height = self.caption_top + lines * CAPTION_LINE + self.pad - 4
        self.base = self._background()
        self.trail_step = 0  # trails are drawn on self.base up to this step

    # -- coordinates: cell (x, y) to supersampled pixels ---------------------------------------
    def centre(self, xy: Sequence[int]) -> tuple[float, float]:
        c, s = self.cell * self.s, self.s
        return (self.pad * s + (xy[0] + 0.5) * c, self.pad * s + (xy[1] + 0.5) * c)

    def units(self, key: str) -> float:
        return GEOMETRY[key] * self.cell * self.s

    def _background(self) -> PILImage.Image:
        from PIL import Image, ImageDraw

        s, c, p = self.s, self.cell * self.s, self.pad * self.s
        img = Image.new("RGB", (self.width * s, self.height * s), _rgb(STYLE["page"]))
        draw = ImageDraw.Draw(img)
        w, h = self.arena.width, self.arena.height
        draw.rectangle([p, p, p + w * c - 1, p + h * c - 1], fill=_rgb(STYLE["floor"]))
        line = max(1, s // 2)
        for x in range(1, w):
            draw.line(
                [(p + x * c, p), (p + x * c, p + h * c - 1)],
                fill=_rgb(STYLE["gridline"]),
                width=line,
            )
        for y in range(1, h):
            draw.line(
                [(p, p + y * c), (p + w * c - 1, p + y * c)],
                fill=_rgb(STYLE["gridline"]),
                width=line,
            )
        for y, x in np.argwhere(self.arena.spec.walls).tolist():
            draw.rectangle(
                [p + x * c, p + y * c, p + (x + 1) * c - 1, p + (y + 1) * c - 1],
                fill=_rgb(STYLE["wall"]),
                outline=_rgb(STYLE["wall_edge"]),
                width=line,
            )
        draw.rectangle(
            [p - s, p - s, p + w * c - 1 + s, p + h * c - 1 + s],
            outline=_rgb(STYLE["border"]),
            width=s,
        )
        # spawn markers: where each robot started, under its trail
        r = self.units("spawn_radius")
        for robot, xy in enumerate(self.match.positions[0].tolist()):
            cx, cy = self.centre(xy)
            draw.ellipse(
                [cx - r, cy - r, cx + r, cy + r],
                outline=_rgb(STYLE[TRAILS[robot]]),
                width=max(1, round(r / 2.5)),
            )
        self.texts: list[str] = []
        self._draw_fixed_caption(draw)
        return img

    def _draw_trails(self, upto: int) -> None:
        """Extend the trails on the base image from self.trail_step to `upto`."""
        from PIL import ImageDraw

        if upto < self.trail_step:  # going back: start again from the spawn
            self.base, self.trail_step = self._background(), 0
        draw = ImageDraw.Draw(self.base)
        width = max(1, round(self.units("trail_width")))
        pos = self.match.positions
        for t in range(self.trail_step + 1, upto + 1):
            for robot in range(4):
                a, b = self.centre(pos[t - 1, robot]), self.centre(pos[t, robot])
                if a == b:
                    continue
                colour = _rgb(STYLE[TRAILS[robot]])
                if robot in (0, 2):  # robot 1: a solid line with round joints
                    draw.line([a, b], fill=colour, width=width)
                    # the disc covers exactly the pixels the line covers across (centres are
                    # whole pixels; Pillow puts an even width's extra pixel right and below):
                    # a disc of width/2 either side stood out half a pixel, a tick every cell
                    lo, hi = (width - 1) // 2, width // 2
                    for cx, cy in (a, b):
                        draw.ellipse([cx - lo, cy - lo, cx + hi, cy + hi], fill=colour)
                else:  # robot 2: one dash a move, its gap at the cell centre
                    d0, d1 = 0.22, 0.78
                    p0 = (a[0] + d0 * (b[0] - a[0]), a[1] + d0 * (b[1] - a[1]))
                    p1 = (a[0] + d1 * (b[0] - a[0]), a[1] + d1 * (b[1] - a[1]))
                    draw.line([p0, p1], fill=colour, width=width)
        self.trail_step = upto

    def frame(self, step: int) -> PILImage.Image:
        """Frame `step` (RGB, final size)."""
        from PIL import ImageDraw

        self._draw_trails(step)
        img = self.base.copy()
        draw = ImageDraw.Draw(img)
        pos = self.match.positions[step]
        catches = self.facts.catches[step]
        caught_lines = {(a, c.target) for c in catches for a in c.attackers}
        thin = max(1, round(self.units("attack_width")))
        for i, j in self.facts.attack_pairs(step):
            if (i, j) not in caught_lines and (j, i) not in caught_lines:
                draw.line(
                    [self.centre(pos[i]), self.centre(pos[j])],
                    fill=_rgb(STYLE["attack"]),
                    width=thin,
                )
        thick = max(2, round(self.units("catch_width")))
        ring_r, ring_w = self.units("ring_radius"), max(2, round(self.units("ring_width")))
        for c in catches:
            colour = _rgb(STYLE[c.team])
            for a in c.attackers:
                draw.line(
                    [self.centre(pos[a]), self.centre(pos[c.target])], fill=colour, width=thick
                )
        for c in catches:  # rings last, over the lines: which enemy is caught
            cx, cy = self.centre(pos[c.target])
            draw.ellipse(
                [cx - ring_r, cy - ring_r, cx + ring_r, cy + ring_r],
                outline=_rgb(STYLE[c.team]),
                width=ring_w,
            )
            tick = ring_r * 0.45
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                draw.line(
                    [
                        (cx + dx * ring_r, cy + dy * ring_r),
                        (cx + dx * (ring_r + tick), cy + dy * (ring_r + tick)),
                    ],
                    fill=_rgb(STYLE[c.team]),
                    width=ring_w,
                )
        self._draw_robots(draw, pos)
        self.last_caption = (*self.texts, self._draw_status(draw, step))
        return img.reduce(self.s)

    def _draw_robots(self, draw: Any, pos: np.ndarray) -> None:
        r = self.units("robot_radius")
        outline = max(1, round(r * 0.16))
        font = _font(max(6, round(r * 1.25)), bold=True)
        for robot in range(4):
            cx, cy = self.centre(pos[robot])
            box = [cx - r, cy - r, cx + r, cy + r]
            fill = _rgb(STYLE[TEAM_OF[robot]])
            if robot in (0, 2):
                draw.ellipse(box, fill=fill, outline=_rgb(STYLE["label"]), width=outline)
            else:
                box = [cx - r * 0.92, cy - r * 0.92, cx + r * 0.92, cy + r * 0.92]
                draw.rounded_rectangle(
                    box, radius=r * 0.3, fill=fill, outline=_rgb(STYLE["label"]), width=outline
                )
            draw.text(
                (cx, cy + r * 0.04),
                "12"[robot % 2],
                fill=_rgb(STYLE["label"]),
                font=font,
                anchor="mm",
            )

    def _draw_fixed_caption(self, draw: Any) -> None:
        """The caption lines that never change (title, policies), drawn once on the base."""
        s = self.s
        x, y = self.pad * s, self.caption_top * s
        small, bold = _font(12 * s), _font(13 * s, bold=True)
        room = self.grid_w * s
        title = _fit(self.match.title, small, room) if self.match.title else ""
        self.texts.append(title)  # "" without a title: captions are (title, names, status)
        if title:
            draw.text((x, y), title, fill=_rgb(STYLE["muted"]), font=small)
            y += CAPTION_LINE * s
        blue, red = _fit_pair(self.match.blue, self.match.red, bold, room)
        parts = ((f"blue: {blue}", "blue"), ("  vs  ", "muted"), (f"red: {red}", "red"))
        for text, colour in parts:
            draw.text((x, y), text, fill=_rgb(STYLE[colour]), font=bold)
            x += bold.getlength(text)
        self.texts.append(f"blue: {blue}  vs  red: {red}")
        self.status_top = y + CAPTION_LINE * s

    def _draw_status(self, draw: Any, step: int) -> str:
        """The status line: the step, and on the final frame the outcome in its team's colour."""
        status = caption_lines(self.match, self.facts, step)[2]
        final = step == self.match.steps
        font = _font(13 * self.s, bold=final)
        colour = {"blue": "blue", "red": "red"}.get(self.match.outcome, "text") if final else "text"
        status = _fit(status, font, self.grid_w * self.s)
        draw.text((self.pad * self.s, self.status_top), status, fill=_rgb(STYLE[colour]), font=font)
        return status


def _fit(text: str, font: Any, room: float) -> str:
    """The text, cut with an ellipsis to fit `room` pixels."""
    if font.getlength(text) <= room:
        return text
    while text and font.getlength(text + "…") > room:
        text = text[:-1]
    return text + "…"


def _fit_pair(blue: str, red: str, font: Any, room: float) -> tuple[str, str]:
    """Both policy names, the longer one cut first, so that the names line fits `room`."""
    while font.getlength(f"blue: {blue}  vs  red: {red}") > room:
        b, r = blue.removesuffix("…"), red.removesuffix("…")
        if max(len(b), len(r)) <= 4:
            break
        if len(b) >= len(r):
            blue = b[:-1] + "…"
        else:
            red = r[:-1] + "…"
    return blue, red


# -- the HTML player ---------------------------------------------------------------------------

ASSETS = "assets"


def asset_text(name: str) -> str:
    """A file of arena_cli/output/assets (a template, the player's script, a style sheet)."""
    return (resources.files("arena_cli.output") / ASSETS / name).read_text(encoding="utf-8")


def json_for_script(data: Any) -> str:
    """JSON that is safe inside a <script> element: no `</script>`, `<!--` or `&` survives."""
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def fill_template(template: str, values: Mapping[str, str]) -> str:
    """Replace every {{name}} in one pass (a value that holds "{{x}}" is left as it is)."""

    def value(m: re.Match[str]) -> str:
        if m.group(1) not in values:
            raise KeyError(f"template placeholder {{{{{m.group(1)}}}}} has no value")
        return values[m.group(1)]

    return re.sub(r"\{\{(\w+)\}\}", value, template)


def player_data(arena: Arena, matches: Sequence[ReplayMatch], *, fps: float = 8.0) -> dict:
    """The JSON the player reads: the map, the style, and per match its frames' facts."""
    if not matches:
        raise ValueError("a player needs at least one match")
    walls = arena.spec.walls
    out = {
        "version": 1,
        "fps": fps,
        "style": STYLE,
        "geometry": GEOMETRY,
        "cell_px": default_cell_px(arena),
        "map": {
            "name": arena.spec.name,
            "width": arena.width,
            "height": arena.height,
            "walls": ["".join("#" if w else "." for w in row) for row in walls.tolist()],
        },
        "matches": [],
    }
    for m in matches:
        facts = match_facts(arena, m)
        # [t] = 16 bits, bit 4 * i + j: robot i attacks robot j (compact: ~4 bytes a frame)
        weights = (1 << np.arange(16)).reshape(4, 4)
        attacks = (facts.attacks * weights).sum(axis=(1, 2)).tolist()
        catches = [[t, c.team, c.target] for t, cs in enumerate(facts.catches) for c in cs]
        out["matches"].append(
            {
                "title": m.title,
                "blue": m.blue,
                "red": m.red,
                "outcome": m.outcome,
                "final": outcome_text(m, facts),
                "positions": m.positions.tolist(),
                "attacks": attacks,
                "catches": catches,
            }
        )
    return out


def player_assets() -> str:
    """The player's <style> and <script>, to put once in a page that holds player fragments."""
    return (
        f"<style>\n{asset_text('player.css')}</style>\n"
        f"<script>\n{asset_text('player.js')}</script>\n"
    )


def player_fragment(
    arena: Arena,
    matches: Sequence[ReplayMatch],
    *,
    fps: float = 8.0,
    include_assets: bool = False,
    player_id: str | None = None,
) -> str:
    """The player as an HTML fragment: a <div> holding its data; player.js builds the rest.

    A page needs player_assets() once (or one fragment with include_assets=True); any number
    of fragments may follow. The default id comes from the data, so the same input gives the
    same page; give `player_id` when a page shows the same matches twice.
    """
    data = json_for_script(player_data(arena, matches, fps=fps))
    pid = player_id or f"arena-player-{hashlib.sha256(data.encode()).hexdigest()[:12]}"
    label = html.escape(f"replay of {len(matches)} match{'es' if len(matches) > 1 else ''}")
    fragment = (
        f'<div class="arena-player" id="{html.escape(pid)}" aria-label="{label}">\n'
        f'<script type="application/json" class="arena-player-data">{data}</script>\n'
        "<noscript>This replay needs JavaScript.</noscript>\n</div>\n"
    )
    return (player_assets() + fragment) if include_assets else fragment


def player_html(
    arena: Arena, matches: Sequence[ReplayMatch], *, title: str | None = None, fps: float = 8.0
) -> str:
    """A whole self-contained page: the player, its script, its style and the matches."""
    if title is None:
        first = matches[0] if matches else None
        title = f"{arena.spec.name}: {first.blue} vs {first.red}" if first else arena.spec.name
    return fill_template(
        asset_text("player.html"),
        {
            "title": html.escape(title),
            "assets": player_assets(),
            "player": player_fragment(arena, matches, fps=fps, player_id="arena-player-1"),
        },
    )


def write_player_html(
    arena: Arena,
    matches: Sequence[ReplayMatch],
    out_path: Path | str,
    *,
    title: str | None = None,
    fps: float = 8.0,
) -> Path:
    """Write player_html(...) atomically; open it in any browser, offline."""
    atomic.write_text(Path(out_path), player_html(arena, matches, title=title, fps=fps))
    return Path(out_path)
