"""The look of a match wherever it is drawn: the colours and sizes that the GIF, the HTML
player (they are embedded in its page) and the report's figures share. The team colours are
arena_cli.base.palette's, as in every other picture."""

from __future__ import annotations

from typing import TYPE_CHECKING

from arena_cli.base.codes import Team
from arena_cli.base.palette import TEAM_COLOURS

if TYPE_CHECKING:
    from arena_cli.world.arena import Arena

STYLE: dict[str, str] = {
    "page": "#ffffff",
    "floor": "#f6f6f3",
    "gridline": "#e2e2dc",
    "wall": "#4a5059",
    "wall_edge": "#353a41",
    "border": "#9a9a92",
    "blue": TEAM_COLOURS[Team.BLUE],
    "red": TEAM_COLOURS[Team.RED],
    "trail_blue1": "#7f9bea",
    "trail_blue2": "#5fb7e8",
    "trail_red1": "#ec8a8a",
    "trail_red2": "#f2a35e",
    "attack": "#7a7a7a",
    "label": "#ffffff",
    "text": "#222222",
    "muted": "#666666",
    "wreck": "#a3a39b",  # a robot that is out (combat rules)
    "health_empty": "#d6d6cf",  # the lost part of a health bar
}
HEALTH_STYLE = ("wreck", "health_empty")  # drawn under combat rules only
TRAILS = ("trail_blue1", "trail_blue2", "trail_red1", "trail_red2")  # in ROBOTS order
OUTCOME_COLOURS = {
    "blue": STYLE["blue"],
    "red": STYLE["red"],
    "draw": "#8e6bbf",
    "timeout": "#9a9a92",
}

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
    "bar_height": 0.16,  # a robot's health bar (combat rules), above the robot
    "bar_gap": 0.05,
}


def default_cell_px(arena: Arena) -> int:
    """A cell size that makes the grid about 720 pixels wide (icra2019: 22 px a cell)."""
    cell = max(12, min(48, round(720 / arena.width)))
    return max(6, min(cell, 640 // arena.height))
