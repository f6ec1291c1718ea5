"""Tournaments (SPEC sections 5-6): rounds of matches, played in fixed chunks, by any workers.

A run is cut into chunks of at most `batch` matches of one round. The cut depends only on the
settings, never on the number of workers, and every match depends only on its own seed, so
results are identical, bit for bit, for any number of workers. Each finished chunk is saved
(atomically) under `DIR/.chunks/`, which is what `--resume` continues from.
"""

from __future__ import annotations

import json
import multiprocessing
import shutil
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from arena_cli import __version__, atomic
from arena_cli.arena import Arena, build_arena
from arena_cli.engine import OBSERVABILITY, OUTCOMES, PolicyCrash, match_spawn, play_batch
from arena_cli.errors import PolicyFailure, RunDirError, UsageError
from arena_cli.mapfile import MapSpec, parse_map, resolve_map
from arena_cli.policy import Policy
from arena_cli.registry import describe_policy, make_policy
from arena_cli.results import MatchRecord, SummaryRow, write_outputs
from arena_cli.seeds import match_seed

BATCH = 100
CHUNKS_DIR = ".chunks"


@dataclass(frozen=True)
class RunSettings:
    """Everything that decides a run's results."""

    blue: str
    red: str
    map: str = "icra2019"
    rounds: int = 5
    matches: int = 100
    seed: int = 0
    max_steps: int | None = None  # None: the map's own
    observability: str = "full"
    trace: bool = False
    batch: int = BATCH

    def check(self) -> None:
        for name in ("rounds", "matches", "batch"):
            if getattr(self, name) < 1:
                raise UsageError(f"--{name} must be at least 1, got {getattr(self, name)}")
        if self.seed < 0:
            raise UsageError(f"--seed must be a non-negative integer, got {self.seed}")
        if self.max_steps is not None and self.max_steps < 1:
            raise UsageError(f"--max-steps must be at least 1, got {self.max_steps}")
        if self.observability not in OBSERVABILITY:
            raise UsageError(f"--observability must be one of {', '.join(OBSERVABILITY)}")


@dataclass(frozen=True)
class Chunk:
    round: int
    start: int
    stop: int

    @property
    def key(self) -> str:
        return f"round-{self.round:04d}-match-{self.start:06d}"


@dataclass
class ChunkOutcome:
    chunk: Chunk
    records: list[MatchRecord]  # every match, or on failure the ones finished before it
    failure: str | None = None


@dataclass
class RunOutcome:
    out: Path
    records: list[MatchRecord]
    summary: list[SummaryRow]
    status: str  # complete | interrupted | failed
    failure: str | None = None
    info: dict[str, Any] = field(default_factory=dict)


def plan_chunks(settings: RunSettings) -> list[Chunk]:
    return [
        Chunk(r, start, min(start + settings.batch, settings.matches))
        for r in range(settings.rounds)
        for start in range(0, settings.matches, settings.batch)
    ]


# Per-process caches, so a worker loads a map or a checkpoint once, not once per chunk.
_POLICIES: dict[tuple[str, str], Policy] = {}
_ARENAS: dict[tuple[bytes, str], Arena] = {}


def _arena(map_raw: bytes, map_source: str) -> Arena:
    if (map_raw, map_source) not in _ARENAS:  # parsing costs ~2 ms, every chunk would pay it
        _ARENAS[(map_raw, map_source)] = build_arena(parse_map(map_raw, map_source))
    return _ARENAS[(map_raw, map_source)]


def _policy(team: str, spec: str) -> Policy:
    if (team, spec) not in _POLICIES:
        _POLICIES[(team, spec)] = make_policy(spec)
    return _POLICIES[(team, spec)]


def fresh_policies(settings: RunSettings) -> dict[str, Policy]:
    """Make both policies now (a bad spec fails here) and let this process's chunks use them."""
    made = {team: make_policy(getattr(settings, team)) for team in ("blue", "red")}
    _POLICIES.update({(team, getattr(settings, team)): p for team, p in made.items()})
    return made


def play_chunk(
    map_raw: bytes,
    map_source: str,
    settings: RunSettings,
    chunk: Chunk,
    on_step: Callable[[int], None] | None = None,
) -> ChunkOutcome:
    """Play one chunk's matches in lockstep (runs in a worker process or in-process)."""
    arena = _arena(map_raw, map_source)
    seeds = [match_seed(settings.seed, chunk.round, m) for m in range(chunk.start, chunk.stop)]
    blue, red = _policy("blue", settings.blue), _policy("red", settings.red)
    try:
        result = play_batch(
            arena, blue, red, seeds,
            observability=settings.observability,
            max_steps=settings.max_steps,
            trace=settings.trace,
            on_step=on_step,
        )  # fmt: skip
        done, failure = None, None
    except PolicyCrash as crash:
        result, done = crash.finished, crash.done
        spec = settings.blue if crash.team == "blue" else settings.red
        m = chunk.start + crash.row
        failure = (
            f"policy {spec} ({crash.team}) {crash.detail} in round {chunk.round}, match {m} "
            f"(seed {seeds[crash.row]})"
        )
    records = []
    for row, seed in enumerate(seeds):
        if done is not None and not done[row]:
            continue
        positions = result.positions(arena, row).tolist() if settings.trace else None
        records.append(
            MatchRecord(
                round=chunk.round,
                match=chunk.start + row,
                seed=seed,
                outcome=OUTCOMES[result.outcome[row]],
                steps=int(result.steps[row]),
                blue_success=bool(result.blue_success[row]),
                red_success=bool(result.red_success[row]),
                positions=positions,
            )
        )
    return ChunkOutcome(chunk, records, failure)


class RunDir:
    """A run's folder: run.json, the saved chunks, and the output files."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    @property
    def run_json(self) -> Path:
        return self.path / "run.json"

    @property
    def chunks_dir(self) -> Path:
        return self.path / CHUNKS_DIR

    def saved(self) -> dict[str, list[MatchRecord]]:
        found = {}
        if self.chunks_dir.is_dir():
            for file in sorted(self.chunks_dir.glob("*.json")):
                try:
                    data = json.loads(file.read_text())
                    found[file.stem] = [MatchRecord.from_json(r) for r in data["records"]]
                except (ValueError, KeyError, TypeError):
                    continue  # an unreadable chunk is simply played again
        return found

    def save(self, outcome: ChunkOutcome) -> None:
        data = {"records": [r.to_json() for r in outcome.records]}
        atomic.write_text(self.chunks_dir / f"{outcome.chunk.key}.json", json.dumps(data))


def default_out(settings: RunSettings, now: datetime | None = None) -> Path:
    now = now or datetime.now(UTC)
    stamp = now.strftime("%Y%m%dT%H%M%SZ")

    def clean(spec: str) -> str:
        return "".join(c if c.isalnum() or c in "-_.=" else "_" for c in Path(spec).name)[:40]

    base = Path("results") / f"{stamp}-{clean(settings.blue)}-vs-{clean(settings.red)}"
    out, n = base, 1
    while out.exists():  # two runs started in the same second
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


class Tournament:
    """Prepares, plays and writes one run; `start` for a new run, `resume` to continue one."""

    def __init__(self, settings: RunSettings, out: Path, map_spec: MapSpec, map_raw: bytes,
                 info: dict[str, Any]) -> None:  # fmt: skip
        self.settings, self.dir, self.map, self.map_raw = settings, RunDir(out), map_spec, map_raw
        self.info = info

    @classmethod
    def start(cls, settings: RunSettings, out: Path | None, argv: list[str]) -> Tournament:
        settings.check()
        path = resolve_map(settings.map)
        raw = path.read_bytes()
        spec = parse_map(raw, str(path))
        arena = build_arena(spec)  # fails now, on the map, rather than in a worker
        # a map on which no spawn avoids a 2 vs 1 fails here, before any file is written
        match_spawn(arena, match_seed(settings.seed, 0, 0))
        policies = fresh_policies(settings)
        out = Path(out) if out is not None else default_out(settings)
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise RunDirError(
                f"{out} already exists and is not empty: continue it with "
                f"arena run --resume {out}, or choose another --out"
            )
        resolved = asdict(settings)
        resolved["max_steps"] = settings.max_steps or spec.max_steps
        info = {
            "arena_version": __version__,
            "command": argv,
            "settings": resolved,
            "base_seed": settings.seed,
            "map": {"name": spec.name, "source": str(path), "sha256": spec.sha256},
            "policies": {
                team: describe_policy(getattr(settings, team), policies[team])
                for team in ("blue", "red")
            },
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "status": "running",
        }
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirError(f"cannot create output folder {out}: {exc.strerror}") from None
        run = cls(RunSettings(**resolved), out, spec, raw, info)
        atomic.write_json(run.dir.run_json, info)
        return run

    @classmethod
    def resume(cls, out: Path) -> Tournament:
        run_json = Path(out) / "run.json"
        try:
            info = json.loads(run_json.read_text())
            settings = RunSettings(**info["settings"])
        except FileNotFoundError:
            raise RunDirError(f"{out} holds no run.json, so there is no run to resume") from None
        except (ValueError, KeyError, TypeError) as exc:
            raise RunDirError(f"{run_json}: not a run.json that arena wrote ({exc})") from None
        if info.get("status") == "complete":
            raise RunDirError(f"{out} holds a complete run; there is nothing to resume")
        source = Path(info["map"]["source"])
        if not source.is_file():  # e.g. a shipped map, now in another installation
            source = resolve_map(settings.map)
        raw = source.read_bytes()
        spec = parse_map(raw, str(source))
        if spec.sha256 != info["map"]["sha256"]:
            raise RunDirError(
                f"{out}: map {info['map']['source']} changed since the run started "
                "(its sha256 differs); resuming would mix two maps"
            )
        for team, policy in fresh_policies(settings).items():
            now = describe_policy(getattr(settings, team), policy)
            then = info["policies"][team]
            if now.get("sha256") != then.get("sha256"):
                raise RunDirError(
                    f"{out}: the {team} checkpoint changed since the run started "
                    "(its sha256 differs); resuming would mix two policies"
                )
        info["status"] = "running"
        info.pop("failure", None)  # the last attempt's; this one writes its own
        return cls(settings, Path(out), spec, raw, info)

    def play(self, workers: int = 1, progress: Callable[[int, int], None] | None = None
             ) -> RunOutcome:  # fmt: skip
        """Play the chunks not yet saved, then write the output files (also when stopped)."""
        if workers < 1:
            raise UsageError(f"--workers must be at least 1, got {workers}")
        chunks = plan_chunks(self.settings)
        total = self.settings.rounds * self.settings.matches
        saved = self.dir.saved()
        todo = [c for c in chunks if c.key not in saved or len(saved[c.key]) != c.stop - c.start]
        kept = {c.key: saved[c.key] for c in chunks if c.key not in {t.key for t in todo}}
        done = sum(len(v) for v in kept.values())
        if progress:
            progress(done, total)
        partial: list[MatchRecord] = []
        failure, status = None, "complete"
        try:
            outcomes = play_chunks(self.map_raw, self.map.source, self.settings, todo, workers,
                                   progress, done, total)  # fmt: skip
            for outcome in outcomes:
                if outcome.failure:
                    failure, status, partial = outcome.failure, "failed", outcome.records
                    break
                self.dir.save(outcome)
                kept[outcome.chunk.key] = outcome.records
                done += len(outcome.records)
                if progress:
                    progress(done, total)
        except KeyboardInterrupt:
            status = "interrupted"
        records = [r for recs in kept.values() for r in recs] + partial
        summary = write_outputs(self.dir.path, records, self.settings.trace)
        self.info.update(
            status=status,
            matches_done=len(records),
            finished_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        )
        if failure:
            self.info["failure"] = failure
        atomic.write_json(self.dir.run_json, self.info)
        if status == "complete":
            shutil.rmtree(self.dir.chunks_dir, ignore_errors=True)
        return RunOutcome(self.dir.path, records, summary, status, failure, self.info)


def play_chunks(
    map_raw: bytes,
    map_source: str,
    settings: RunSettings,
    todo: list[Chunk],
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    done: int = 0,
    total: int = 0,
) -> Iterator[ChunkOutcome]:
    """Yield each chunk's outcome: in this process, or in `workers` spawned processes."""
    if workers == 1 or len(todo) <= 1:
        for chunk in todo:
            base = done

            def on_step(finished: int, base: int = base) -> None:
                if progress:
                    progress(base + finished, total)

            outcome = play_chunk(map_raw, map_source, settings, chunk, on_step)
            done += len(outcome.records)
            yield outcome
        return
    # spawn, not fork: safe beside torch's threads, and the same on every platform
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=context,
                             initializer=_ignore_sigint) as pool:  # fmt: skip
        pending: set[Future] = {
            pool.submit(play_chunk, map_raw, map_source, settings, c) for c in todo
        }
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: f.result().chunk.key):
                    yield future.result()
        finally:
            for future in pending:
                future.cancel()


def failure_error(outcome: RunOutcome) -> PolicyFailure:
    return PolicyFailure(
        f"{outcome.failure}; {len(outcome.records)} finished matches kept in {outcome.out} "
        f"(continue with arena run --resume {outcome.out})"
    )


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which saves what is finished and stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
