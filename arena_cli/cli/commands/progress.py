"""Progress on stderr for long commands: a live bar in a terminal, plain lines elsewhere.

A CI log or `nohup` file gets a line at every tenth of the work and at least every 30 s
(done/total, rate, ETA), so a long job is never silent there; a terminal gets rich's bar.
"""

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from arena_cli.base.console import streams

LINE_EVERY_S = 30.0
TENTHS = 10  # a line at every tenth of the work


class PlainLines:
    """Progress as one line per tenth of the work (or per 30 s) on a stream that is no
    terminal."""

    def __init__(self, title: str, unit: str, clock: Callable[[], float] = time.monotonic):
        self.title, self.unit, self.clock = title, unit, clock
        self.started = clock()
        self.last_time = self.started
        self.last_tenth = -1
        self.first: int | None = None  # what was done already (a resumed job) at the start

    def update(self, done: int, total: int, extra: str = "") -> None:
        now = self.clock()
        if self.first is None:
            self.first = done
        tenth = TENTHS * done // total if total > 0 else TENTHS  # whole numbers: 300/1000 is 3
        due = now - self.last_time >= LINE_EVERY_S
        if not (due or tenth > self.last_tenth):
            return
        self.last_time, self.last_tenth = now, tenth
        from arena_cli.base.console import tell

        tell(self.line(done, total, now - self.started) + (f", {extra}" if extra else ""))

    def line(self, done: int, total: int, elapsed: float) -> str:
        rate = (done - (self.first or 0)) / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else None
        eta = "" if done >= total else f", eta {_duration(left)}"
        share = 100 * done / total if total else 100.0
        return (
            f"{self.title}: {done:,}/{total:,} {self.unit} ({share:.0f}%), {rate:,.1f}/s, "
            f"{_duration(elapsed)} elapsed{eta}"
        )


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "unknown"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def stderr_is_terminal() -> bool:
    try:
        return streams.err.file.isatty()
    except (AttributeError, ValueError):
        return False


@contextmanager
def progress_bar(
    title: str, total: int, quiet: bool, unit: str = "matches"
) -> Iterator[Callable[[int, int], None]]:
    """Yield `update(done, total)`; a bar disappears when the block ends, plain lines stay."""
    if quiet:
        yield lambda done, total: None
        return
    if not stderr_is_terminal():
        yield PlainLines(title, unit).update
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("{task.description}", markup=False, style="bold"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(unit),
        TextColumn("{task.fields[rate]:>8.1f}/s"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=streams.err, transient=True) as bar:
        task = bar.add_task(title, total=total, rate=0.0)

        def update(done: int, total: int) -> None:
            elapsed = bar.tasks[task].elapsed or 0.0
            bar.update(task, completed=done, total=total, rate=done / elapsed if elapsed else 0.0)

        yield update
