"""Options several commands share, with their help, defaults and limits from one place."""

from __future__ import annotations

from dataclasses import MISSING, fields
from typing import Annotated, Any

import typer

from arena_cli.base.codes import Observability
from arena_cli.cli.tables import Format
from arena_cli.jobs.settings import Backend, Execution, RunSettings, option_help, option_limits


def default(cls: type, name: str) -> Any:
    """A settings dataclass field's default: the one source of a command's default."""
    value = next(f.default for f in fields(cls) if f.name == name)
    assert value is not MISSING
    return value


def run_option(name: str, flag: str | None = None, **extra: Any) -> Any:
    return typer.Option(
        *([flag] if flag else []),
        help=option_help(RunSettings, name),
        **option_limits(RunSettings, name),
        **extra,
    )


def execution_option(name: str) -> Any:
    return typer.Option(help=option_help(Execution, name), **option_limits(Execution, name))


MapOption = Annotated[str, typer.Option("--map", help="A shipped map's name or a map file.")]
ObservabilityOption = Annotated[Observability, run_option("observability")]
LidarOption = Annotated[str, run_option("lidar", metavar="NAME=VALUE,...")]
WorkersOption = Annotated[int, execution_option("workers")]
PolicyTimeoutOption = Annotated[float, execution_option("policy_timeout")]
BackendOption = Annotated[Backend, execution_option("backend")]
SchedulerOption = Annotated[str | None, execution_option("scheduler")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print the table as JSON.")]
CsvOption = Annotated[bool, typer.Option("--csv", help="Print the table as CSV.")]
OverwriteOption = Annotated[
    bool,
    typer.Option(
        "--overwrite",
        help="Replace output files that exist already (never an input, nor a job folder's "
        "own files).",
    ),
]


def execution(
    workers: int, policy_timeout: float, backend: Backend, scheduler: str | None
) -> Execution:
    """The checked execution settings of a command's options."""
    done = Execution(
        workers=workers,
        policy_timeout=policy_timeout,
        backend=Backend(backend),
        scheduler=scheduler,
    )
    done.check()
    return done


def given_on_command_line(ctx: typer.Context, names: list[str]) -> list[str]:
    """The options among `names` that the user typed (not left at their defaults)."""
    # compared by name: typer vendors its own click, whose enum is not click's
    flags = {p.name: p.opts[0] for p in ctx.command.params if p.opts}
    given = []
    for n in names:
        source = ctx.get_parameter_source(n)
        if source is not None and source.name == "COMMANDLINE":
            given.append(flags.get(n, "--" + n.replace("_", "-")))  # as the user typed it
    return given


def table_format(as_json: bool, as_csv: bool) -> Format:
    """How a command prints its table: --json or --csv for machines, else for people."""
    if as_json and as_csv:
        from arena_cli.base.errors import UsageError

        raise UsageError("give --json or --csv, not both")
    return Format.JSON if as_json else Format.CSV if as_csv else Format.TABLE
