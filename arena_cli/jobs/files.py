"""Bounded readers of the files in a job's folder: JSON (run.json, tournament.json, a chunk)
and small CSV tables (summary.csv, standings.csv, pairings.csv). Nothing read is trusted: each
reader has a size limit and fails with one line (RunDirError) naming the file.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from arena_cli.base.errors import RunDirError

TABLE_LIMIT = 64 << 20  # summary.csv, standings.csv, pairings.csv: far above any real one


def read_json(path: Path, limit: int) -> Any:
    """A JSON file read with a size limit; RunDirError with one line if it is not JSON."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read(limit + 1)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > limit:
        raise RunDirError(f"{path}: over {limit:,} bytes, not a file arena wrote")
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise RunDirError(f"{path}: not valid JSON ({type(exc).__name__})") from None


def read_table(path: Path, columns: tuple[str, ...]) -> list[dict[str, str]]:
    """A small CSV that arena wrote, with a size limit; every listed column must be there."""
    if not path.is_file():
        raise RunDirError(f"{path} is missing: this folder's results were never written")
    try:
        with open(path, "rb") as handle:
            raw = handle.read(TABLE_LIMIT + 1)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > TABLE_LIMIT:
        raise RunDirError(f"{path}: over {TABLE_LIMIT:,} bytes, not a file arena wrote")
    try:
        # newline="": a quoted cell may hold a line break (str.splitlines would also split
        # at \x1c, \x85, \u2028 and the like)
        reader = csv.DictReader(io.StringIO(raw.decode("utf-8"), newline=""))
        rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise RunDirError(f"{path}: not a CSV file arena wrote ({type(exc).__name__})") from None
    missing = [c for c in columns if c not in (reader.fieldnames or [])]
    if missing:
        raise RunDirError(f"{path}: no column {missing[0]!r}; not a file arena wrote")
    for k, row in enumerate(rows, start=2):
        if None in row or any(v is None for v in row.values()):
            raise RunDirError(f"{path}, line {k}: not as many cells as columns")
    return rows
