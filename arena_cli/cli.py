"""The `arena` command line. Diagnostics go to stderr, data to stdout; heavy imports are lazy."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from typer.core import TyperGroup

from arena_cli import __version__
from arena_cli.errors import ArenaError


class OneLineErrors(TyperGroup):
    """Usage errors (a bad option value, an unknown option) as one line on stderr, exit 2."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except Exception as exc:
            kind = type(exc).__name__
            if kind == "NoArgsIsHelpError":
                exc.show()  # a bare `arena` or `arena map`: the help, as usual
                sys.exit(exc.exit_code)
            if kind == "Abort":
                err.print("error: aborted", markup=False)
                sys.exit(1)
            message, code = getattr(exc, "format_message", None), getattr(exc, "exit_code", None)
            if not (callable(message) and isinstance(code, int)):
                raise
            ctx = getattr(exc, "ctx", None)
            hint = f" (see {ctx.command_path} --help)" if ctx is not None else ""
            err.print(f"error: {message()}{hint}", markup=False, highlight=False)
            sys.exit(code)
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    name="arena",
    cls=OneLineErrors,
    help="Tournaments and benchmarks for multi-robot strategy (RoboMaster AI Challenge).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts say [default: ...] literally
)
map_app = typer.Typer(help="Inspect one map.", no_args_is_help=True, rich_markup_mode=None)
app.add_typer(map_app, name="map")

out = Console(highlight=False)
err = Console(stderr=True, highlight=False, soft_wrap=True)


def fail(message: str, code: int) -> typer.Exit:
    err.print(f"[bold red]error:[/] {message}", markup=True, emoji=False)
    return typer.Exit(code)


def handled(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn the library's typed errors into one line on stderr and the error's exit code."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ArenaError as exc:
            raise fail(str(exc).replace("[", r"\["), exc.exit_code) from None
        except OSError as exc:  # a folder that cannot be written, a disk that is full
            where = f"{exc.filename}: " if exc.filename else ""
            raise fail(f"{where}{exc.strerror or exc}".replace("[", r"\["), 1) from None

    return wrapper


class Observability(StrEnum):
    full = "full"
    fused = "fused"


def version_callback(value: bool) -> None:
    if value:
        out.print(f"arena {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[
        bool, typer.Option("--version", callback=version_callback, is_eager=True,
                           help="Print the version and exit.")
    ] = False,
) -> None:  # fmt: skip
    """Tournaments and benchmarks for multi-robot strategy (RoboMaster AI Challenge)."""


MapOption = Annotated[str, typer.Option("--map", help="A shipped map's name or a map file.")]


@app.command()
@handled
def run(
    blue: Annotated[str | None, typer.Option(help="Blue policy spec, e.g. astar.")] = None,
    red: Annotated[str | None, typer.Option(help="Red policy spec, e.g. dqn:model1.pt.")] = None,
    map_name: Annotated[str | None, typer.Option("--map", help="Map name or file "
                                                 "[default: icra2019].")] = None,
    rounds: Annotated[int | None, typer.Option(help="Rounds [default: 5].")] = None,
    matches: Annotated[int | None, typer.Option(help="Matches per round [default: 100].")] = None,
    seed: Annotated[int | None, typer.Option(help="Base seed [default: 0].")] = None,
    max_steps: Annotated[int | None, typer.Option(help="Steps before a timeout "
                                                  "[default: the map's].")] = None,
    observability: Annotated[Observability | None, typer.Option(
        help="full: every position; fused: enemies as last seen [default: full].")] = None,
    workers: Annotated[int, typer.Option(help="Worker processes.")] = 1,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", help="Output folder [default: results/<UTC time>-<blue>-vs-<red>].")] = None,
    trace: Annotated[bool | None, typer.Option("--trace", help="Also write trace.jsonl.")] = None,
    resume: Annotated[Path | None, typer.Option(help="Continue the interrupted run in this "
                                                "folder.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar and no table.")] = False,
) -> None:  # fmt: skip
    """Play rounds of matches between two policies and write success-rate tables."""
    from arena_cli.tournament import RunSettings, Tournament, failure_error

    if resume is not None:
        given = {
            "--blue": blue,
            "--red": red,
            "--map": map_name,
            "--rounds": rounds,
            "--matches": matches,
            "--seed": seed,
            "--max-steps": max_steps,
            "--observability": observability,
            "--out": out_dir,
            "--trace": trace,
        }
        extra = [k for k, v in given.items() if v is not None]
        if extra:
            raise fail(f"--resume takes every setting from {resume}/run.json; drop "
                       f"{', '.join(extra)}", 2)  # fmt: skip
        tournament = Tournament.resume(resume)
    else:
        missing = [k for k, v in (("--blue", blue), ("--red", red)) if v is None]
        if missing:
            raise fail(f"arena run needs {' and '.join(missing)} (a policy spec such as astar)", 2)
        settings = RunSettings(
            blue=blue, red=red, map=map_name or "icra2019",
            rounds=5 if rounds is None else rounds,
            matches=100 if matches is None else matches,
            seed=0 if seed is None else seed,
            max_steps=max_steps,
            observability=(observability or Observability.full).value,
            trace=bool(trace),
        )  # fmt: skip
        tournament = Tournament.start(settings, out_dir, ["arena", *sys.argv[1:]])
    outcome = _play_with_progress(tournament, workers, quiet)
    if not quiet:
        _print_summary(tournament, outcome.summary)
    out.print(f"wrote {outcome.out}" if quiet else f"[dim]wrote {outcome.out}[/]")
    if outcome.status == "failed":
        raise failure_error(outcome)
    if outcome.status == "interrupted":
        raise fail(
            f"interrupted: {len(outcome.records)} finished matches kept in {outcome.out}; "
            f"continue with arena run --resume {outcome.out}",
            130,
        )


def _play_with_progress(tournament: Any, workers: int, quiet: bool) -> Any:
    import signal

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,  # fmt: skip
        TimeRemainingColumn,
    )

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt  # SIGTERM ends a run as Ctrl-C does: finished matches are kept

    columns = (
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("matches"), TextColumn("{task.fields[rate]:>8.1f}/s"),
        TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(),
    )  # fmt: skip
    s = tournament.settings
    previous = signal.signal(signal.SIGTERM, stop)
    try:
        with Progress(*columns, console=err, disable=quiet, transient=True) as progress:
            task = progress.add_task(f"{s.blue} vs {s.red}", total=s.rounds * s.matches,
                                     rate=0.0)  # fmt: skip

            def update(done: int, total: int) -> None:
                elapsed = progress.tasks[task].elapsed or 0.0
                rate = done / elapsed if elapsed > 0 else 0.0
                progress.update(task, completed=done, total=total, rate=rate)

            return tournament.play(workers=workers, progress=update)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _print_summary(tournament: Any, summary: list[Any]) -> None:
    from rich import box
    from rich.table import Table

    s = tournament.settings
    table = Table(title=f"{s.blue} (blue) vs {s.red} (red) on {tournament.map.name}, "
                        f"seed {s.seed}, {s.observability} observability",
                  box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)  # fmt: skip
    for name in ("round", "matches", "blue %", "95% CI", "red %", "95% CI",
                 "draws", "timeouts", "steps"):  # fmt: skip
        table.add_column(name, justify="right", no_wrap=True)
    for row in summary:
        (bl, bh), (rl, rh) = row.blue_ci, row.red_ci
        table.add_row(
            str(row.round), str(row.matches),
            f"{100 * row.blue_rate:.1f}", f"{100 * bl:.1f}-{100 * bh:.1f}",
            f"{100 * row.red_rate:.1f}", f"{100 * rl:.1f}-{100 * rh:.1f}",
            str(row.draws), str(row.timeouts), f"{row.mean_steps:.1f}",
            style="bold" if row.round == "all" else None,
            end_section=len(summary) > 1 and row is summary[-2],
        )  # fmt: skip
    out.print(table)
    out.print("[dim]success: 2 vs 1 at the final step, with 95% Wilson intervals[/]")


@app.command("maps")
@handled
def maps_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the shipped maps."""
    from arena_cli.mapfile import load_map, shipped_maps

    rows = []
    for name in shipped_maps():
        m = load_map(name)
        rows.append({"name": m.name, "width": m.width, "height": m.height,
                     "free_cells": m.free_cells, "attack_range": m.attack_range,
                     "vision_range": m.vision_range, "max_steps": m.max_steps,
                     "spawn": m.spawn_rule})  # fmt: skip
    if as_json:
        out.print_json(json.dumps(rows))
        return
    from rich import box
    from rich.table import Table

    table = Table(title="shipped maps", box=box.SIMPLE_HEAD, pad_edge=False)
    for col in ("name", "size", "free", "attack", "vision", "max steps", "spawn"):
        table.add_column(col, no_wrap=col != "spawn")
    for r in rows:
        table.add_row(r["name"], f"{r['width']} x {r['height']}", str(r["free_cells"]),
                      f"{r['attack_range']:g}", f"{r['vision_range']:g}", str(r["max_steps"]),
                      r["spawn"])  # fmt: skip
    out.print(table)


@map_app.command("show")
def map_show(
    target: Annotated[str, typer.Argument(metavar="NAME|FILE", help="A map name or file.")],
) -> None:
    """Draw a map in the terminal and validate it (exit 1 with the error if invalid)."""
    from arena_cli.errors import MapError
    from arena_cli.mapfile import load_map

    try:
        m = load_map(target)
    except MapError as exc:
        raise fail(str(exc).replace("[", r"\["), 1) from None
    blue = {tuple(c) for c in m.blue_spawn.tolist()}
    red = {tuple(c) for c in m.red_spawn.tolist()}
    zones = m.spawn_rule != "anywhere"
    header = "".join(str(x % 10) for x in range(m.width))
    lines = [f"[bold]{m.name}[/]: {m.width} x {m.height}, {m.free_cells} free cells, attack "
             f"range {m.attack_range:g}, vision range {m.vision_range:g}, max steps "
             f"{m.max_steps}, spawn {m.spawn_rule}", f"    {header}"]  # fmt: skip
    for y in range(m.height):
        row = []
        for x in range(m.width):
            if m.walls[y, x]:
                row.append("[white on grey35]#[/]")
            elif zones and (x, y) in blue:
                row.append("[bold blue]b[/]")
            elif zones and (x, y) in red:
                row.append("[bold red]r[/]")
            else:
                row.append("[grey50].[/]")
        lines.append(f"{y:>3} " + "".join(row))
    out.print("\n".join(lines))
    out.print(f"[green]valid[/] ({m.source}, sha256 {m.sha256[:12]})")


@app.command("policies")
@handled
def policies_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the registered policies: built-in and installed plugins."""
    from arena_cli.errors import SpecError
    from arena_cli.registry import entries

    rows = []
    for name, entry in sorted(entries().items()):
        row = {"name": name, "package": entry.package, "version": entry.version,
               "target": entry.target, "builtin": entry.builtin}  # fmt: skip
        try:
            row["help"], row["status"] = entry.help(), "ok"
        except SpecError as exc:
            row["help"], row["status"] = str(exc), "error"
        rows.append(row)
    if as_json:
        out.print_json(json.dumps(rows))
        return
    from rich.table import Table

    table = Table(title="policies (entry-point group arena.policies)")
    for col in ("name", "origin", "help"):
        table.add_column(col)
    for r in rows:
        helptext = r["help"] if r["status"] == "ok" else f"[red]{r['help']}[/]"
        table.add_row(r["name"], f"{r['package']} {r['version']}", helptext)
    out.print(table)


@app.command("plot-paths")
@handled
def plot_paths_command(
    blue: Annotated[list[str], typer.Option(help="Blue policy spec; repeat to compare.")],
    out_png: Annotated[Path, typer.Option("--out", help="The PNG to write (a .csv beside it).")],
    red: Annotated[str, typer.Option(help="Red policy spec.")] = "stop",
    map_name: MapOption = "icra2019",
    seed: Annotated[int | None, typer.Option(help="Spawn of arena run --seed S's first match "
                                             "[default: 0].")] = None,
    spawn: Annotated[str | None, typer.Option(help='Spawn "x,y x,y x,y x,y" (blue1 blue2 '
                                              "red1 red2), instead of --seed.")] = None,
    steps: Annotated[int | None, typer.Option(help="Steps at most [default: the map's].")] = None,
    observability: Annotated[Observability, typer.Option(help="full or fused.")] = (
        Observability.full
    ),
) -> None:  # fmt: skip
    """Draw the paths that blue policies take from one spawn against a red policy (PNG + CSV)."""
    from arena_cli import atomic
    from arena_cli.arena import build_arena
    from arena_cli.errors import UsageError
    from arena_cli.mapfile import load_map
    from arena_cli.paths import parse_spawn, path_rows, play_paths, seeded_spawn

    if spawn is not None and seed is not None:
        raise UsageError("give --seed or --spawn, not both")
    if steps is not None and steps < 1:
        raise UsageError(f"--steps must be at least 1, got {steps}")
    if seed is not None and seed < 0:
        raise UsageError(f"--seed must be a non-negative integer, got {seed}")
    if out_png.suffix.lower() != ".png":
        raise UsageError(f"--out {out_png}: the figure is a PNG; name it something.png")
    arena = build_arena(load_map(map_name))
    if spawn is not None:
        match, cells = 0, parse_spawn(arena, spawn)
    else:
        match, cells = seeded_spawn(arena, seed or 0)
    runs = play_paths(arena, blue, red, cells, match, steps, observability.value)
    from arena_cli.plots import plot_paths

    plot_paths(arena, runs, red, out_png)
    csv_path = out_png.with_suffix(".csv")
    atomic.write_csv(csv_path, ("policy", "robot", "step", "x", "y"), path_rows(runs))
    for run in runs:
        out.print(f"{run.spec}: {run.outcome} after {run.steps} steps")
    out.print(f"wrote {out_png} and {csv_path}")


@app.command("check")
@handled
def check_command(
    baseline: Annotated[
        Path, typer.Argument(help="Baseline file (YAML).", metavar="BASELINE.yaml")
    ],
    do_update: Annotated[bool, typer.Option("--update", help="Record a new reference run into "
                                            "the file (explicitly, never silently).")] = False,
    workers: Annotated[int, typer.Option(help="Worker processes.")] = 1,
    report: Annotated[Path | None, typer.Option(help="Also write the verdicts as JSON.")] = None,
) -> None:  # fmt: skip
    """Replay recorded matchups; exit 1 when a team's success rate got significantly worse."""
    from rich.table import Table

    from arena_cli import atomic
    from arena_cli.check import compare as run_compare
    from arena_cli.check import load_baseline, update
    from arena_cli.errors import UsageError

    if workers < 1:
        raise UsageError(f"--workers must be at least 1, got {workers}")
    base = load_baseline(baseline)

    def told(m: Any) -> None:
        err.print(f"[dim]played {m.name}[/]")

    if do_update:
        update(base, workers, told)
        out.print(f"recorded {len(base.matchups)} reference runs into {baseline}")
        return
    verdicts = run_compare(base, workers, told)
    from rich import box

    table = Table(title=f"arena check {baseline}: level {base.level:g}, Holm over "
                        f"{len(verdicts)} tests, min effect {base.min_effect:g}",
                  box=box.SIMPLE_HEAD, pad_edge=False)  # fmt: skip
    table.add_column("matchup", ratio=1)
    for col in ("team", "base %", "now %", "diff [95% CI]", "p", "verdict"):
        table.add_column(col, justify="left" if col == "team" else "right", no_wrap=True)
    colours = {"worse": "bold red", "better": "green", "same": "dim", "changed": "yellow"}
    for v in verdicts:
        lo, hi = v.ci
        table.add_row(v.matchup, v.team, f"{100 * v.baseline:.1f}", f"{100 * v.current:.1f}",
                      f"{100 * (v.current - v.baseline):+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}]",
                      f"{v.p_adjusted:.3g}", f"[{colours[v.verdict]}]{v.verdict}[/]")  # fmt: skip
    out.print(table)
    if report is not None:
        atomic.write_json(report, {"baseline": str(baseline), "level": base.level,
                                   "min_effect": base.min_effect,
                                   "verdicts": [v.to_json() for v in verdicts]})  # fmt: skip
    worse = [v for v in verdicts if v.verdict == "worse"]
    if worse:
        names = ", ".join(f"{v.matchup} ({v.team})" for v in worse)
        raise fail(f"worse: {names}", 1)
    out.print("nothing got worse")


@app.command("check-policy")
@handled
def check_policy_command(
    spec: Annotated[str, typer.Argument(help="The policy spec to check, e.g. greedy:2.")],
    map_name: MapOption = "icra2019",
    opponent: Annotated[str, typer.Option(help="The red policy it plays.")] = "random",
) -> None:
    """Check a policy for plugin authors: it plays, is deterministic, and batch-independent."""
    from arena_cli.conformance import check_policy

    report = check_policy(spec, map_name, opponent=opponent)
    for problem in report.problems:
        err.print(f"[red]problem:[/] {problem}", markup=True)
    if not report.ok:
        raise fail(f"{spec}: {len(report.problems)} problem(s)", 1)
    out.print(f"{spec}: ok: plays, deterministic, batch-independent; "
              f"{report.ms_per_step:.2f} ms a step")  # fmt: skip


@app.command("bench")
@handled
def bench_command(
    quick: Annotated[bool, typer.Option("--quick", help="Fewer repeats (about a minute).")] = False,
    out_json: Annotated[Path, typer.Option("--out", help="Where to write the JSON results.")] = (
        Path("results/bench.json")
    ),
) -> None:  # fmt: skip
    """Measure engine, A*, DQN and training speed (medians over repeats in one run)."""
    import platform

    from rich.table import Table

    from arena_cli import atomic
    from arena_cli.bench import run_all

    def told(m: Any) -> None:
        err.print(f"[dim]{m.name}: {m.value:,.4g} {m.unit}[/]")

    measures = run_all(quick, told)
    from rich import box

    def num(x: float) -> str:
        return f"{x:,.0f}" if abs(x) >= 100 else f"{x:.3g}"

    table = Table(title=f"arena bench{' --quick' if quick else ''}: medians over repeats",
                  box=box.SIMPLE_HEAD, pad_edge=False)  # fmt: skip
    table.add_column("measure", ratio=1)
    for col in ("median", "p95", "unit", "n", "target"):
        table.add_column(col, justify="right" if col != "unit" else "left", no_wrap=True)
    for m in measures:
        mark = "" if m.met is None else (" [green]ok[/]" if m.met else " [red]missed[/]")
        table.add_row(m.name, num(m.value), "" if m.p95 is None else num(m.p95), m.unit,
                      str(m.repeats), f"{m.target}{mark}")  # fmt: skip
    out.print(table)
    atomic.write_json(out_json, {
        "arena_version": __version__, "quick": quick, "python": platform.python_version(),
        "machine": platform.machine(), "processor": platform.processor(),
        "cpus": __import__("os").cpu_count(), "measures": [m.to_json() for m in measures],
    })  # fmt: skip
    out.print(f"wrote {out_json}")


def _register_training() -> None:
    from arena_cli.train_cli import plot_training_command, train_command

    app.command("train")(handled(train_command))
    app.command("plot-training")(handled(plot_training_command))


_register_training()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
