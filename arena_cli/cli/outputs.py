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

from arena_cli.base.errors import UsageError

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
        "by-map.csv",  # a duel over several maps (arena_cli.jobs.duel.DUEL_BY_MAP)
        "standings-by-map.csv",  # a tournament over several maps (jobs.map_standings)
        ".lock",
    }
)
#: A folder of a job folder whose every file the job keeps (a tournament's per-map heat maps).
JOB_FOLDERS = frozenset({"crosstables"})


def check_outputs(
    outputs: Sequence[tuple[str, Path]],
    inputs: Iterable[Path] = (),
    *,
    overwrite: bool = False,
    own: Iterable[tuple[str, Path]] = (),
) -> None:
    """Refuse, before any work, outputs that would lose data or fail at the end.

    `outputs`: (the option that names it, the file); `inputs`: the files the command reads;
    `own`: (option, file) pairs that this same job wrote before and that option may replace
    without `--overwrite` (a resumed training's checkpoint, the default report of a folder).
    """
    read = [_identity(where(p)) for p in inputs if Path(p).is_file()]
    mine = {(option, _identity(where(p))) for option, p in own}
    seen: dict[object, str] = {}
    for option, given in outputs:
        path = where(given)  # the file the write will reach: `a/nope/../b` is `a/b`
        _check_writable(option, given, path)
        ident = _identity(path)
        if ident in seen:
            raise UsageError(
                f"{option} {given} is also {seen[ident]}: a command writes each file once; "
                "give them different names"
            )
        seen[ident] = f"{option} {given}"
        if (option, ident) in mine:
            continue
        if ident in read:
            raise UsageError(f"{option} {given} is an input of this command; choose another name")
        job = _job_folder_of(path)
        if job is not None:
            raise UsageError(
                f"{option} {given} would replace a file of the job folder {job}; "
                "choose another name"
            )
        if os.path.lexists(path) and not overwrite:
            raise UsageError(
                f"{option} {given} already exists and this command did not write it for this "
                "job: choose another name, or pass --overwrite to replace it"
            )


def _job_folder_of(path: Path) -> Path | None:
    """The job folder that keeps `path` (one of its JOB_FILES, or a file of one of its
    JOB_FOLDERS), or None."""

    def is_job(folder: Path) -> bool:
        return any((folder / n).is_file() for n in JOB_INFO_FILES)

    if path.name in JOB_FILES and is_job(path.parent):
        return path.parent
    if path.parent.name in JOB_FOLDERS and is_job(path.parent.parent):
        return path.parent.parent
    return None


def where(path: Path) -> Path:
    """The file a write to `path` reaches: its folder with links and `..` resolved as the
    kernel will once the missing folders are made, and its own name (a write replaces a link
    itself, never its target)."""
    path = Path(path)
    return Path(os.path.realpath(path.parent)) / path.name


def _check_writable(option: str, given: Path, path: Path) -> None:
    if path.name in ("", ".", ".."):
        raise UsageError(f"{option} {given} is a folder; give a file name")
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):  # the parent is checked next
        mode = None
    except OSError as exc:
        raise UsageError(f"{option} {given}: cannot be checked ({exc.strerror})") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise UsageError(f"{option} {given} is a folder; give a file name")
    if mode is not None and not stat.S_ISREG(mode):
        raise UsageError(f"{option} {given} is not a regular file; give a file name")
    parent = _first_existing(Path(given).parent)
    if not parent.is_dir():
        raise UsageError(f"{option} {given}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {given}: {parent} cannot be written")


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
    """The files that policy specs name (`dqn:model.pt`, `model.pt`, `sb3:ppo.zip`), a shipped
    checkpoint's name included (`dqn:model1.pt` is a file of the installed package)."""
    from importlib import resources

    shipped = Path(str(resources.files("arena_cli.policies") / "checkpoints"))
    found = []
    for spec in specs:
        for text in (spec, spec.partition(":")[2]):
            if text and Path(text).is_file():
                found.append(Path(text))
            elif text and (shipped / text).is_file():
                found.append(shipped / text)
    return found


def map_files(names: Iterable[str]) -> list[Path]:
    """The files that map names or paths name (a shipped map's name included)."""
    import warnings

    from arena_cli.base.errors import MapError
    from arena_cli.world.mapfile import resolve_map

    found = []
    for name in names:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # reading the map says it, once
                found.append(resolve_map(name))
        except (MapError, OSError, ValueError):
            continue  # reading the map gives its own error, later and in one line
    return found
