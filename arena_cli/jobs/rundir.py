"""A job's folder: run.json (or tournament.json), the saved chunks under `.chunks/`, and the
checks of a folder that a command reads.

Nothing read back is trusted. A chunk file counts only if it is exactly the chunk the plan
expects (its fingerprint of the settings, maps and checkpoints; round, match range, every seed
and every record checked against the rules); anything else is played again. run.json is read
with a size limit and validated before a resume writes anything.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # not on POSIX: no lock, as before
    fcntl = None  # type: ignore[assignment]

from arena_cli.base import atomic
from arena_cli.base.errors import RunDirError, UsageError
from arena_cli.base.limits import MAX_CHUNK_FILE_BYTES, MAX_FILE_BYTES
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import match_seed
from arena_cli.jobs.chunks import Chunk, ChunkOutcome
from arena_cli.jobs.files import read_json
from arena_cli.jobs.results import MatchRecord, RecordError

CHUNKS_DIR = ".chunks"
CHUNK_FORMAT = "arena-chunk"


class RunDir:
    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    @property
    def chunks_dir(self) -> Path:
        return self.path / CHUNKS_DIR

    def check_new(self, resume_hint: str) -> None:
        """Refuse an output folder that exists and is not empty (nothing is overwritten)."""
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise RunDirError(
                f"{self.path} already exists and is not empty: {resume_hint}, or "
                "choose another --out"
            )

    def create(self) -> None:
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirError(f"cannot create output folder {self.path}: {exc.strerror}") from None

    def read_info(self, name: str = "run.json") -> dict[str, Any]:
        """The folder's run.json (or tournament.json) as a mapping, or RunDirError."""
        path = self.path / name
        if not self.path.exists():
            raise RunDirError(f"{self.path}: no such folder")
        if not self.path.is_dir():
            raise RunDirError(f"{self.path} is a file, not a folder that arena wrote")
        if not path.is_file():
            raise RunDirError(f"{self.path} holds no {name}, so there is nothing to resume")
        return read_info_json(self.path, name)

    def write_info(self, info: dict[str, Any], name: str = "run.json") -> None:
        atomic.write_json(self.path / name, info)

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the folder's lock while playing: two arenas playing one folder would each
        delete the other's chunks when it finished."""
        if fcntl is None:
            yield
            return
        path = self.path / ".lock"
        try:
            # never through a link: a planted `.lock` link would have arena create or
            # truncate a file outside the folder
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            if path.is_symlink():
                raise RunDirError(
                    f"{path} is a link; a run folder's lock must be its own (remove the link)"
                ) from None
            raise RunDirError(f"{path}: cannot open the folder's lock ({exc.strerror})") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise RunDirError(
                f"{path} is not a regular file; a run folder's lock must be (remove it)"
            )
        handle = os.fdopen(fd, "r+")
        try:
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                raise RunDirError(
                    f"{self.path} is being played by another arena right now (its "
                    "lock is held): wait for it, or stop it first"
                ) from None
            yield
        finally:
            handle.close()

    def _chunks(self) -> Path:
        """The chunks folder, refused if it is a link: arena never follows one there."""
        if self.chunks_dir.is_symlink():
            raise RunDirError(
                f"{self.chunks_dir} is a link; a run folder's chunks must be its "
                "own (remove the link)"
            )
        return self.chunks_dir

    def chunk_file(self, chunk: Chunk) -> Path:
        return self._chunks() / f"{chunk.key}.json"

    def save(self, outcome: ChunkOutcome, fingerprint: str) -> None:
        c = outcome.chunk
        data = {
            "format": CHUNK_FORMAT,
            "fingerprint": fingerprint,
            "matchup": c.matchup,
            "round": c.round,
            "start": c.start,
            "stop": c.stop,
            "seed": c.seed,
            "records": [r.to_json() for r in outcome.records],
        }
        atomic.write_text(self.chunk_file(c), json.dumps(data, separators=(",", ":")))

    def saved_keys(self) -> set[str]:
        """The keys of the chunk files saved; RunDirError for a chunk's name that is not a
        file (saving the chunk again there would fail only after it was played)."""
        if not self._chunks().is_dir():
            if os.path.lexists(self.chunks_dir):
                raise RunDirError(
                    f"{self.chunks_dir} is not a folder; a run folder's chunks go there (remove it)"
                )
            return set()
        found = set()
        for p in self.chunks_dir.glob("*.json"):
            if p.is_symlink():
                continue  # never followed: it is played and saved again in its place
            if not p.is_file():
                raise RunDirError(f"{p} is not a file; a run folder's chunks are (remove it)")
            found.add(p.stem)
        return found

    def check_files(self, names: tuple[str, ...]) -> None:
        """RunDirError for any of the folder's own files that is a folder or another thing
        that is not a file (a link is replaced, never followed)."""
        for name in names:
            path = self.path / name
            if os.path.lexists(path) and not path.is_symlink() and not path.is_file():
                raise RunDirError(
                    f"{path} is not a file; arena writes its {name} there (remove it)"
                )

    def load(
        self,
        chunk: Chunk,
        fingerprint: str,
        max_steps: int,
        walls: Any = None,
        rules: Rules = STAG_HUNT,
    ) -> list[MatchRecord] | None:
        """The saved records of exactly this chunk, or None (absent, or not fitting the plan)."""
        path = self.chunk_file(chunk)
        if not path.is_file() or path.is_symlink():
            return None
        try:
            data = read_json(path, MAX_CHUNK_FILE_BYTES)
        except RunDirError:
            return None
        return chunk_records(data, chunk, fingerprint, max_steps, walls, rules)

    def drop_chunks(self, chunks: Iterable[Chunk]) -> None:
        """Delete the planned chunk files (and their temporaries), then the folder if empty."""
        folder = self._chunks()
        if not folder.is_dir():
            return
        for chunk in chunks:
            (folder / f"{chunk.key}.json").unlink(missing_ok=True)
        for stray in folder.glob(".*.json.*.tmp"):
            stray.unlink(missing_ok=True)
        with contextlib.suppress(OSError):  # something that is not ours is there: leave it
            os.rmdir(folder)


def chunk_records(
    data: Any,
    chunk: Chunk,
    fingerprint: str,
    max_steps: int,
    walls: Any = None,
    rules: Rules = STAG_HUNT,
) -> list[MatchRecord] | None:
    """The records of a chunk file if it is exactly `chunk` of this run, else None."""
    if not isinstance(data, dict) or data.get("format") != CHUNK_FORMAT:
        return None
    header = {
        "fingerprint": fingerprint,
        "matchup": chunk.matchup,
        "round": chunk.round,
        "start": chunk.start,
        "stop": chunk.stop,
        "seed": chunk.seed,
    }
    if any(data.get(k) != v or type(data.get(k)) is not type(v) for k, v in header.items()):
        return None
    raw = data.get("records")
    if not isinstance(raw, list) or len(raw) != chunk.size:
        return None
    records = []
    try:
        for i, item in enumerate(raw):
            r = MatchRecord.from_json(item, max_steps, walls, rules)
            m = chunk.start + i
            if (r.round, r.match, r.seed) != (
                chunk.round,
                m,
                match_seed(chunk.seed, chunk.round, m),
            ):
                return None
            records.append(r)
    except RecordError:
        return None
    return records


def read_info_json(folder: Path, name: str = "run.json") -> dict[str, Any]:
    """A folder's run.json (or tournament.json) as a mapping, or RunDirError."""
    data = read_json(folder / name, MAX_FILE_BYTES)
    if not isinstance(data, dict):
        raise RunDirError(f"{folder / name}: not a {name} that arena wrote")
    return data


def checked_folder(path: Path) -> Path:
    """`path`, if it is a folder; UsageError if it is missing or a file."""
    if not path.exists():
        raise UsageError(f"{path}: no such folder")
    if not path.is_dir():
        raise UsageError(f"{path} is not a folder")
    return path


def not_a_folder(path: Path, wanted: str) -> str:
    """Why `path` is not the kind of folder a command reads, naming what it is if known."""
    kinds = (("tournament.json", "tournament"), ("duel.json", "duel"), ("run.json", "run"))
    for name, kind in kinds:
        if (path / name).is_file():
            return f"{path} is a {kind} folder; this command reads a {wanted} folder"
    files = "run.json" if wanted == "run" else "run.json or tournament.json"
    return f"{path} is not a {wanted} folder (it holds no {files})"
