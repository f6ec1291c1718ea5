"""`arena maps`, `arena map show` and `arena map generate`: the shipped maps, one map drawn and
validated, and generated maps written to files."""

from pathlib import Path
from typing import Annotated

import typer

from arena_cli.base.limits import MAX_SEED, MAX_SUITE
from arena_cli.cli.commands import short_help
from arena_cli.cli.commands.options import CsvOption, JsonOption, OverwriteOption, table_format

map_app = typer.Typer(help=short_help("map"), no_args_is_help=True, rich_markup_mode=None)


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("maps")(handled(maps_command))
    map_app.command("show", short_help="Draw a map and validate it.")(handled(map_show))
    map_app.command("generate", short_help="Write generated maps (gen:N) to files.")(
        handled(map_generate)
    )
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


def map_generate(
    out: Annotated[
        Path, typer.Option("--out", help="The map file, or with --count the folder of them.")
    ],
    seed: Annotated[int, typer.Option(help="Seed of the (first) map.", min=0, max=MAX_SEED)] = 0,
    count: Annotated[
        int | None,
        typer.Option(
            help="Write N maps, seeds SEED to SEED + N - 1, as OUT/gen-SEED.yaml.",
            min=1,
            max=MAX_SUITE,
        ),
    ] = None,
    size: Annotated[str, typer.Option(help="Width x height in cells.", metavar="WxH")] = "32x20",
    density: Annotated[float, typer.Option(help="The share of cells that are walls.")] = 0.08,
    shapes: Annotated[
        str, typer.Option(help="Obstacle shapes: bars (1 x K), blocks (2 x K), or both.")
    ] = "bars,blocks",
    symmetry: Annotated[
        str, typer.Option(help="point: (c, r) mirrors to (W-1-c, H-1-r); mirror: left-right.")
    ] = "point",
    spawn: Annotated[
        str, typer.Option(help="corners: blue top left, red opposite; anywhere: every cell.")
    ] = "corners",
    attack_range: Annotated[float, typer.Option(help="Attack range, in cells.")] = 6.0,
    vision_range: Annotated[float, typer.Option(help="Vision range, in cells.")] = 32.0,
    max_steps: Annotated[int, typer.Option(help="Steps before a timeout.")] = 200,
    overwrite: OverwriteOption = False,
) -> None:
    """Write generated maps: the same seed and options give the same bytes, and every map is
    valid (free cells connected, spawn zones free, a spawn without a 2 vs 1)."""
    from arena_cli.base import atomic
    from arena_cli.base.console import say
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.outputs import check_outputs
    from arena_cli.world.generate import options_from

    options = options_from(
        size, density, shapes, symmetry, spawn, attack_range, vision_range, max_steps
    )
    if count is not None and seed + count - 1 > MAX_SEED:
        raise UsageError(
            f"--seed {seed} with --count {count} runs past the last seed, 2^63 - 1: "
            "give a lower --seed or a smaller --count"
        )
    seeds = [seed] if count is None else list(range(seed, seed + count))
    paths = [out] if count is None else [out / f"gen-{s}.yaml" for s in seeds]
    check_outputs([("--out", p) for p in paths], overwrite=overwrite)
    made = [_checked_map(s, options) for s in seeds]
    if count is not None:
        out.mkdir(parents=True, exist_ok=True)
    for path, raw in zip(paths, made, strict=True):
        atomic.write_bytes(path, raw)
    say(f"wrote {out}" + (f": {count} maps, seeds {seeds[0]} to {seeds[-1]}" if count else ""))


def _checked_map(seed: int, options) -> bytes:
    """The generated map's bytes, refused with one line if no spawn of it avoids a 2 vs 1."""
    from arena_cli.base.seeds import match_seed
    from arena_cli.engine.lockstep import match_spawn
    from arena_cli.world.arena import build_arena
    from arena_cli.world.generate import generate
    from arena_cli.world.mapfile import parse_map

    raw = generate(seed, options)
    match_spawn(build_arena(parse_map(raw, f"gen:{seed}")), match_seed(0, 0, 0))
    return raw
