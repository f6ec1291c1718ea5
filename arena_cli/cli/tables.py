"""The tables commands print: one renderer that never cuts a value, and the same rows as CSV or
JSON for machines (`--format csv|json`).

A table that fits the terminal is drawn as columns. One that does not (an 80-column terminal
and a wide tournament standings table) is stacked instead: each row becomes a block of
`header  value` lines, so every number is shown whole. Piped output is never narrower than its
content (console.PIPE_WIDTH), so a log or a file always gets the columns.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

Row = dict[str, Any]


class Format(StrEnum):
    TABLE = "table"
    CSV = "csv"
    JSON = "json"


@dataclass(frozen=True)
class Column:
    """A shown column: its header and how a row's raw values are shown in it."""

    header: str
    show: Callable[[Row], str]
    right: bool = True
    wrap: bool = False  # free text (a policy's help) may fold onto more lines; numbers never
    style: Callable[[Row], str | None] | None = None
    long: str = ""  # the header when rows are stacked, where two "95% CI" could not be told apart

    @property
    def stacked_header(self) -> str:
        return self.long or self.header


@dataclass
class Table:
    """Rows of raw values (what CSV and JSON print) and the columns a person sees."""

    title: str
    columns: list[Column]
    rows: list[Row]
    notes: list[str] = field(default_factory=list)
    bold: Callable[[Row], bool] | None = None
    pooled_last: bool = False  # a rule above the last row (a run's `all`)
    compact: bool = False  # collapse the padding between columns


def emit(table: Table, fmt: Format | str = Format.TABLE) -> None:
    """Print `table` on stdout in the format asked for."""
    fmt = Format(fmt)
    if fmt is Format.JSON:
        sys.stdout.write(json.dumps(table.rows, indent=2, allow_nan=False) + "\n")
    elif fmt is Format.CSV:
        sys.stdout.write(as_csv(table.rows))
    else:
        render(table)


def after(line: str, fmt: Format | str, dim: bool = True) -> None:
    """A line that follows a table (what was written, the verdict): on stdout after a table,
    on stderr when stdout carries CSV or JSON, which must stay parseable."""
    from arena_cli.base.console import say, tell

    if Format(fmt) is Format.TABLE:
        say(line, "dim" if dim else None)
    else:
        tell(line, "dim" if dim else None)


def as_csv(rows: list[Row]) -> str:
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(keys)
    writer.writerows([_csv_value(row.get(k)) for k in keys] for row in rows)
    return text.getvalue()


def _csv_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return value


def render(table: Table) -> None:
    from arena_cli.base.console import plain, printable, streams

    console = streams.out
    cells = [[printable(col.show(row)) for col in table.columns] for row in table.rows]
    if needed_width(table, cells) <= console.width:
        console.print(_columns(table, cells))
    else:
        _stacked(table, cells)
    for note in table.notes:
        console.print(plain(note, "dim"))


def needed_width(table: Table, cells: list[list[str]]) -> int:
    """The columns' width with every value whole (free text at its longest word)."""
    from rich.cells import cell_len  # what a character takes on screen: 模 takes two

    total = 0
    for i, col in enumerate(table.columns):
        values = [row[i] for row in cells]
        if col.wrap:
            words = [w for v in values for w in v.split()] or [""]
            width = max(cell_len(col.header), *(cell_len(w) for w in words))
        else:
            width = max(cell_len(col.header), *(cell_len(v) for v in values), 0)
        total += width
    gap = 1 if table.compact else 2
    return total + gap * (len(table.columns) - 1)


def _columns(table: Table, cells: list[list[str]]) -> Any:
    from rich import box
    from rich.table import Table as RichTable

    from arena_cli.base.console import plain

    shown = RichTable(
        title=plain(table.title),
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=table.compact,
    )
    from rich.cells import cell_len

    for i, col in enumerate(table.columns):
        widest = max([cell_len(col.header), *(cell_len(row[i]) for row in cells)])
        shown.add_column(
            col.header,
            justify="right" if col.right else "left",
            no_wrap=not col.wrap,
            min_width=None if col.wrap else widest,
        )
    last = len(table.rows) - 1
    for n, (row, values) in enumerate(zip(table.rows, cells, strict=True)):
        shown.add_row(
            *(_styled(col, row, v) for col, v in zip(table.columns, values, strict=True)),
            style="bold" if table.bold and table.bold(row) else None,
            end_section=table.pooled_last and last > 0 and n == last - 1,
        )
    return shown


def _styled(col: Column, row: Row, value: str) -> Any:
    from arena_cli.base.console import plain

    return plain(value, _style(col, row))


def _stacked(table: Table, cells: list[list[str]]) -> None:
    """Each row as a block: its first value as a heading, then `header  value` lines."""
    from arena_cli.base.console import plain, streams

    console = streams.out
    console.print(plain(table.title, "italic"))
    pad = max((len(col.stacked_header) for col in table.columns[1:]), default=0)
    for row, values in zip(table.rows, cells, strict=True):
        console.print(plain(""))
        first = table.columns[0]
        console.print(plain(f"{first.stacked_header} {values[0]}", "bold"))
        for col, value in zip(table.columns[1:], values[1:], strict=True):
            line = f"  {col.stacked_header.ljust(pad)}  {value}"
            console.print(plain(line, _style(col, row)))
    if table.notes:
        console.print(plain(""))


def _style(col: Column, row: Row) -> str | None:
    return col.style(row) if col.style else None
