"""`arena plot-paths`: the paths that policies take from one spawn, drawn (PNG) and listed (CSV)."""

from pathlib import Path
from typing import Annotated

import typer

from arena_cli.base.codes import Observability
from arena_cli.base.limits import MAX_SEED, MAX_STEPS
from arena_cli.cli.commands.options import (
    LidarOption,
    ObservabilityOption,
    OverwriteOption,
    PolicyTimeoutOption,
    RulesOption,
    SuiteMapOption,
    default,
)
from arena_cli.jobs.settings import DEFAULT_MAP, Execution


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import given_once, handled

    app.command("plot-paths", cls=given_once("map_name"))(handled(plot_paths_command))


def plot_paths_command(
    blue: Annotated[
        list[str],
        typer.Option(
            help="Blue policy spec, SPEC or SPEC@COLOUR (a colour name or #rrggbb); repeat "
            "to compare."
        ),
    ],
    out_png: Annotated[
        Path,
        typer.Option(
            "--out",
            help="The PNG to write (a .csv beside it); over a suite, OUT-MAP.png and "
            "OUT-MAP.csv for each map.",
        ),
    ],
    red: Annotated[str, typer.Option(help="Red policy spec.")] = "stop",
    map_name: SuiteMapOption = DEFAULT_MAP,
    seed: Annotated[
        int | None,
        typer.Option(
            help="Spawn of arena run --seed S's first match [default: 0].", min=0, max=MAX_SEED
        ),
    ] = None,
    spawn: Annotated[
        str | None,
        typer.Option(help='Spawn "x,y x,y x,y x,y" (blue1 blue2 red1 red2), instead of --seed.'),
    ] = None,
    steps: Annotated[
        int | None, typer.Option(help="Steps at most [default: the map's].", min=1, max=MAX_STEPS)
    ] = None,
    observability: ObservabilityOption = Observability.FULL,
    lidar: LidarOption = "",
    rules: RulesOption = "stag-hunt",
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    overwrite: OverwriteOption = False,
) -> None:
    """Draw the paths that blue policies take from one spawn against a red policy (PNG + CSV)."""
    from matplotlib.colors import is_color_like

    from arena_cli.base import atomic
    from arena_cli.base.console import say
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.outputs import check_outputs, map_files, spec_files
    from arena_cli.engine.prepare import read_map
    from arena_cli.jobs.results import outcome_words
    from arena_cli.jobs.settings import check_lidar
    from arena_cli.jobs.trajectories import (
        parse_spawn,
        play_trajectories,
        seeded_spawn,
        split_colour,
        trajectory_rows,
    )

    specs, colours = zip(*(split_colour(text, is_color_like) for text in blue), strict=True)

    if spawn is not None and seed is not None:
        raise UsageError("give --seed or --spawn, not both")
    if out_png.suffix.lower() != ".png":
        raise UsageError(f"--out {out_png}: the figure is a PNG; name it something.png")
    check_lidar(lidar, observability)
    from arena_cli.base.rules import parse_rules

    try:
        played = parse_rules(rules)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    from arena_cli.world.generate import expand_suites

    names = expand_suites([map_name])
    if len(names) > 1 and spawn is not None:
        raise UsageError(
            f"--spawn names cells of one map, and --map {map_name} is {len(names)} maps: give "
            "--seed (each map's spawn of that seed), or one map"
        )
    sources = [read_map(name, lidar) for name in names]
    from arena_cli.jobs.runner import check_distinct_maps, map_labels

    check_distinct_maps(sources, names)
    # one map: --out itself; a suite: OUT-MAP.png for each map, beside it
    labels = map_labels(sources) if len(names) > 1 else [""]
    pngs = [out_png.with_stem(f"{out_png.stem}-{x}") if x else out_png for x in labels]
    outputs = [(f"--out ({x})" if x else "--out", png) for x, png in zip(labels, pngs, strict=True)]
    outputs += [("its CSV", png.with_suffix(".csv")) for png in pngs]
    check_outputs(outputs, [*spec_files([*specs, red]), *map_files(names)], overwrite=overwrite)
    from arena_cli.output.plots import plot_trajectories

    for source, label, png in zip(sources, labels, pngs, strict=True):
        arena = source.arena()
        if spawn is not None:
            match, cells = 0, parse_spawn(arena, spawn)
        else:
            match, cells = seeded_spawn(arena, seed or 0)
        runs = play_trajectories(
            arena, list(specs), red, cells, match, steps, observability, policy_timeout,
            list(colours), played,
        )  # fmt: skip
        csv_path = png.with_suffix(".csv")
        plot_trajectories(arena, runs, red, png)
        atomic.write_csv(csv_path, ("policy", "robot", "step", "x", "y"), trajectory_rows(runs))
        on = f"{label}: " if label else ""
        for r in runs:
            say(
                f"{on}{r.spec}: {outcome_words(r.outcome)} after {r.steps} steps; "
                f"{r.exposure.exposed} of "
                f"{r.exposure.robot_steps} robot-steps ({r.exposure.share:.1%}) in the hare's "
                "range"
            )
        say(f"wrote {png} and {csv_path}")
