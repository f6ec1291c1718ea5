"""Writes that never leave a half-written file: a temporary file beside the target, then rename.

An error while writing (a full disk, a folder that cannot be written) is raised as OSError
naming the target file, not the temporary one.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # what open() would give; mkstemp alone gives 0600


@contextmanager
def open_binary(path: Path) -> Iterator[IO[bytes]]:
    """A handle on a temporary file that replaces `path` when the block ends without error."""
    path = Path(path)
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write ({exc.strerror or exc})", str(path)) from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


@contextmanager
def open_text(path: Path) -> Iterator[IO[str]]:
    with open_binary(path) as raw:
        text = io.TextIOWrapper(raw, encoding="utf-8", newline="")
        yield text
        text.flush()
        text.detach()


class _Stage:
    """Files written to temporaries beside their targets, renamed together on `commit`."""

    def __init__(self) -> None:
        self.done: list[tuple[str, Path]] = []

    def __call__(self, path: Path, data: bytes) -> None:
        path = Path(path)
        try:
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            self.done.append((tmp, path))
            os.fchmod(fd, _MODE)
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as exc:
            raise OSError(exc.errno, f"cannot write ({exc.strerror or exc})", str(path)) from None

    def commit(self) -> None:
        for tmp, path in self.done:
            os.replace(tmp, path)
        self.done = []


@contextmanager
def staged(paths: list[Path]) -> Iterator[_Stage]:
    """Write several files all or nothing (as far as renames go): a write that fails leaves
    every target as it was."""
    stage = _Stage()
    try:
        yield stage
    finally:
        for tmp, _ in stage.done:  # not committed: nothing replaced
            Path(tmp).unlink(missing_ok=True)


def write_bytes(path: Path, data: bytes) -> None:
    with open_binary(path) as handle:
        handle.write(data)


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def write_json(path: Path, data: Any) -> None:
    write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    with open_text(path) as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)
