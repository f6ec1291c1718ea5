"""Watching a match as an animated GIF: one frame a step, drawn with Pillow at twice the size
and reduced, onto one fixed palette for every frame.

A frame shows walls, both teams' robots (robot 1 a disc, robot 2 a rounded square, each with
its number), each robot's trail so far (robot 1 solid, robot 2 dashed), a line for every robot
that attacks an enemy, the 2 vs 1 on the frame where it happens (the match's last), and a
caption: the match, the two policies, the step, and the outcome on the final frame. Pillow and
the fonts are imported inside the functions, so that importing this module stays cheap.
"""

from __future__ import annotations

import io
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from arena_cli.base import atomic
from arena_cli.base.codes import ROBOT_TEAMS, ROBOTS
from arena_cli.base.palette import rgb
from arena_cli.output.replay_facts import (
    ROBOT_NUMBERS,
    MatchFacts,
    ReplayMatch,
    caption_lines,
    match_facts,
)
from arena_cli.output.style import GEOMETRY, HEALTH_STYLE, STYLE, TRAILS, default_cell_px
from arena_cli.world.arena import Arena

if TYPE_CHECKING:
    from PIL import Image as PILImage
    from PIL import ImageFont

SUPERSAMPLE = 2  # the GIF is drawn at twice the size and reduced: smooth edges, cheaply
CAPTION_LINE = 19  # pixels per caption line in the GIF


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
    quantize = _Quantizer(
        _Painter(arena, match, cell, painter.facts).frame(match.steps), match.healths is not None
    )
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


class _Quantizer:
    """RGB frames onto one fixed palette of at most 255 colours, exactly.

    A colour in the palette keeps its own index and any other goes to its nearest entry.
    (Pillow's quantize(palette=...) works at 6 bits a channel, so it moves even the floor's
    colour by a few levels.) A lookup table over all 2^24 colours fills up as colours turn up:
    after the first frame, a frame costs a few array operations.
    """

    UNKNOWN = 255  # an index the palette never uses

    def __init__(self, final: PILImage.Image, health: bool = False) -> None:
        from PIL import Image

        # the health colours only where health is drawn: a stag-hunt GIF keeps its palette
        shown = [c for k, c in STYLE.items() if health or k not in HEALTH_STYLE]
        keys = np.array(list(dict.fromkeys(rgb(c) for c in shown)), dtype=np.int64)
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
    def _codes(colours: np.ndarray) -> np.ndarray:
        """24-bit codes, r + g << 8 + b << 16: the byte order of an RGBX pixel read as <u4."""
        c = colours.astype(np.uint32)
        return c[..., 0] | (c[..., 1] << 8) | (c[..., 2] << 16)

    def __call__(self, frame: PILImage.Image) -> PILImage.Image:
        from PIL import Image

        # RGBX in C, then one mask: several times faster than combining channels in numpy
        pixels = np.frombuffer(frame.convert("RGBX").tobytes(), dtype="<u4")
        codes = pixels & np.uint32(0xFFFFFF)
        index = self.lut[codes]
        unknown = index == self.UNKNOWN
        if unknown.any():
            new = np.unique(codes[unknown])
            seen = np.stack([new & 255, (new >> 8) & 255, (new >> 16) & 255], axis=1)
            d = ((seen[:, None, :].astype(np.int64) - self.colours[None, :, :]) ** 2).sum(axis=2)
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
        img = Image.new("RGB", (self.width * s, self.height * s), rgb(STYLE["page"]))
        draw = ImageDraw.Draw(img)
        w, h = self.arena.width, self.arena.height
        draw.rectangle([p, p, p + w * c - 1, p + h * c - 1], fill=rgb(STYLE["floor"]))
        line = max(1, s // 2)
        for x in range(1, w):
            draw.line(
                [(p + x * c, p), (p + x * c, p + h * c - 1)],
                fill=rgb(STYLE["gridline"]),
                width=line,
            )
        for y in range(1, h):
            draw.line(
                [(p, p + y * c), (p + w * c - 1, p + y * c)],
                fill=rgb(STYLE["gridline"]),
                width=line,
            )
        for y, x in np.argwhere(self.arena.spec.walls).tolist():
            draw.rectangle(
                [p + x * c, p + y * c, p + (x + 1) * c - 1, p + (y + 1) * c - 1],
                fill=rgb(STYLE["wall"]),
                outline=rgb(STYLE["wall_edge"]),
                width=line,
            )
        draw.rectangle(
            [p - s, p - s, p + w * c - 1 + s, p + h * c - 1 + s],
            outline=rgb(STYLE["border"]),
            width=s,
        )
        # spawn markers: where each robot started, under its trail
        r = self.units("spawn_radius")
        for robot, xy in enumerate(self.match.positions[0].tolist()):
            cx, cy = self.centre(xy)
            draw.ellipse(
                [cx - r, cy - r, cx + r, cy + r],
                outline=rgb(STYLE[TRAILS[robot]]),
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
            for robot in range(len(ROBOTS)):
                a, b = self.centre(pos[t - 1, robot]), self.centre(pos[t, robot])
                if a == b:
                    continue
                colour = rgb(STYLE[TRAILS[robot]])
                if ROBOT_NUMBERS[robot] == 1:  # robot 1: a solid line with round joints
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
                    fill=rgb(STYLE["attack"]),
                    width=thin,
                )
        thick = max(2, round(self.units("catch_width")))
        ring_r, ring_w = self.units("ring_radius"), max(2, round(self.units("ring_width")))
        for c in catches:
            colour = rgb(STYLE[c.team])
            for a in c.attackers:
                draw.line(
                    [self.centre(pos[a]), self.centre(pos[c.target])], fill=colour, width=thick
                )
        for c in catches:  # rings last, over the lines: which enemy is caught
            cx, cy = self.centre(pos[c.target])
            draw.ellipse(
                [cx - ring_r, cy - ring_r, cx + ring_r, cy + ring_r],
                outline=rgb(STYLE[c.team]),
                width=ring_w,
            )
            tick = ring_r * 0.45
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                draw.line(
                    [
                        (cx + dx * ring_r, cy + dy * ring_r),
                        (cx + dx * (ring_r + tick), cy + dy * (ring_r + tick)),
                    ],
                    fill=rgb(STYLE[c.team]),
                    width=ring_w,
                )
        self._draw_robots(draw, pos, step)
        self.last_caption = (*self.texts, self._draw_status(draw, step))
        return img.reduce(self.s)

    def _draw_robots(self, draw: Any, pos: np.ndarray, step: int) -> None:
        r = self.units("robot_radius")
        outline = max(1, round(r * 0.16))
        font = _font(max(6, round(r * 1.25)), bold=True)
        health = None if self.match.healths is None else self.match.healths[step]
        for robot in range(len(ROBOTS)):
            cx, cy = self.centre(pos[robot])
            box = [cx - r, cy - r, cx + r, cy + r]
            out = health is not None and health[robot] <= 0
            fill = rgb(STYLE["wreck" if out else ROBOT_TEAMS[robot]])
            if ROBOT_NUMBERS[robot] == 1:
                draw.ellipse(box, fill=fill, outline=rgb(STYLE["label"]), width=outline)
            else:
                box = [cx - r * 0.92, cy - r * 0.92, cx + r * 0.92, cy + r * 0.92]
                draw.rounded_rectangle(
                    box, radius=r * 0.3, fill=fill, outline=rgb(STYLE["label"]), width=outline
                )
            draw.text(
                (cx, cy + r * 0.04),
                str(ROBOT_NUMBERS[robot]),
                fill=rgb(STYLE["label"]),
                font=font,
                anchor="mm",
            )
        if health is not None:  # over every robot: a neighbour above must not hide one
            for robot in range(len(ROBOTS)):
                cx, cy = self.centre(pos[robot])
                self._draw_health_bar(draw, cx, cy - r, robot, int(health[robot]))

    def _draw_health_bar(self, draw: Any, cx: float, top: float, robot: int, health: int) -> None:
        """A robot's health above it: the part left in its team's colour (combat rules)."""
        assert self.match.max_health
        r, h = self.units("robot_radius"), self.units("bar_height")
        y1 = top - self.units("bar_gap")
        x0, x1 = cx - r, cx + r
        draw.rectangle([x0, y1 - h, x1, y1], fill=rgb(STYLE["health_empty"]))
        left = min(1.0, health / self.match.max_health)
        if left > 0:
            colour = rgb(STYLE[ROBOT_TEAMS[robot]])
            draw.rectangle([x0, y1 - h, x0 + (x1 - x0) * left, y1], fill=colour)

    def _draw_fixed_caption(self, draw: Any) -> None:
        """The caption lines that never change (title, policies), drawn once on the base."""
        s = self.s
        x, y = self.pad * s, self.caption_top * s
        small, bold = _font(12 * s), _font(13 * s, bold=True)
        room = self.grid_w * s
        title = _fit(self.match.title, small, room) if self.match.title else ""
        self.texts.append(title)  # "" without a title: captions are (title, names, status)
        if title:
            draw.text((x, y), title, fill=rgb(STYLE["muted"]), font=small)
            y += CAPTION_LINE * s
        blue, red = _fit_pair(self.match.blue, self.match.red, bold, room)
        parts = ((f"blue: {blue}", "blue"), ("  vs  ", "muted"), (f"red: {red}", "red"))
        for text, colour in parts:
            draw.text((x, y), text, fill=rgb(STYLE[colour]), font=bold)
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
        draw.text((self.pad * self.s, self.status_top), status, fill=rgb(STYLE[colour]), font=font)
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
