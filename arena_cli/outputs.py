"""The files a command will write, checked before it does any work.

No command replaces a file it did not write for this job: an existing file is refused unless
the user says `--overwrite`, and even then a command never writes over one of its own inputs,
over a file of a run, tournament or duel folder that the job itself keeps, or twice to one
file. A path that cannot be written (a folder, a FIFO, a parent that is a file) is refused too,
so a long job does not end in an error it could have given at the start (docs/rules.md
section 9: bad input, exit 2).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable, Sequence
from pathlib import Path

from arena_cli.errors import UsageError

#: A job folder is one that holds one of these info files.
JOB_INFO_FILES = ("run.json", "tournament.json", "duel.json")
#: What run, tournament and duel folders keep: another command never writes over these.
JOB_FILES = frozenset(
    {
        *JOB_INFO_FILES,
        "matches.csv",
        "summary.csv",
        "trace.jsonl",
        "standings.csv",
        "pairings.csv",
        "crosstable.csv",
        "crosstable.png",
        "sprt.csv",
        ".lock",
    }
)


def check_outputs(
    outputs: Sequence[tuple[str, Path]],
    inputs: Iterable[Path] = (),
    *,
    overwrite: bool = False,
    own: Iterable[Path] = (),
) -> None:
    """Refuse, before any work, outputs that would lose data or fail at the end.

    `outputs`: (the option that names it, the file); `inputs`: the files the command reads;
    `own`: files this same job wrote before (a resumed training's checkpoint and log), which
    it may replace without `--overwrite`.
    """
    read = [_identity(p) for p in inputs if Path(p).is_file()]
    mine = {_identity(p) for p in own}
    seen: dict[object, str] = {}
    for option, path in outputs:
        _check_writable(option, path)
        ident = _identity(path)
        if ident in seen:
            raise UsageError(
                f"{option} {path} is also {seen[ident]}: a command writes each file once; "
                "give them different names"
            )
        seen[ident] = f"{option} {path}"
        if ident in read:
            raise UsageError(f"{option} {path} is an input of this command; choose another name")
        if path.name in JOB_FILES and any((path.parent / n).is_file() for n in JOB_INFO_FILES):
            raise UsageError(
                f"{option} {path} would replace a file of the job folder {path.parent}; "
                "choose another name"
            )
        if path.exists() and ident not in mine and not overwrite:
            raise UsageError(
                f"{option} {path} already exists and this command did not write it for this "
                "job: choose another name, or pass --overwrite to replace it"
            )


def _check_writable(option: str, path: Path) -> None:
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):  # the parent is checked next
        mode = None
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot be checked ({exc.strerror})") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise UsageError(f"{option} {path} is a folder; give a file name")
    if mode is not None and not stat.S_ISREG(mode):
        raise UsageError(f"{option} {path} is not a regular file; give a file name")
    parent = _first_existing(path.parent)
    if not parent.is_dir():
        raise UsageError(f"{option} {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: {parent} cannot be written")


def _first_existing(folder: Path) -> Path:
    folder = folder if folder != Path("") else Path(".")
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def _identity(path: Path) -> object:
    """What tells two names of one file apart from two files: (device, inode) for a file that
    exists, else its absolute path with links resolved."""
    try:
        st = os.stat(path)
        return (st.st_dev, st.st_ino)
    except OSError:
        return str(Path(path).resolve())


def spec_files(specs: Iterable[str]) -> list[Path]:
    """The files that policy specs name (`dqn:model.pt`, `model.pt`, `sb3:ppo.zip`)."""
    found = []
    for spec in specs:
        for text in (spec, spec.partition(":")[2]):
            if text and Path(text).is_file():
                found.append(Path(text))
    return found
