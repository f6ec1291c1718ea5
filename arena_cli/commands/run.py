"""`arena run`: rounds of matches between two policies, with success-rate tables."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.codes import Observability
from arena_cli.commands.options import (
    BackendOption,
    LidarOption,
    ObservabilityOption,
    PolicyTimeoutOption,
    SchedulerOption,
    WorkersOption,
    default,
    given_on_command_line,
    run_option,
)
from arena_cli.settings import Execution, RunSettings

SETTING_OPTIONS = [
    "blue",
    "red",
    "map_name",
    "rounds",
    "matches",
    "seed",
    "max_steps",
    "observability",
    "lidar",
    "out_dir",
    "trace",
]


def register(app: typer.Typer) -> None:
    from arena_cli.commands.common import handled

    app.command("run")(handled(run))


def run(
    ctx: typer.Context,
    blue: Annotated[str | None, run_option("blue")] = None,
    red: Annotated[str | None, run_option("red")] = None,
    map_name: Annotated[str, run_option("map", "--map")] = default(RunSettings, "map"),
    rounds: Annotated[int, run_option("rounds")] = default(RunSettings, "rounds"),
    matches: Annotated[int, run_option("matches")] = default(RunSettings, "matches"),
    seed: Annotated[int, run_option("seed")] = default(RunSettings, "seed"),
    max_steps: Annotated[int | None, run_option("max_steps")] = None,
    observability: ObservabilityOption = default(RunSettings, "observability"),
    lidar: LidarOption = default(RunSettings, "lidar"),
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    out_dir: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder [default: results/<UTC time>-<blue>-vs-<red>]."),
    ] = None,
    trace: Annotated[bool, run_option("trace", "--trace")] = False,
    resume: Annotated[
        Path | None, typer.Option(help="Continue the interrupted run in this folder.")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar and no table.")] = False,
) -> None:
    """Play rounds of matches between two policies and write success-rate tables."""
    from arena_cli.commands.common import fail
    from arena_cli.commands.options import execution as checked
    from arena_cli.console import say
    from arena_cli.runs import Run, check_resume_options, failure_error

    execution = checked(workers, policy_timeout, backend, scheduler)
    if resume is not None:
        check_resume_options(given_on_command_line(ctx, SETTING_OPTIONS), resume)
        job = Run.resume(resume, execution)
    else:
        missing = [k for k, v in (("--blue", blue), ("--red", red)) if v is None]
        if missing:
            raise fail(f"arena run needs {' and '.join(missing)} (a policy spec such as astar)", 2)
        settings = RunSettings(
            blue=blue,  # type: ignore[arg-type]
            red=red,  # type: ignore[arg-type]
            map=map_name,
            rounds=rounds,
            matches=matches,
            seed=seed,
            max_steps=max_steps,
            observability=Observability(observability),
            lidar=lidar,
            trace=trace,
        )
        job = Run.start(settings, execution, out_dir, ["arena", *sys.argv[1:]])
    from arena_cli.commands.progress import progress_bar

    s = job.settings
    with progress_bar(f"{s.blue} vs {s.red}", s.total, quiet) as update:
        outcome = job.play(update)
    if not quiet:
        print_summary(job, outcome.summary)
    say(f"wrote {outcome.out}", None if quiet else "dim")
    if outcome.status == "failed":
        raise failure_error(job, outcome)
    if outcome.status == "interrupted":
        raise fail(
            f"interrupted: {outcome.matches_done} finished matches kept in {outcome.out}; "
            f"continue with arena run --resume {outcome.out}",
            130,
        )


def print_summary(job: Any, summary: list[Any]) -> None:
    from rich import box
    from rich.table import Table

    from arena_cli.console import plain, streams

    s = job.settings
    title = (
        f"{s.blue} (blue) vs {s.red} (red) on {job.map.name}, seed {s.seed}, "
        f"{s.observability} observability"
    )
    table = Table(title=plain(title), box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    for name in (
        "round",
        "matches",
        "blue %",
        "95% CI",
        "red %",
        "95% CI",
        "draws",
        "timeouts",
        "steps",
    ):
        table.add_column(name, justify="right", no_wrap=True)
    for row in summary:
        (bl, bh), (rl, rh) = row.blue_ci, row.red_ci
        table.add_row(
            str(row.round),
            str(row.matches),
            f"{100 * row.blue_rate:.1f}",
            f"{100 * bl:.1f}-{100 * bh:.1f}",
            f"{100 * row.red_rate:.1f}",
            f"{100 * rl:.1f}-{100 * rh:.1f}",
            str(row.draws),
            str(row.timeouts),
            f"{row.mean_steps:.1f}",
            style="bold" if row.round == "all" else None,
            end_section=len(summary) > 1 and row is summary[-2],
        )
    streams.out.print(table)
    streams.out.print(plain("success: 2 vs 1 at the final step, with 95% Wilson intervals", "dim"))
