"""Chunks: the unit of work that every job (run, check, tournament, duel) is cut into.

A chunk is up to `batch` matches of one matchup and one round, played in lockstep. The cut
depends only on the settings, never on the number of workers or the backend, and every match
depends only on its own seed, so results are identical, bit for bit, however the chunks are
played. Plans are generated lazily: a job of a billion matches costs no memory up front.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace

from arena_cli.base.codes import FirstTwoVsOne, Observability, Outcome, Team
from arena_cli.base.errors import ArenaError, ArenaWarning, MapError
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import BatchResult, PolicyCrash, play_batch
from arena_cli.engine.prepare import MapSource
from arena_cli.engine.registry import make_policy
from arena_cli.jobs.results import MatchRecord
from arena_cli.world.arena import Arena


@dataclass(frozen=True)
class Matchup:
    """Two specs in their colours on one map, under one set of rules: what a chunk plays."""

    blue: str
    red: str
    map: str  # the map's sha256, a key into Job.maps
    max_steps: int
    observability: Observability = Observability.FULL
    trace: bool = False
    label: str = ""  # how failures name it ("astar vs stop on icra2019, colours swapped")
    paired: bool = False  # a tournament's: failures name the spawn pair, not round and match
    rules: Rules = STAG_HUNT


def paired_matchups(
    a: tuple[str, str],
    b: tuple[str, str],
    source: MapSource,
    shown: str,
    max_steps: int,
    observability: Observability,
    rules: Rules,
) -> tuple[Matchup, Matchup]:
    """A pairing's two matchups on one map, A blue then B blue, for (spec, name) pairs: what a
    tournament and a league play, spawn pair by spawn pair."""
    out = []
    for swap in (0, 1):
        blue, red = (b, a) if swap else (a, b)
        label = f"{a[1]} vs {b[1]} on {shown}" + (", colours swapped" if swap else "")
        out.append(
            Matchup(
                blue[0],
                red[0],
                source.sha256,
                max_steps,
                observability,
                label=label,
                paired=True,
                rules=rules,
            )
        )
    return out[0], out[1]


@dataclass(frozen=True)
class Chunk:
    """Matches start..stop-1 of one round of one matchup; their seeds come from `seed`."""

    matchup: int
    round: int
    start: int
    stop: int
    seed: int

    @property
    def key(self) -> str:
        return f"m{self.matchup:04d}-round-{self.round:07d}-match-{self.start:08d}"

    @property
    def size(self) -> int:
        return self.stop - self.start

    def seeds(self) -> list[int]:
        return [match_seed(self.seed, self.round, m) for m in range(self.start, self.stop)]


def plan(matchup: int, rounds: int, matches: int, batch: int, seed: int) -> Iterator[Chunk]:
    """The chunks of `rounds` rounds of `matches` matches, in (round, match) order."""
    for r in range(rounds):
        for start in range(0, matches, batch):
            yield Chunk(matchup, r, start, min(start + batch, matches), seed)


def map_by_map(maps: int, rounds: int, matches: int, batch: int, seed: int) -> Iterator[Chunk]:
    """A run's chunks on each of `maps` maps (matchup m is map m), map by map, each map's in
    (round, match) order: the same rounds and seeds on every map."""
    for m in range(maps):
        yield from plan(m, rounds, matches, batch, seed)


def n_map_by_map(maps: int, rounds: int, matches: int, batch: int) -> int:
    """How many chunks `map_by_map` plans."""
    return maps * rounds * -(-matches // batch)


@dataclass(frozen=True)
class Job:
    """What a worker needs to play any chunk of a job: maps, matchups, the policy timeout."""

    maps: dict[str, MapSource]
    matchups: tuple[Matchup, ...]
    timeout: float | None
    pinned: dict[str, str] = field(default_factory=dict)  # spec -> its file's sha256 at start

    def arena(self, matchup: Matchup):  # Arena, built once per process
        return self.maps[matchup.map].arena()

    def warm(self) -> None:
        """Build every arena now (a worker does it once, when it starts)."""
        for source in self.maps.values():
            source.arena()


@dataclass
class ChunkOutcome:
    chunk: Chunk
    records: list[MatchRecord]  # every match, or on failure the ones finished before it
    failure: str | None = None
    culprit: str | None = None  # on failure, the team whose policy failed ("blue", "red")
    file_changed: bool = False  # the failure: a pinned policy's file changed (nobody's fault)


def play_chunk(
    job: Job, chunk: Chunk, on_step: Callable[[int], None] | None = None
) -> ChunkOutcome:
    """Play one chunk's matches in lockstep, with fresh policy objects (in any process)."""
    with warnings.catch_warnings():  # the main process said them all when it prepared the job
        warnings.simplefilter("ignore", ArenaWarning)
        return _play(job, chunk, on_step)


def _play(job: Job, chunk: Chunk, on_step: Callable[[int], None] | None) -> ChunkOutcome:
    m = job.matchups[chunk.matchup]
    arena = job.arena(m)
    seeds = chunk.seeds()
    done, failure = None, None

    def at(row: int) -> str:
        """Where a failure happened: the match, and its seed."""
        match = chunk.start + row
        spot = f"pair {match}" if m.paired else f"round {chunk.round}, match {match}"
        return f"{m.label}: {spot}" if m.label else spot

    culprit = None
    try:
        culprit = Team.BLUE.value
        blue = _fresh(m.blue, job)
        culprit = Team.RED.value
        red = _fresh(m.red, job)
        culprit = None
        result = play_batch(
            arena,
            blue,
            red,
            seeds,
            observability=m.observability,
            max_steps=m.max_steps,
            trace=m.trace,
            on_step=on_step,
            timeout=job.timeout,
            rules=m.rules,
        )
    except _CreateFailed as exc:
        # a file that changed is no match the policy lost: nobody is to blame
        changed = isinstance(exc, FileChanged)
        where = f"{exc} in {at(0)} (seed {seeds[0]})"
        return ChunkOutcome(chunk, [], where, None if changed else culprit, changed)
    except MapError as exc:  # a spawn that no draw could find, found only now
        return ChunkOutcome(chunk, [], f"{exc} (in {at(0)}, seed {seeds[0]})")
    except PolicyCrash as crash:
        result, done = crash.finished, crash.done
        spec = m.blue if crash.team == Team.BLUE else m.red
        seed = seeds[crash.row]
        failure = f"policy {spec} ({crash.team}) {crash.detail} in {at(crash.row)} (seed {seed})"
        culprit = Team(crash.team).value
    records = []
    for row, seed in enumerate(seeds):
        if done is not None and not done[row]:
            continue
        records.append(match_record(result, arena, row, chunk.round, chunk.start + row, seed))
    return ChunkOutcome(chunk, records, failure, culprit if failure else None)


def match_record(
    result: BatchResult, arena: Arena, row: int, round: int, match: int, seed: int
) -> MatchRecord:
    """One match of a batch as the files record it (with positions if it was traced, and
    health and the first 2 vs 1 under combat rules)."""
    traced = result.trace is not None
    record = MatchRecord(
        round=round,
        match=match,
        seed=seed,
        outcome=Outcome(int(result.outcome[row])).label,
        steps=int(result.steps[row]),
        blue_success=bool(result.blue_success[row]),
        red_success=bool(result.red_success[row]),
        positions=result.positions(arena, row).tolist() if traced else None,
    )
    if result.health is None:
        return record
    assert result.first_2v1 is not None and result.first_2v1_step is not None
    return replace(
        record,
        health=result.health[row].tolist(),
        first_2v1=FirstTwoVsOne(int(result.first_2v1[row])).label,
        first_2v1_step=int(result.first_2v1_step[row]),
        healths=result.healths(row).tolist() if traced else None,
    )


class _CreateFailed(Exception):
    pass


class FileChanged(_CreateFailed):
    """A pinned policy's file changed while the job was played."""


def _fresh(spec: str, job: Job):
    """A new policy object for this chunk: nothing one chunk's play leaves in it can reach
    another's, so results do not depend on how chunks are shared among workers. A policy
    that records a file's sha256 (a checkpoint) must still have the file it started with."""
    from arena_cli.engine.registry import describe_policy

    try:
        policy = make_policy(spec, job.timeout)
        if spec in job.pinned:
            now = describe_policy(spec, policy, job.timeout).get("sha256")
            if now != job.pinned[spec]:
                raise FileChanged(
                    f"policy {spec}: its file changed while the job was played "
                    "(its sha256 differs); the finished matches used the old "
                    "one: start again to play the new one"
                )
        return policy
    except ArenaError as exc:
        raise _CreateFailed(str(exc)) from None
