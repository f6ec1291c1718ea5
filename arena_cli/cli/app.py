"""The `arena` command line: the app, its one error path, and the registry of commands.

Each command lives in `arena_cli/cli/commands/`. Diagnostics go to stderr, data to stdout; the
commands import their heavy modules inside their functions, so `arena --help` stays fast.
The library raises typed errors; `commands.common.handled` turns each into one line and its
exit code.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer
from typer.core import TyperGroup

from arena_cli import __version__
from arena_cli.base.console import error_line, say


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
                error_line("aborted")
                sys.exit(1)
            message, code = getattr(exc, "format_message", None), getattr(exc, "exit_code", None)
            if not (callable(message) and isinstance(code, int)):
                raise
            ctx = getattr(exc, "ctx", None)
            hint = f" (see {ctx.command_path} --help)" if ctx is not None else ""
            error_line(f"{' '.join(message().split())}{hint}")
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


def version_callback(value: bool) -> None:
    if value:
        say(f"arena {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=version_callback,
            is_eager=True,
            help="Print the version and exit.",
        ),
    ] = False,
) -> None:
    """Tournaments and benchmarks for multi-robot strategy (RoboMaster AI Challenge)."""


def _register() -> None:
    from arena_cli.cli.commands import register

    register(app)


_register()


def main() -> None:
    from arena_cli.engine import guard

    # Ctrl-C, SIGTERM and SIGHUP stop arena (finished work is kept); a policy that raises
    # KeyboardInterrupt itself is a crashing policy, not a stop.
    with guard.interrupt_handlers():
        try:
            app()
        except SystemExit as done:  # what arena decided; a plugin's atexit hook cannot change it
            code = done.code
            guard.keep_exit_code(code if isinstance(code, int) else 0 if code is None else 1)
            raise


if __name__ == "__main__":
    main()
