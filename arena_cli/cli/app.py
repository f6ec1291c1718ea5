"""The `arena` command line: the app, its one error path, and the registry of commands.

Each command lives in `arena_cli/cli/commands/`. Diagnostics go to stderr, data to stdout; the
commands import their heavy modules inside their functions, so `arena --help` stays fast.
The library raises typed errors; `commands.common.handled` turns each into one line and its
exit code.
"""

import sys
from typing import Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup

from arena_cli.base.console import error_line, say


class OneLineErrors(TyperGroup):
    """Usage errors (a bad option value, an unknown option) as one line on stderr, exit 2.

    The commands are listed from `arena_cli.cli.commands.COMMANDS` and each is built when it
    is first asked for: `arena --help` lists them from their short help alone."""

    listing = False  # True while this group's own help is written

    def list_commands(self, ctx: Any) -> list[str]:
        from arena_cli.cli.commands import COMMANDS

        return [*COMMANDS, *(n for n in super().list_commands(ctx) if n not in COMMANDS)]

    def get_command(self, ctx: Any, name: str) -> Any:
        from arena_cli.cli.commands import COMMANDS, build, short_help

        if name not in COMMANDS or name in self.commands:
            return super().get_command(ctx, name)
        if self.listing:  # its line in the list needs its short help, not its module
            return TyperCommand(name, short_help=short_help(name))
        self.commands[name] = build(name, new_app)
        return self.commands[name]

    def resolve_command(self, ctx: Any, args: list[str]) -> Any:
        try:
            return super().resolve_command(ctx, args)
        except Exception as exc:  # no such command: suggest from every command, built or not
            message = getattr(exc, "message", None)
            if isinstance(message, str) and args:
                import difflib

                said = message.split(". Did you mean", 1)[0].rstrip(".")
                near = difflib.get_close_matches(args[0], self.list_commands(ctx))
                exc.message = said + (
                    f". Did you mean {', '.join(repr(m) for m in near)}?" if near else "."
                )
            raise

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self.listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self.listing = False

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


def new_app(**extra: Any) -> typer.Typer:
    """A typer app as arena's commands are built in: the app, and each command's own."""
    return typer.Typer(
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,  # help texts say [default: ...] literally
        **extra,
    )


app = new_app(
    name="arena",
    cls=OneLineErrors,
    help="Tournaments and benchmarks for multi-robot strategy (RoboMaster AI Challenge).",
    no_args_is_help=True,
)


def version_callback(value: bool) -> None:
    if value:
        from arena_cli import __version__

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
