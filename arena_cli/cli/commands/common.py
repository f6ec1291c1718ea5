"""What every command shares: the one path from the library's typed errors to one line."""

import functools
import sys
import warnings
from collections.abc import Callable
from typing import Any

import typer

from arena_cli.base.console import error_line, warning_line
from arena_cli.base.errors import ArenaError, ArenaWarning


def fail(message: str, code: int) -> typer.Exit:
    error_line(message)
    return typer.Exit(code)


def given_once(*names: str) -> type:
    """A command class whose options `names` (parameter names) may each be given once: click
    keeps the last of a repeated single-value option and drops the others without a word, so
    `--map gen:0..1 --map gen:1` would play gen:1 only. A repeat is one line and exit 2."""
    from typer.core import TyperCommand

    class GivenOnce(TyperCommand):
        def make_parser(self, ctx: Any) -> Any:
            parser = super().make_parser(ctx)
            parse = parser.parse_args

            def recording(args: list[str]) -> Any:
                opts, rest, order = parse(args=args)
                ctx.meta["arena.given"] = [p.name for p in order]  # one entry a use
                return opts, rest, order

            parser.parse_args = recording  # type: ignore[method-assign]
            return parser

        def invoke(self, ctx: Any) -> Any:
            given = ctx.meta.get("arena.given", [])
            for p in self.params:
                if p.name in names and given.count(p.name) > 1:
                    flag = p.opts[0]
                    raise fail(
                        f"{flag} is given {given.count(p.name)} times, and arena "
                        f"{ctx.info_name} takes one (a suite such as gen:0..9, a folder or a "
                        f"glob names several maps): give {flag} once",
                        2,
                    )
            return super().invoke(ctx)

    return GivenOnce


def handled(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn the library's typed errors into one line on stderr and the error's exit code."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from arena_cli.engine import guard

        with warnings.catch_warnings(), guard.when_stuck(_stuck_line):
            warnings.simplefilter("default", ArenaWarning)
            warnings.showwarning = _show_warning
            try:
                return func(*args, **kwargs)
            except ArenaError as exc:
                raise fail(str(exc), exc.exit_code) from None
            except OSError as exc:  # a folder that cannot be written, a disk that is full
                where = f"{exc.filename}: " if exc.filename else ""
                raise fail(f"{where}{exc.strerror or exc}", 1) from None
            except KeyboardInterrupt:
                raise fail("interrupted", 130) from None

    return wrapper


def _stuck_line(detail: str, interrupted: bool) -> str:
    """What to print when a policy outside any run folder ignores its deadline or Ctrl-C."""
    return f"interrupted: {detail}" if interrupted else detail


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """warnings.showwarning's signature: arena's own as one line, the rest as Python prints."""
    if issubclass(category, ArenaWarning):
        warning_line(str(message))
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))
