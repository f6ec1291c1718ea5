"""Options several commands share, with their help, defaults and limits from one place."""

from dataclasses import MISSING, fields
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.base.codes import Observability
from arena_cli.cli.tables import Format
from arena_cli.jobs.settings import (
    Backend,
    Execution,
    RunSettings,
    option_help,
    option_limits,
)


def default(cls: type, name: str) -> Any:
    """A settings dataclass field's default: the one source of a command's default."""
    value = next(f.default for f in fields(cls) if f.name == name)
    assert value is not MISSING
    return value


def setting_option(cls: type, name: str, *flags: str, **extra: Any) -> Any:
    """An option for a settings field: its help and limits from the field's declaration."""
    return typer.Option(*flags, help=option_help(cls, name), **option_limits(cls, name), **extra)


def setting_argument(cls: type, name: str, **extra: Any) -> Any:
    """An argument for a settings field (a policy spec): its help from the declaration."""
    return typer.Argument(help=option_help(cls, name), **extra)


def run_option(name: str, flag: str | None = None, **extra: Any) -> Any:
    return setting_option(RunSettings, name, *([flag] if flag else []), **extra)


def execution_option(name: str) -> Any:
    return setting_option(Execution, name)


MapOption = Annotated[str, typer.Option("--map", help="A shipped map's name or a map file.")]
SuiteMapOption = Annotated[
    str,
    typer.Option(
        "--map",
        help="A shipped map's name, a map file, gen:N, or a suite: gen:A..B, a folder or a "
        "glob (one figure a map).",
    ),
]
ObservabilityOption = Annotated[Observability, run_option("observability")]
LidarOption = Annotated[str, run_option("lidar", metavar="NAME=VALUE,...")]
RulesOption = Annotated[str, run_option("rules", "--rules", metavar="stag-hunt|combat[:...]")]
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


# What a resumed job may be told: how to play (Execution) and how to show it, never what to
# play, which its info file holds.
KEPT_ON_RESUME = frozenset(
    {
        *(f.name for f in fields(Execution)),
        *("resume", "quiet", "as_json", "as_csv"),
        "crosstable_per_map",  # what a tournament draws of its results, not what it plays
    }
)
OutOption = Annotated[
    Path | None, typer.Option("--out", help="Output folder [default: results/<UTC time>-...].")
]
ResumeOption = Annotated[
    Path | None, typer.Option(help="Continue the stopped tournament or duel in this folder.")
]


def refuse_settings_on_resume(ctx: typer.Context, resume: Path, info_name: str) -> None:
    """--resume takes every setting from the job's info file: refuse any given beside it."""
    from arena_cli.base.errors import UsageError

    given = []
    for p in ctx.command.params:
        source = ctx.get_parameter_source(p.name) if p.name else None
        if p.name in KEPT_ON_RESUME or source is None or source.name != "COMMANDLINE":
            continue
        given.append(p.opts[0] if p.param_type_name == "option" else p.metavar or p.name.upper())
    if given:
        raise UsageError(
            f"--resume takes every setting from {resume}/{info_name}; drop {', '.join(given)}"
        )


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
