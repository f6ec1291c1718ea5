"""Frames of a match for the environments' `render()`: an RGB image drawn with numpy (no
matplotlib, so it is fast enough to record every step), a text grid, and the text grid
printed ("human": arena opens no window, so it works in a terminal or over ssh)."""

from __future__ import annotations

import numpy as np

from arena_cli.base.codes import ATTACK_PAIRS, Team
from arena_cli.base.palette import TEAM_COLOURS, rgb
from arena_cli.world.arena import Arena

CELL = 12  # pixels a cell
FLOOR, WALL, GRID = (238, 238, 232), (96, 96, 96), (214, 214, 206)
BLUE, RED = rgb(TEAM_COLOURS[Team.BLUE]), rgb(TEAM_COLOURS[Team.RED])
# blue1, blue2, red1, red2: robot 2 a lighter shade of its team's colour
ROBOT = np.array([BLUE, (120, 156, 240), RED, (240, 130, 130)], np.uint8)
LINE = np.array([BLUE, BLUE, RED, RED], np.uint8)


def rgb_frame(arena: Arena, cells: np.ndarray) -> np.ndarray:
    """(H * CELL, W * CELL, 3) uint8: walls, robots as discs, a line for every attack."""
    h, w = arena.height, arena.width
    walls = np.kron(arena.spec.walls, np.ones((CELL, CELL), dtype=bool))
    image = np.where(walls[..., None], np.array(WALL, np.uint8), np.array(FLOOR, np.uint8))
    image[::CELL, :] = np.where(walls[::CELL, :, None], image[::CELL, :], np.array(GRID, np.uint8))
    image[:, ::CELL] = np.where(walls[:, ::CELL, None], image[:, ::CELL], np.array(GRID, np.uint8))
    xy = arena.cells[np.asarray(cells)]
    centres = (xy + 0.5) * CELL
    for i, j in ATTACK_PAIRS:  # attack lines, drawn under the robots
        if arena.attack[cells[i], cells[j]]:
            _line(image, centres[i], centres[j], LINE[i])
    yy, xx = np.mgrid[0:CELL, 0:CELL] + 0.5
    disc = (yy - CELL / 2) ** 2 + (xx - CELL / 2) ** 2 <= (0.42 * CELL) ** 2
    for robot, (x, y) in enumerate(xy.tolist()):
        patch = image[y * CELL : (y + 1) * CELL, x * CELL : (x + 1) * CELL]
        patch[disc] = ROBOT[robot]
    assert image.shape == (h * CELL, w * CELL, 3)
    return image


def _line(image: np.ndarray, a: np.ndarray, b: np.ndarray, colour: np.ndarray) -> None:
    n = int(max(abs(b - a))) + 1
    t = np.linspace(0.0, 1.0, n)[:, None]
    points = np.floor(a + (b - a) * t).astype(np.int64)
    ys = np.clip(points[:, 1], 0, image.shape[0] - 1)
    xs = np.clip(points[:, 0], 0, image.shape[1] - 1)
    image[ys, xs] = colour


def ansi_frame(arena: Arena, cells: np.ndarray) -> str:
    """The grid as text: # wall, . free, B b blue1 blue2, R r red1 red2."""
    grid = np.where(arena.spec.walls, "#", ".").astype("<U1")
    for mark, (x, y) in zip("BbRr", arena.cells[np.asarray(cells)].tolist(), strict=True):
        grid[y, x] = mark
    return "\n".join("".join(row) for row in grid) + "\n"


def print_frame(arena: Arena, cells: np.ndarray) -> None:
    """render_mode "human" without a display: the text frame on stdout, a blank line after."""
    print(ansi_frame(arena, cells), flush=True)
