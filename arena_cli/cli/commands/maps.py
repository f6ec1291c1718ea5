"""`arena maps` and `arena map show`: the shipped maps, and one map drawn and validated."""

from typing import Annotated

import typer

from arena_cli.cli.commands import short_help
from arena_cli.cli.commands.options import CsvOption, JsonOption, table_format

map_app = typer.Typer(help=short_help("map"), no_args_is_help=True, rich_markup_mode=None)


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("maps")(handled(maps_command))
    map_app.command("show", short_help="Draw a map and validate it.")(handled(map_show))
    app.add_typer(map_app, name="map")


def maps_command(
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """List the shipped maps."""
    from arena_cli.cli.tables import Column, Table, emit
    from arena_cli.world.mapfile import load_map, shipped_maps

    rows = []
    for name in shipped_maps():
        m = load_map(name)
        rows.append(
            {
                "name": m.name,
                "width": m.width,
                "height": m.height,
                "free_cells": m.free_cells,
                "attack_range": m.attack_range,
                "vision_range": m.vision_range,
                "max_steps": m.max_steps,
                "spawn": m.spawn_rule,
            }
        )
    columns = [
        Column("name", lambda r: r["name"], right=False),
        Column("size", lambda r: f"{r['width']} x {r['height']}", right=False),
        Column("free", lambda r: str(r["free_cells"])),
        Column("attack", lambda r: f"{r['attack_range']:g}"),
        Column("vision", lambda r: f"{r['vision_range']:g}"),
        Column("max steps", lambda r: str(r["max_steps"])),
        Column("spawn", lambda r: r["spawn"], right=False, wrap=True),
    ]
    emit(Table("shipped maps", columns, rows), table_format(as_json, as_csv))


def map_show(
    target: Annotated[str, typer.Argument(metavar="NAME|FILE", help="A map name or file.")],
) -> None:
    """Draw a map in the terminal and validate it (exit 1 with the error if invalid)."""
    from rich.text import Text

    from arena_cli.base.console import plain, streams
    from arena_cli.base.errors import MapError
    from arena_cli.cli.commands.common import fail
    from arena_cli.world.mapfile import load_map

    try:
        m = load_map(target)
    except MapError as exc:
        raise fail(str(exc), 1) from None
    blue = {tuple(c) for c in m.blue_spawn.tolist()}
    red = {tuple(c) for c in m.red_spawn.tolist()}
    zones = m.spawn_rule != "anywhere"
    out = streams.out
    header = Text(m.name, style="bold")
    header.append(
        f": {m.width} x {m.height}, {m.free_cells} free cells, attack range "
        f"{m.attack_range:g}, vision range {m.vision_range:g}, max steps "
        f"{m.max_steps}, spawn {m.spawn_rule}"
    )
    out.print(header)
    out.print(plain("    " + "".join(str(x % 10) for x in range(m.width))))
    for y in range(m.height):
        line = Text(f"{y:>3} ")
        for x in range(m.width):
            if m.walls[y, x]:
                line.append("#", style="white on grey35")
            elif zones and (x, y) in blue:
                line.append("b", style="bold blue")
            elif zones and (x, y) in red:
                line.append("r", style="bold red")
            else:
                line.append(".", style="grey50")
        out.print(line)
    valid = Text("valid", style="green")
    valid.append(f" ({m.source}, sha256 {m.sha256[:12]})")
    out.print(valid)
