"""`arena league play`: rounds of blocks chosen by the schedule, each block claimed, played
on the chosen backend (both colours of its pairs) and committed with its matches in one
transaction. A policy that fails loses the matches it did not finish (recorded with the
reason); the league then goes on, or stops (`on_crash`). Ctrl-C, a kill or a backend's
failure lose only the blocks not yet committed: their claims are given back (or, after a
kill, taken over by the next play)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from itertools import combinations

from arena_cli.base.errors import ArenaError, PolicyFailure
from arena_cli.engine.prepare import MapSource, read_map
from arena_cli.jobs.chunks import Chunk, ChunkOutcome, Job, paired_matchups
from arena_cli.jobs.settings import Execution
from arena_cli.league.schedule import coverage, plan_round, widths
from arena_cli.league.settings import LeagueSettings, fingerprint
from arena_cli.league.store import Block, Entrant, LeagueError, Store, StoredMatch, gone
from arena_cli.league.tables import check_matches

ROUND_BLOCKS = 8  # blocks a round: the schedule's unit, the same on any number of workers
MAX_IDLE_ROUNDS = 100  # rounds in a row that could claim nothing before a play gives up


class OnCrash(StrEnum):
    CONTINUE = "continue"
    STOP = "stop"


@dataclass
class Played:
    """What one `play` did."""

    blocks: int = 0
    matches: int = 0
    lost: int = 0  # blocks another process took over before this one committed them
    crashes: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # entrants not played, and why
    stopped: str | None = None  # why it stopped early (a crash with --on-crash stop)


def league_maps(settings: LeagueSettings) -> list[MapSource]:
    """The league's maps, read again, each checked against the layout it was made with."""
    sources = []
    for name, sha in zip(settings.maps, settings.map_sha256, strict=True):
        source = read_map(name, settings.lidar)
        if source.sha256 != sha:
            raise LeagueError(
                f"map {name}: its layout changed since the league was made (sha256 "
                f"{source.sha256[:12]}, not {sha[:12]}); make a new league for it"
            )
        sources.append(source)
    return sources


def check_entrants(
    entrants: Sequence[Entrant], timeout: float | None
) -> tuple[list[Entrant], dict[str, str], list[str]]:
    """The active entrants whose specs make a policy that plays what it played when added;
    the specs whose files are pinned (spec -> sha256); a warning for each other one (it is
    not played: what it plays changed, or it cannot be made)."""
    from arena_cli.engine.registry import describe_policy, make_policy

    playable, pinned, skipped = [], {}, []
    for e in entrants:
        if not e.active:
            continue
        try:
            described = describe_policy(e.spec, make_policy(e.spec, timeout), timeout)
        except ArenaError as exc:
            skipped.append(f"entrant {e.name} is not played: {exc}")
            continue
        if fingerprint(described) != e.fingerprint:
            skipped.append(
                f"entrant {e.name} ({e.spec}) is not played: what it plays changed since it "
                "was added (its checkpoint, plugin or arena version); add it again as a new "
                "entrant, and retire this one"
            )
            continue
        playable.append(e)
        if isinstance(described.get("sha256"), str):
            pinned[e.spec] = described["sha256"]
    return playable, pinned, skipped


def play(
    store: Store,
    settings: LeagueSettings,
    execution: Execution,
    *,
    matches: int | None = None,
    until: float | None = None,
    on_crash: OnCrash = OnCrash.CONTINUE,
    progress: Callable[[int], None] | None = None,
    done: Played | None = None,
) -> Played:
    """Play rounds until `matches` more matches are stored or every active entrant's interval
    is at most `until` Elo wide (or both asked: whichever comes first); what was done goes
    into `done` as it happens (so a caller interrupted still knows). The entrants are those
    of the league when the play began that can be played: one added meanwhile waits for the
    next play; one that changed is not played (a warning says so)."""
    from arena_cli.jobs.backends import backend_for

    sources = league_maps(settings)
    done = Played() if done is None else done
    known = store.entrants()
    playable, pinned, done.skipped = check_entrants(known, execution.policy_timeout)
    if len(playable) < 2:
        why = f"{done.skipped[0]}; " if done.skipped else ""
        raise LeagueError(
            f"{why}the league needs two active entrants that can be played (arena league add)"
        )
    job, index = _job(settings, sources, playable, execution.policy_timeout, pinned)
    ids = {e.id for e in playable}
    rated = {e.id for e in known}  # every entrant's matches count in the fit
    idle = 0  # rounds in a row in which nothing could be claimed
    with backend_for(execution, 2).session(job) as run, store.heartbeat():
        while True:
            # only the playable are scheduled (one retired since the play began is not)
            entrants = [
                e if e.id in ids else replace(e, retired=e.retired or 0.0)
                for e in store.entrants()
                if e.id in rated
            ]
            if sum(e.active for e in entrants) < 2:
                raise LeagueError(
                    "the league needs two active entrants that can be played (arena league add)"
                )
            played = [r for r in store.matches() if r.a in rated and r.b in rated]
            check_matches(settings, known, played, store.shown)
            if until is not None:
                wide = widths(entrants, played)
                if all(wide[e.name] <= until for e in entrants if e.active):
                    return done
            want = ROUND_BLOCKS
            if matches is not None:
                left = matches - done.matches
                if left <= 0:
                    return done
                want = min(want, -(-left // (2 * settings.pairs)))
            now = store.clock()
            rows = [
                (b, state, state == "claimed" and gone(owner, expires, now))
                for b, state, owner, expires in store.blocks()
                if b.a in rated and b.b in rated
            ]
            planned = plan_round(
                entrants, played, coverage(rows), len(settings.maps), settings.pairs, want
            )
            mine: list[Block] = []
            stored: list[Block] = []
            try:
                for b in planned:  # one at a time: a Ctrl-C between gives back what it took
                    if store.claim(b):
                        mine.append(b)
                if not mine:
                    # others took them since the schedule was made: choose again, unless
                    # the blocks chosen can never be claimed (records edited by hand)
                    idle += 1
                    if idle > MAX_IDLE_ROUNDS:
                        raise LeagueError(
                            f"league {store.shown}: the blocks its schedule chooses cannot be "
                            f"claimed ({MAX_IDLE_ROUNDS} rounds in a row): its block records "
                            "are damaged"
                        )
                    time.sleep(0.01 * idle)
                    continue
                idle = 0
                chunks = [
                    Chunk(index[(b.a, b.b, b.map, swap)], 0, b.start, b.stop, settings.seed)
                    for b in mine
                    for swap in (0, 1)
                ]
                outcomes = run(chunks)
                try:
                    _play_blocks(store, outcomes, mine, known, done, on_crash, progress, stored)
                finally:
                    outcomes.close()  # stopped early: the backend stops what still runs
            finally:  # what was not stored is free again
                store.release([b for b in mine if b not in stored])
            if done.stopped:
                return done


def _job(
    settings: LeagueSettings,
    sources: Sequence[MapSource],
    entrants: Sequence[Entrant],
    timeout: float | None,
    pinned: dict[str, str],
) -> tuple[Job, dict[tuple[int, int, int, int], int]]:
    """The engine's job for every pairing of active entrants on every map, in both colours
    (a blue, then b blue), and each (a, b, map, swap)'s matchup index in it."""
    matchups, index = [], {}
    active = [e for e in entrants if e.active]
    for a, b in combinations(active, 2):
        for m, source in enumerate(sources):
            max_steps = settings.max_steps or source.spec().max_steps
            pair = paired_matchups(
                (a.spec, a.name),
                (b.spec, b.name),
                source,
                source.name,
                max_steps,
                settings.observability,
                settings.rule_set,
            )
            for swap, matchup in enumerate(pair):
                index[(a.id, b.id, m, swap)] = len(matchups)
                matchups.append(matchup)
    job = Job({s.sha256: s for s in sources}, tuple(matchups), timeout, pinned)
    return job, index


def _play_blocks(
    store: Store,
    outcomes: Iterator[ChunkOutcome],
    blocks: list[Block],
    entrants: Sequence[Entrant],
    done: Played,
    on_crash: OnCrash,
    progress: Callable[[int], None] | None,
    stored: list[Block],
) -> None:
    """Store each block once both its colours are played (chunks come in plan order); the
    blocks stored go into `stored`."""
    by_id = {e.id: e for e in entrants}
    held: list[StoredMatch] = []
    for k, outcome in enumerate(outcomes):
        block, swap = blocks[k // 2], k % 2
        held += _stored(block, swap, outcome)
        if outcome.failure is not None:
            if outcome.culprit is None:  # no match of a policy's to lose: nothing recorded
                hint = (
                    " (a checkpoint that changed: add it again as a new entrant, and retire "
                    "the old one)"
                    if outcome.file_changed
                    else ""
                )
                raise PolicyFailure(f"{outcome.failure}; nothing of that block was stored{hint}")
            loser = by_id[block.b if (outcome.culprit == "blue") == bool(swap) else block.a]
            done.crashes.append(f"{loser.name} lost by failing: {outcome.failure}")
        if swap == 0:
            continue
        if store.commit(block, held):
            stored.append(block)
            done.blocks += 1
            done.matches += len(held)
            if progress is not None:
                progress(len(held))
        else:
            done.lost += 1
        held = []
        if done.crashes and on_crash is OnCrash.STOP:
            done.stopped = done.crashes[-1]
            return


def _stored(block: Block, swap: int, outcome: ChunkOutcome) -> list[StoredMatch]:
    """A chunk's matches as stored; on a policy's failure, each match it did not finish is
    that policy's loss, with the reason."""
    chunk = outcome.chunk
    out = [
        StoredMatch(
            block.a,
            block.b,
            block.map,
            r.match,
            swap,
            r.seed,
            r.outcome,
            r.steps,
            r.blue_success,
            r.red_success,
            None,
            health=None if r.health is None else tuple(r.health),
            first_2v1=r.first_2v1,
            first_2v1_step=r.first_2v1_step,
        )
        for r in outcome.records
    ]
    if outcome.failure is not None and outcome.culprit is not None:
        finished = {r.match for r in outcome.records}
        winner = "red" if outcome.culprit == "blue" else "blue"
        seeds = dict(zip(range(chunk.start, chunk.stop), chunk.seeds(), strict=True))
        for pair in range(chunk.start, chunk.stop):
            if pair not in finished:
                out.append(
                    StoredMatch(
                        block.a,
                        block.b,
                        block.map,
                        pair,
                        swap,
                        seeds[pair],
                        winner,
                        0,
                        False,
                        False,
                        outcome.failure[:500],
                    )
                )
    return sorted(out, key=lambda r: r.pair)
