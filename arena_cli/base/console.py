"""The one pair of consoles: data on stdout, diagnostics on stderr.

Every text that comes from a user or a plugin (a spec, a path, an exception's message) is
printed as plain text, never parsed as rich markup, so `runs/[bold]x` prints as written.
When a stream is not a terminal (a pipe, a CI log) tables are sized to their content instead
of being wrapped at 80 columns.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:  # rich is imported on the first line printed: `arena --help` prints none
    from rich.console import Console
    from rich.text import Text

PIPE_WIDTH = 10_000  # wide enough that no table is wrapped; tables are as wide as their content


def _width(stream: TextIO) -> int | None:
    try:
        return None if stream.isatty() else PIPE_WIDTH
    except (AttributeError, ValueError):
        return PIPE_WIDTH


class _Streams:
    """Consoles bound to the current sys.stdout / sys.stderr (tests swap those streams)."""

    def _console(self, stderr: bool) -> Console:
        from rich.console import Console

        stream = sys.stderr if stderr else sys.stdout
        return Console(
            file=stream,
            stderr=stderr,
            highlight=False,
            width=_width(stream),
            soft_wrap=True,
            emoji=False,
        )

    @property
    def out(self) -> Console:
        return self._console(False)

    @property
    def err(self) -> Console:
        return self._console(True)


streams = _Streams()


_CONTROL = {c: ascii(chr(c))[1:-1] for c in (*range(32), *range(127, 160)) if chr(c) not in "\n\t"}


def printable(text: str) -> str:
    """`text` with every control character but a newline or a tab written as its escape
    (`\x1b`): a message that quotes a policy, a file or a spec cannot drive the terminal."""
    return text.translate(_CONTROL)


def plain(text: object, style: str | None = None) -> Text:
    """Text shown exactly as written (no markup; control characters escaped), optionally
    styled."""
    from rich.text import Text

    return Text(printable(str(text)), style=style or "")


def say(text: object, style: str | None = None) -> None:
    """A line of data on stdout, printed as written."""
    streams.out.print(plain(text, style))


def tell(text: object, style: str | None = None) -> None:
    """A line of diagnostics on stderr, printed as written."""
    streams.err.print(plain(text, style))


def error_line(message: str) -> None:
    from rich.text import Text

    line = Text()
    line.append("error:", style="bold red")
    line.append(" " + printable(message))
    streams.err.print(line)


def warning_line(message: str) -> None:
    from rich.text import Text

    line = Text()
    line.append("warning:", style="yellow")
    line.append(" " + printable(message))
    streams.err.print(line)
