"""The team colours: one blue and one red for every picture arena draws (the GIF, the HTML
player, the reports, the path figures, the environments' frames), so a team looks the same
in all of them."""

from __future__ import annotations

from arena_cli.base.codes import Team

TEAM_COLOURS: dict[Team, str] = {Team.BLUE: "#1f4fd6", Team.RED: "#d62728"}


def rgb(colour: str) -> tuple[int, int, int]:
    """(red, green, blue), 0-255 each, of a "#rrggbb" colour."""
    value = int(colour.lstrip("#"), 16)
    return (value >> 16) & 255, (value >> 8) & 255, value & 255
