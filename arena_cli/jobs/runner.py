"""The one runner: a job played chunk by chunk into a folder, resumable, whatever it computes.

`arena run`, `arena tournament` and `arena duel` are each a `FolderJob`: they say which chunks
to play (`plan`), what to write from the finished ones (`write_outputs`) and, for a duel,
when to stop (`decide`). The runner does the rest, the same way for all of them: one start
(`start`: every input checked before the folder is made) and one resume (`resume`: the info
file checked in full before anything is written); then it keeps the saved chunks that fit the
plan, plays the others on the backend, saves each one as it comes, looks at them in plan
order (so a decision falls at the same chunk for any workers or backend), and writes the
outputs and the info file also when stopped by Ctrl-C, a failing policy or a policy that
ignores its timeout.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, ClassVar, Protocol, Self

from arena_cli.base.errors import MapError, RunDirError, UsageError
from arena_cli.base.rules import Rules
from arena_cli.engine import guard
from arena_cli.engine.prepare import MapSource, describe_specs, read_map, read_map_at
from arena_cli.jobs import stops
from arena_cli.jobs.backends import backend_for, check_backend
from arena_cli.jobs.chunks import Chunk, ChunkOutcome, Job
from arena_cli.jobs.results import MatchRecord
from arena_cli.jobs.rundir import RunDir
from arena_cli.jobs.settings import Execution, JobSettings

Progress = Callable[[int, int], None]  # (matches done, matches planned)


@dataclass
class JobEnd:
    """How a job ended, and what its outputs summarised."""

    out: Path
    status: str  # complete | interrupted | failed
    matches_done: int
    summary: Any = None
    failure: str | None = None
    info: dict[str, Any] = field(default_factory=dict)


class FolderJob:
    """A resumable job: subclasses give the plan, the outputs and (optionally) a stop rule.

    A subclass is made as `cls(settings, execution, out, sources, info)` by `start` and by
    `resume`, and calls `setup` with the `Job` it plays."""

    info_name: ClassVar[str] = "run.json"
    command: ClassVar[str] = "arena run"
    settings_type: ClassVar[type[JobSettings]]
    # the files this job writes into its folder (checked before it plays: a folder where one
    # of them should be failed only after every match was played)
    own_files: ClassVar[tuple[str, ...]] = ("matches.csv", "summary.csv", "trace.jsonl")

    def setup(
        self, job: Job, out: Path, info: dict[str, Any], execution: Execution, fingerprint: str
    ) -> None:
        self.job, self.info, self.execution = job, info, execution
        self.fingerprint = chunk_fingerprint(fingerprint, job)
        self.dir = RunDir(Path(out).absolute())
        self.shown = Path(out)  # the folder as the user named it, for messages

    # the one lifecycle: start or resume, then play

    @classmethod
    def start(
        cls, settings: JobSettings, execution: Execution, out: Path | None, argv: list[str]
    ) -> Self:
        """A new job: every input checked, then its folder and info file made."""
        settings.check()
        execution.check()
        check_backend(execution)
        settings, sources, policies = cls.inputs(settings, execution.policy_timeout)
        out = Path(out) if out is not None else default_out(settings.folder_name())
        check_new_folder(out, cls.command)
        info = new_info(
            argv, settings, execution, **cls.map_records(settings, sources), policies=policies
        )
        start_folder(out, info, cls.info_name)
        return cls(settings, execution, out, sources, info)

    @classmethod
    def resume(cls, out: Path, execution: Execution) -> Self:
        """Continue a job; nothing is written until every check of its info file has passed."""
        execution.check()
        info = RunDir(out).read_info(cls.info_name)
        where = str(Path(out) / cls.info_name)
        settings = cls.settings_type.from_json(info.get("settings"), where)
        check_resumable(info, where, settings.fingerprint(), out)
        cls.check_recorded(settings, where)
        with working_directory(info.get("cwd")):
            names = list(settings.map_names)
            sources = recorded_maps(info, where, names, settings.lidar)
            recorded_policies(info, where, settings.roles(), sources, execution.policy_timeout)
        return cls(settings, execution, Path(out), sources, reopened(info, execution))

    @classmethod
    def inputs(
        cls, settings: Any, timeout: float | None
    ) -> tuple[Any, list[MapSource], dict[str, dict[str, Any]]]:
        """(the settings completed, the maps read, each role's policy described): every check
        of a job's inputs that needs no folder."""
        sources = [read_map(name, settings.lidar) for name in settings.map_names]
        check_distinct_maps(sources, settings.map_names)
        settings = cls.completed(settings, sources)
        roles = settings.roles()
        described = describe_specs(list(roles.values()), sources, timeout)
        return settings, sources, {role: described[spec] for role, spec in roles.items()}

    # what a subclass says

    @classmethod
    def completed(cls, settings: Any, sources: list[MapSource]) -> Any:
        """The settings with what the maps decide filled in (a run's max_steps)."""
        return settings

    @classmethod
    def map_records(cls, settings: Any, sources: list[MapSource]) -> dict[str, Any]:
        """What the info file records of the maps."""
        return {"maps": [s.describe() for s in sources]}

    @classmethod
    def check_recorded(cls, settings: Any, where: str) -> None:
        """Refuse settings read back that this job could not have written."""

    def plan(self) -> Iterator[Chunk]:
        raise NotImplementedError

    def n_chunks(self) -> int:
        return sum(1 for _ in self.plan())

    def total(self) -> int:
        return sum(c.size for c in self.plan())

    def write_outputs(self, finished: Iterable[tuple[Chunk, list[MatchRecord]]]) -> Any:
        raise NotImplementedError

    decides = False  # True: `decide` is asked after every chunk, in plan order
    stopped = False  # set while `write_outputs` runs: True for a stopped job (write quickly)

    def decide(self, chunk: Chunk, records: list[MatchRecord]) -> bool:
        """After `chunk` (in plan order): stop here? (A duel's SPRT.)"""
        return False

    # what every job shares

    def expect(self, chunk: Chunk) -> tuple[int, Any, Rules]:
        """(max_steps, the map's walls if records carry positions, the rules) of a chunk's
        matches."""
        m = self.job.matchups[chunk.matchup]
        return m.max_steps, (self.job.maps[m.map].spec().walls if m.trace else None), m.rules

    def load(self, chunk: Chunk) -> list[MatchRecord] | None:
        return self.dir.load(chunk, self.fingerprint, *self.expect(chunk))

    def play(self, progress: Progress | None = None) -> JobEnd:
        """Play what is not saved yet, then write the outputs (also when stopped)."""
        with self.dir.lock():
            return self._play(progress)

    def _play(self, progress: Progress | None) -> JobEnd:
        self.dir.check_files((self.info_name, *self.own_files))
        with working_directory(self.info.get("cwd")):
            saved = self.dir.saved_keys()
            kept = {c.key for c in self.plan() if c.key in saved and self.load(c) is not None}
            # on disk too, once the folder passed every check (a refused resume leaves the
            # last attempt's status and failure): a resumed job's outputs are rewritten from
            # here on, and its info file must not go on describing the last attempt's if
            # arena is killed before it ends
            self.dir.write_info(self.info, self.info_name)
            done = sum(c.size for c in self.plan() if c.key in kept)
            total = self.total()
            if progress:
                progress(done, total)
            n_todo = self.n_chunks() - len(kept)
            backend = backend_for(self.execution, n_todo)
            base = [done]

            def on_step(chunk: Chunk, finished: int) -> None:
                if progress:
                    progress(base[0] + finished, total)

            played = backend.play(self.job, (c for c in self.plan() if c.key not in kept), on_step)
            unsaved: dict[str, list[MatchRecord]] = {}
            status, failure, last = "complete", None, None

            def stuck(detail: str, interrupted: bool) -> str:
                """A policy ignored its deadline or Ctrl-C: keep what is finished, say where."""
                chunk = getattr(backend, "current", None)
                if chunk is not None:
                    detail += f" while playing {self.where(chunk)}"
                if interrupted:
                    kept = self.finish("interrupted", None, {}, None)
                    return self.failure_message(replace(kept, failure=detail))
                return self.failure_message(self.finish("failed", detail, {}, None))

            try:
                with guard.when_stuck(stuck):
                    for chunk in self.plan():
                        if chunk.key in kept:
                            records = self.load(chunk) if self.decides else []
                        else:
                            outcome: ChunkOutcome = next(played)
                            if outcome.failure:
                                status, failure = "failed", outcome.failure
                                unsaved[outcome.chunk.key] = outcome.records
                                break
                            self.dir.save(outcome, self.fingerprint)
                            records = outcome.records
                            done += chunk.size
                            base[0] = done
                            if progress:
                                progress(done, total)
                        if self.decides and self.decide(chunk, records or []):
                            last = chunk
                            break
                        guard.raise_if_stopped()
            except KeyboardInterrupt:
                status = "interrupted"
            finally:
                with stops.held_back() as noted:
                    played.close()  # stops the workers at once if we left early
                if noted and status == "complete":
                    status = "interrupted"
        return self.finish(status, failure, unsaved, last)

    def finished(
        self, unsaved: dict[str, list[MatchRecord]], last: Chunk | None
    ) -> Iterator[tuple[Chunk, list[MatchRecord]]]:
        """Every finished chunk in plan order, up to `last` (where a duel decided)."""
        for chunk in self.plan():
            records = unsaved.get(chunk.key)
            if records is None:
                records = self.load(chunk)
            if records:
                yield chunk, records
            if last is not None and chunk.key == last.key:
                return

    def finish(
        self,
        status: str,
        failure: str | None,
        unsaved: dict[str, list[MatchRecord]],
        last: Chunk | None,
    ) -> JobEnd:
        """Write the outputs from every finished chunk, then the info file that describes them.

        The info file says "running" until the outputs are written and gets its status last,
        so whatever stops arena midway, it never describes files that are not there. A stop
        signal during a complete job's final write makes it a stopped one; a stopped job
        writes only what is quick (`stopped`: a tournament skips its bootstrap and heat map),
        with stop signals and alarms held back (`stops.held_back`), so a stop takes seconds.
        """
        if status == "complete":
            self.stopped = False
            try:
                summary, counted = self._write(unsaved, last)
                guard.raise_if_stopped()  # a stop whose interrupt a finalizer dropped
            except KeyboardInterrupt:
                status = "interrupted"
            except OSError as exc:  # a full disk: the info file must not go on saying running
                return self._unwritten(exc, unsaved, last)
            else:  # not under the `except`: once the info is final, nothing writes again
                with stops.held_back():
                    return self._conclude(status, failure, summary, counted, last)
        self.stopped = True
        with stops.held_back():
            try:
                summary, counted = self._write(unsaved, last)
            except OSError as exc:
                return self._unwritten(exc, unsaved, last)
            return self._conclude(status, failure, summary, counted, last)

    def _unwritten(
        self, exc: OSError, unsaved: dict[str, list[MatchRecord]], last: Chunk | None
    ) -> JobEnd:
        """The outputs could not be written: the info file says so (if it still can be
        written), and the saved chunks stay for a resume once there is room."""
        where = f"{exc.filename}: " if exc.filename else ""
        failure = f"{where}{exc.strerror or exc}"
        counted = sum(len(records) for _, records in self.finished(unsaved, last))
        with stops.held_back():
            return self._conclude("failed", failure, None, counted, last)

    def _write(self, unsaved: dict[str, list[MatchRecord]], last: Chunk | None) -> tuple[Any, int]:
        """(the outputs' summary, the matches they hold)."""
        counted = [0]

        def counting() -> Iterator[tuple[Chunk, list[MatchRecord]]]:
            for chunk, records in self.finished(unsaved, last):
                counted[0] += len(records)
                yield chunk, records

        return self.write_outputs(counting()), counted[0]

    def _conclude(
        self, status: str, failure: str | None, summary: Any, counted: int, last: Chunk | None
    ) -> JobEnd:
        """The info file with the status of the outputs just written; the chunks dropped."""
        if status == "complete" and last is None and counted != self.total():
            status = "failed"
            failure = (
                f"only {counted:,} of the {self.total():,} planned matches were found "
                "at the end (were chunk files removed while it played?)"
            )
        self.info.update(status=status, matches_done=counted, finished_utc=now_utc())
        self.info.pop("failure", None)
        if failure:
            self.info["failure"] = failure
        self.dir.write_info(self.info, self.info_name)
        if status == "complete":
            self.dir.drop_chunks(self.plan())
        return JobEnd(self.shown, status, counted, summary, failure, self.info)

    def where(self, chunk: Chunk) -> str:
        m = self.job.matchups[chunk.matchup]
        span = f"matches {chunk.start}-{chunk.stop - 1}"
        return f"{m.label}, {span}" if m.label else f"round {chunk.round}, {span}"

    def failure_message(self, outcome: JobEnd) -> str:
        return (
            f"{outcome.failure}; {outcome.matches_done} finished matches kept in {outcome.out} "
            f"(continue with {self.command} --resume {outcome.out})"
        )


def chunk_fingerprint(settings_sha256: str, job: Job) -> str:
    """What a saved chunk must have been played with: the settings, and the content of every
    map and checkpoint that decides its matches (the settings name those by path only)."""
    decided_by = {
        "settings": settings_sha256,
        "maps": sorted(job.maps),
        "checkpoints": sorted(job.pinned.items()),
    }
    return hashlib.sha256(json.dumps(decided_by, sort_keys=True).encode()).hexdigest()


def default_out(name: str, now: datetime | None = None) -> Path:
    """results/<UTC time>-<name>, made unique if two jobs start in one second."""
    now = now or datetime.now(UTC)
    base = Path("results") / f"{now.strftime('%Y%m%dT%H%M%SZ')}-{name}"
    out, n = base, 1
    while out.exists():
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


def check_distinct_maps(sources: list[MapSource], given: tuple[str, ...]) -> None:
    """Refuse one map given twice under two spellings (its name and its path, two paths): it
    would be played twice and counted twice in the ratings."""
    first: dict[str, str] = {}
    for source, name in zip(sources, given, strict=True):
        if source.sha256 in first:
            raise UsageError(
                f"--map {name} is the same map as --map {first[source.sha256]} (the same "
                f"sha256, {source.sha256[:12]}...); give it once"
            )
        first[source.sha256] = name


class Named(Protocol):
    name: str
    sha256: str


#: The map and round of the rows pooled over every map of a suite: no map's label.
POOLED = "all"


def map_labels(maps: Sequence[Named]) -> list[str]:
    """Each map as the files name it: its name; where maps share a name, or one of several maps
    is named `all` (the pooled rows' label), the name and the first 8 hex digits of its sha256
    (`name@1a2b3c4d`), so that their rows can be told apart."""
    names = [m.name for m in maps]

    def clashes(name: str) -> bool:
        return names.count(name) > 1 or (name == POOLED and len(names) > 1)

    return [f"{m.name}@{m.sha256[:8]}" if clashes(m.name) else m.name for m in maps]


def check_new_folder(out: Path, command: str) -> None:
    """Refuse an output folder that exists and holds anything (before any work is done)."""
    RunDir(out).check_new(f"continue it with {command} --resume {out}")


def new_info(argv: list[str], settings: Any, execution: Any, **records: Any) -> dict[str, Any]:
    """A new job's info file: what every job records, with its own `records` (its maps and
    policies) in the middle."""
    from arena_cli import __version__

    return {
        "arena_version": __version__,
        "command": argv,
        "cwd": os.getcwd(),
        "settings": settings.to_json(),
        "settings_sha256": settings.fingerprint(),
        **records,
        "execution": execution.to_json(),
        "started_utc": now_utc(),
        "status": "running",
    }


def start_folder(out: Path, info: dict[str, Any], info_name: str) -> None:
    """Create a new job's folder and write its info file."""
    folder = RunDir(out)
    folder.create()
    folder.write_info(info, info_name)


def reopened(info: dict[str, Any], execution: Any) -> dict[str, Any]:
    """A checked info file made ready to play on: running again, on this execution, without
    the last attempt's failure (this attempt writes its own)."""
    info["status"] = "running"
    info["execution"] = execution.to_json()
    info.pop("failure", None)
    return info


def check_resumable(info: dict[str, Any], where: str, fingerprint: str, out: Path) -> None:
    """The checks every resume makes before it writes anything."""
    from arena_cli import __version__

    if info.get("arena_version") != __version__:
        raise RunDirError(
            f"{where}: started with arena {str(info.get('arena_version'))[:20]}, this is arena "
            f"{__version__}: finish it with the arena it started with, or start it again"
        )
    if info.get("settings_sha256") != fingerprint:
        raise RunDirError(
            f"{where}: its settings were edited since the run started (their sha256 "
            "differs); resuming would mix two runs"
        )
    if info.get("status") == "complete":
        kind = Path(where).stem  # run, tournament or duel, from its info file's name
        raise RunDirError(f"{out} holds a complete {kind}; there is nothing to resume")


def recorded_maps(
    info: dict[str, Any], where: str, names: list[str], lidar: str = ""
) -> list[MapSource]:
    """The maps a job's info file records, read again and checked against their sha256."""
    recorded = info.get("maps", [info.get("map")]) if "maps" in info else [info.get("map")]
    if not isinstance(recorded, list) or len(recorded) != len(names):
        raise RunDirError(f"{where}: its map records do not fit its settings")
    check_map_records(names, recorded, info.get("cwd"), where)
    sources = []
    for item, name in zip(recorded, names, strict=True):
        if not isinstance(item, dict) or not isinstance(item.get("sha256"), str):
            raise RunDirError(f"{where}: no record of map {name}")
        try:
            source = read_map_at(str(item.get("source", "")), name, lidar)
        except MapError as exc:
            raise RunDirError(f"{where}: the job's map {name}: {exc}") from None
        if source.sha256 != item["sha256"]:
            raise RunDirError(
                f"{where}: map {item.get('source')} changed since the run started "
                "(its sha256 differs); resuming would mix two maps"
            )
        sources.append(source)
    return sources


def check_map_records(names: Sequence[str], records: Sequence[Any], cwd: Any, where: Any) -> None:
    """Refuse an info file whose map records are not, in order, the maps its settings name:
    an edited list would put one map's matches under another's name, or play one twice."""
    for k, (name, record) in enumerate(zip(names, records, strict=True)):
        if not isinstance(record, dict) or not same_map(name, record, cwd):
            source = record.get("source") if isinstance(record, dict) else None
            raise RunDirError(
                f"{where}: map {k + 1} of the {len(names)} is {name} in its settings but "
                f"{str(source)[:200]} in its map records; the two disagree, so this is not "
                "an info file arena wrote (was it edited?)"
            )


def same_map(name: str, record: dict[str, Any], cwd: Any) -> bool:
    """Whether a map as the settings name it (`gen:3`, a shipped name, a path from the job's
    working folder `cwd`) is the map that an info file's `record` describes (its `source`:
    `gen:N`, or the file's absolute path)."""
    source = record.get("source")
    if not isinstance(source, str):
        return False
    if name == source or name == record.get("shipped"):
        return True
    if not os.path.isabs(source):
        return False
    given = os.path.join(cwd if isinstance(cwd, str) else os.getcwd(), name)
    return os.path.normpath(given) == source or os.path.realpath(given) == source


def recorded_policies(
    info: dict[str, Any],
    where: str,
    specs: dict[str, str],
    maps: list[MapSource],
    timeout: float | None,
) -> dict[str, dict[str, Any]]:
    """Each policy made again; a checkpoint whose sha256 changed is refused.

    `specs` maps the key under which the info file records a policy to its spec.
    """
    now = describe_specs(list(specs.values()), maps, timeout)
    then = info.get("policies")
    for key, spec in specs.items():
        before = then.get(key) if isinstance(then, dict) else None
        if not isinstance(before, dict):
            raise RunDirError(f"{where}: no record of the {key} policy")
        if now[spec].get("sha256") != before.get("sha256"):
            raise RunDirError(
                f"{where}: the {key} checkpoint changed since the run started "
                "(its sha256 differs); resuming would mix two policies"
            )
    return now


def pinned(policies: Any) -> dict[str, str]:
    """spec -> sha256 of each policy that records one (a checkpoint), from an info file's
    `policies`: workers check every policy they make against it."""
    found = {}
    for desc in (policies or {}).values() if isinstance(policies, dict) else ():
        if isinstance(desc, dict) and isinstance(desc.get("sha256"), str):
            found[str(desc.get("spec"))] = desc["sha256"]
    return found


def now_utc() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


@contextmanager
def working_directory(path: Any) -> Iterator[None]:
    """Run in the folder a job started in, so relative paths in its specs mean the same."""
    if not isinstance(path, str) or not path or not os.path.isdir(path):
        yield
        return
    before = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(before)
