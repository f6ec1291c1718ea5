"""`arena sense`: one lidar scan drawn like the paper's figure, or the detector measured."""

from pathlib import Path
from typing import Annotated

import typer

from arena_cli.base.limits import MAX_MATCHES, MAX_SEED
from arena_cli.cli.commands.options import LidarOption, MapOption, OverwriteOption
from arena_cli.jobs.settings import DEFAULT_MAP


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("sense")(handled(sense_command))


def sense_command(
    out: Annotated[
        Path, typer.Option("--out", help="The PNG to write (a scan), or the JSON (--eval).")
    ],
    map_name: MapOption = DEFAULT_MAP,
    seed: Annotated[
        int | None,
        typer.Option(
            help="A scan: the spawn and noise of arena run --seed S's first match "
            "[default: 0]; --eval: the first of the spawns' seeds.",
            min=0,
            max=MAX_SEED,
        ),
    ] = None,
    spawn: Annotated[
        str | None,
        typer.Option(help='Spawn "x,y x,y x,y x,y" (blue1 blue2 red1 red2), instead of --seed.'),
    ] = None,
    robot: Annotated[
        int, typer.Option(help="Whose scan: 0 blue1, 1 blue2, 2 red1, 3 red2.", min=0, max=3)
    ] = 0,
    paper: Annotated[
        bool,
        typer.Option(
            "--paper",
            help="Add panels: the paper's pipeline (every point, wall filter) with and "
            "without its wall filter.",
        ),
    ] = False,
    evaluate: Annotated[
        bool,
        typer.Option(
            "--eval", help="Measure the detector over random spawns instead (JSON to --out)."
        ),
    ] = False,
    matches: Annotated[
        int, typer.Option(help="--eval: spawns to measure over.", min=1, max=MAX_MATCHES)
    ] = 1000,
    lidar: LidarOption = "",
    overwrite: OverwriteOption = False,
) -> None:
    """Draw one robot's lidar scan (beams, points, segments, circles kept and filtered, the
    estimates and the truth), or with --eval measure the detector's precision, recall and
    error over random spawns, for one robot and the fused pair, with and without filters."""
    from arena_cli.base import atomic
    from arena_cli.base.console import say
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.outputs import check_outputs, map_files
    from arena_cli.engine.prepare import read_map
    from arena_cli.world.sensing import Detector, DetectSettings, LidarSettings, lidar_tables

    check_outputs([("--out", out)], map_files([map_name]), overwrite=overwrite)
    arena = read_map(map_name, lidar).arena()
    tables = lidar_tables(arena, LidarSettings.for_map(arena.spec))
    if evaluate:
        if spawn is not None or paper:
            raise UsageError("--eval measures random spawns: drop --spawn and --paper")
        if out.suffix.lower() != ".json":
            raise UsageError(f"--out {out}: --eval writes JSON; name it something.json")
        report = _evaluate(arena, tables, seed or 0, matches)
        atomic.write_json(out, report)
        for name in ("default", "default-no-wall-filter", "paper", "paper-no-filter"):
            for who in ("single_robot", "fused_pair"):
                r = report["variants"][name][who]
                say(
                    f"{name:23} {who:12} precision {_f(r['precision'])} recall "
                    f"{_f(r['recall'])} error mean {_f(r['mean_error'])} p95 "
                    f"{_f(r['p95_error'])} cells"
                )
        say(f"wrote {out}")
        return
    from arena_cli.base.seeds import match_seed
    from arena_cli.engine.lockstep import match_spawn
    from arena_cli.jobs.trajectories import parse_spawn
    from arena_cli.output.scan import save_scan_figure

    if spawn is not None and seed is not None:
        raise UsageError("give --seed or --spawn, not both")
    if out.suffix.lower() != ".png":
        raise UsageError(f"--out {out}: a scan is drawn as PNG; name it something.png")
    match = match_seed(seed or 0, 0, 0)
    cells = parse_spawn(arena, spawn) if spawn is not None else match_spawn(arena, match)
    detector = Detector(tables)
    extra = []
    if paper:
        pipeline = Detector(tables, DetectSettings.paper())
        extra = [
            (pipeline, "every point (paper), wall filter"),
            (pipeline.with_settings(wall_filter=False), "every point (paper), no filter"),
        ]
    shown = f"spawn {spawn}" if spawn is not None else f"--seed {seed or 0}"
    save_scan_figure(out, arena, detector, match, robot, extra=extra, cells=cells, shown_seed=shown)
    say(f"wrote {out}")


def _f(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _evaluate(arena, tables, first_seed: int, matches: int) -> dict:
    from dataclasses import replace

    import numpy as np

    from arena_cli.engine.lockstep import match_spawn
    from arena_cli.world.sensing import Detector, DetectSettings
    from arena_cli.world.sensing.evaluate import VARIANTS, evaluate

    seeds = range(first_seed, first_seed + matches)
    cells = np.array([match_spawn(arena, s) for s in seeds], dtype=np.int64)
    base = DetectSettings.for_map(arena.spec)
    variants = {}
    for name, change in VARIANTS.items():
        report = evaluate(arena, Detector(tables, replace(base, **change)), seeds, cells)
        variants[name] = {k: report[k] for k in ("single_robot", "fused_pair")}
        shared = {k: v for k, v in report.items() if k not in ("single_robot", "fused_pair")}
    return {**shared, "first_seed": first_seed, "variants": variants}
