"""Where a league lives: a SQLite file (WAL mode, the default) or a PostgreSQL database (a
`postgresql://` URL, for a league that several machines feed), opened through SQLAlchemy
Core with one schema (`schema`). Every write is one transaction: an entrant, a claim, or a
finished block with all its matches, so a killed process loses only what it had not
committed, and a block's matches are stored once or not at all.

A block is claimed before it is played: a row that a unique key gives to one process only.
A claim lasts LEASE_S seconds by the database's clock, renewed by its owner's heartbeat
while it plays; one whose owner is gone (a process seen from here that no longer runs, or
a lease run out) is taken over.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena_cli.base.codes import ROBOTS
from arena_cli.base.errors import UsageError

if TYPE_CHECKING:
    from arena_cli.jobs.results import MatchRecord

LEASE_S = 600.0  # a claim's life without news from its owner
SQLITE_WAIT_MS = 60_000  # how long a writer waits for another's transaction on SQLite


class LeagueError(UsageError):
    """A league that cannot be opened or used as asked (one line)."""


@dataclass(frozen=True)
class Entrant:
    id: int
    name: str
    spec: str
    fingerprint: str
    described: dict[str, Any]
    added: float
    retired: float | None

    @property
    def active(self) -> bool:
        return self.retired is None


@dataclass(frozen=True)
class Block:
    """Spawn pairs start..stop-1 of entrants a < b (ids) on map `map`, both colours."""

    a: int
    b: int
    map: int
    start: int
    stop: int

    @property
    def pairs(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class StoredMatch:
    a: int
    b: int
    map: int
    pair: int
    swap: int  # 0: a blue
    seed: int
    outcome: str
    steps: int
    blue_success: bool
    red_success: bool
    failure: str | None
    id: int = 0
    # combat rules: each robot's health at the end and the first 2 vs 1 (None under
    # stag-hunt, and for a match a crash decided)
    health: tuple[int, ...] | None = None
    first_2v1: str | None = None
    first_2v1_step: int | None = None

    def record(self) -> MatchRecord:
        """The match as a job's files record it (round 0, its pair as the match)."""
        from arena_cli.jobs.results import MatchRecord

        health = None if self.health is None else list(self.health)
        flags = (self.blue_success, self.red_success)
        return MatchRecord(
            0,
            self.pair,
            self.seed,
            self.outcome,
            self.steps,
            *flags,
            health=health,
            first_2v1=self.first_2v1,
            first_2v1_step=self.first_2v1_step,
        )


SQLITE_HEADER = b"SQLite format 3\x00"
MAX_NAME = 400  # characters of an entrant's name or spec (the schema's column width)


def _read(path: str) -> str:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return ""


def _started(pid: int | str) -> str:
    """A process's start time since boot, in clock ticks ('' if it is not running)."""
    stat = _read(f"/proc/{pid}/stat")
    return stat.rpartition(")")[2].split()[19] if stat else ""


def _here() -> str:
    """This machine's kernel and process namespace: a pid means this process only within it."""
    pidns = ""
    with contextlib.suppress(OSError):
        pidns = os.readlink("/proc/self/ns/pid")
    return f"{socket.gethostname()}|{_read('/proc/sys/kernel/random/boot_id')}|{pidns}"


def owner_id() -> str:
    """This process, as a claim names it: machine, kernel boot, pid namespace, pid and the
    process's start (so a pid used again later is another owner)."""
    return f"{_here()}|{os.getpid()}|{_started('self')}|{time.time():.6f}"


def _alive_here(owner: str) -> bool | None:
    """Whether a claim's owner process still runs: None when that cannot be seen from here
    (another machine, kernel or pid namespace, or no /proc): its lease decides."""
    parts = owner.split("|")
    if len(parts) != 6 or "|".join(parts[:3]) != _here() or not parts[1] or not parts[4]:
        return None
    pid, started = parts[3], parts[4]
    if not pid.isdigit():
        return False
    now = _started(pid)
    if now:
        return now == started
    try:  # its /proc entry cannot be read (hidepid): ask the kernel whether it runs at all
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return None
    return None  # it runs, but whether it is the same process cannot be seen: the lease


def gone(owner: str, expires: float, now: float) -> bool:
    """Whether a claim's owner is gone: a process here that no longer runs, or one whose
    lease (renewed while it plays) ran out by the database's clock."""
    alive = _alive_here(owner)
    return alive is False or (alive is None and expires < now)


def is_url(where: str) -> bool:
    return "://" in where


def local_file(where: str) -> Path | None:
    """The file a SQLite league lives in (None on a server): an input no output may replace."""
    if not is_url(where):
        return Path(where)
    import sqlalchemy as sa

    try:
        url = sa.engine.make_url(where)
    except (sa.exc.ArgumentError, ValueError):
        return None
    database = url.database if url.drivername.startswith("sqlite") else None
    return Path(database) if database and database != ":memory:" else None


def _url(where: str) -> Any:
    """The SQLAlchemy URL of a league's place: a URL as given, a path as a SQLite file."""
    import sqlalchemy as sa

    if not is_url(where):
        return sa.engine.make_url("sqlite:///" + str(Path(where).resolve()))
    try:
        url = sa.engine.make_url(where)
    except (sa.exc.ArgumentError, ValueError):
        raise LeagueError(f"league {_shown(where)}: not a database URL arena can read") from None
    backend, _, driver = url.drivername.partition("+")
    if backend in ("postgres", "postgresql") and driver in ("", "psycopg"):
        return url.set(drivername="postgresql+psycopg")
    if backend == "sqlite" and driver in ("", "pysqlite"):
        if not url.database or url.database == ":memory:" or url.query:
            raise LeagueError(f"league {_shown(where)}: a SQLite league is a file: give its path")
        return url
    raise LeagueError(
        f"league {_shown(where)}: not a database this arena uses; give a file path (SQLite) "
        "or a postgresql:// URL"
    )


def url_of(where: str) -> str:
    """The URL as SQLAlchemy takes it (password included)."""
    return _url(where).render_as_string(hide_password=False)


def _shown(where: str) -> str:
    """A league's place for messages: a URL without its password (in either place)."""
    if not is_url(where):
        return where
    try:
        import sqlalchemy as sa

        url = sa.engine.make_url(where)
        url = url.set(query={k: v for k, v in url.query.items() if k != "password"})
        return url.render_as_string(hide_password=True)
    except Exception:  # not a URL SQLAlchemy parses: its scheme and host only
        scheme, _, rest = where.partition("://")
        return f"{scheme}://{rest.rpartition('@')[2].split('?')[0]}"


class Store:
    """An open league database."""

    def __init__(self, where: str, *, create: bool = False) -> None:
        self.where, self.shown = where, _shown(where)
        url = _url(where)
        self.sqlite = url.drivername.startswith("sqlite")
        if self.sqlite:
            _check_file(Path(url.database), where, create)
        self.engine = _engine(url, self.shown, wal=create)
        self.owner = owner_id()

    def close(self) -> None:
        self.engine.dispose()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def transaction(self, read: bool = False) -> Iterator[Any]:
        """One transaction; `read`: it only reads (on SQLite it then takes no write lock, and
        WAL gives it a snapshot: a large read never holds up another process's commit)."""
        import sqlalchemy as sa

        try:
            with self.engine.connect() as conn:
                conn.info["read"] = read
                with conn.begin():
                    yield conn
        except sa.exc.IntegrityError as exc:
            raise LeagueError(
                f"league {self.shown}: another process changed the same rows at once; "
                f"run the command again ({_reason(exc)})"
            ) from None
        except sa.exc.DataError as exc:
            raise LeagueError(
                f"league {self.shown}: a value the database cannot hold ({_reason(exc)})"
            ) from None
        except sa.exc.OperationalError as exc:
            raise LeagueError(f"league {self.shown}: {_reason(exc)}") from None
        except (sa.exc.DatabaseError, sa.exc.InterfaceError) as exc:
            raise LeagueError(
                f"league {self.shown}: not a database arena can read ({_reason(exc)})"
            ) from None
        except (sa.exc.SQLAlchemyError, UnicodeError, ValueError) as exc:
            raise LeagueError(f"league {self.shown}: {_reason(exc)}") from None

    def clock(self) -> float:
        """Seconds since the epoch by the database's clock (a server's, so that claims from
        machines whose clocks differ are judged by one clock; a SQLite file's: this one)."""
        if self.sqlite:
            return time.time()
        import sqlalchemy as sa

        with self.transaction(read=True) as conn:
            return float(conn.execute(sa.text("select extract(epoch from now())")).scalar())

    @contextmanager
    def heartbeat(self, every: float = LEASE_S / 10) -> Iterator[None]:
        """While the block of code runs (a play), renew this process's claims every `every`
        seconds, so a block that plays for longer than a lease is never taken over."""
        import threading

        stop = threading.Event()

        def beat() -> None:
            while not stop.wait(every):
                with contextlib.suppress(Exception):  # a missed beat: the next one renews
                    self.renew()

        thread = threading.Thread(target=beat, name="league-heartbeat", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join(timeout=5)

    def renew(self) -> None:
        from arena_cli.league import schema

        t = schema.blocks
        now = self.clock()
        with self.transaction() as conn:
            conn.execute(
                t.update()
                .where(t.c.owner == self.owner, t.c.state == "claimed")
                .values(expires=now + LEASE_S)
            )

    # -- schema -----------------------------------------------------------------------------

    def create(self, settings: dict[str, Any]) -> None:
        """Make the tables and record the schema version and the league's settings."""
        from arena_cli import __version__
        from arena_cli.league import schema

        with self.transaction() as conn:
            if _tables(conn):
                raise LeagueError(
                    f"league {self.shown}: the database already holds tables; give an empty one"
                )
            schema.metadata.create_all(conn)
            conn.execute(
                schema.meta.insert(),
                [
                    {"key": "schema_version", "value": str(schema.SCHEMA_VERSION)},
                    {"key": "settings", "value": json.dumps(settings, sort_keys=True)},
                    {"key": "made_by", "value": f"arena {__version__}"},
                    {"key": "created", "value": repr(time.time())},
                ],
            )

    def open(self) -> dict[str, Any]:
        """Check that this is a league this arena reads, migrate an older schema; its
        settings."""
        from arena_cli.league import schema

        with self.transaction() as conn:
            names = _tables(conn)
            if schema.meta.name not in names:
                what = "holds other tables" if names else "is empty"
                raise LeagueError(
                    f"league {self.shown}: not an arena league (the database {what}); make one "
                    "with arena league create"
                )
            rows = dict(conn.execute(schema.meta.select()).all())
            try:
                version = int(rows.get("schema_version", ""))
                settings = json.loads(rows["settings"])
            except (ValueError, KeyError, TypeError, RecursionError):
                raise LeagueError(f"league {self.shown}: its schema record is damaged") from None
            if version > schema.SCHEMA_VERSION:
                raise LeagueError(
                    f"league {self.shown}: made by a newer arena (schema {version}; this one "
                    f"reads up to {schema.SCHEMA_VERSION}): upgrade arena to use it"
                )
            if version < schema.SCHEMA_VERSION:
                # the version row locked, then read again: two arenas opening an old league
                # at once migrate it once (PostgreSQL; SQLite's write lock is held already)
                version = int(
                    conn.execute(
                        sa_select(schema.meta.c.value)
                        .where(schema.meta.c.key == "schema_version")
                        .with_for_update()
                    ).scalar_one()
                )
            while version < schema.SCHEMA_VERSION:
                step = schema.MIGRATIONS.get(version)
                if step is None:
                    raise LeagueError(
                        f"league {self.shown}: schema {version} has no migration to "
                        f"{version + 1} in this arena"
                    )
                step(conn)
                version += 1
                conn.execute(
                    schema.meta.update()
                    .where(schema.meta.c.key == "schema_version")
                    .values(value=str(version))
                )
        if not isinstance(settings, dict):
            raise LeagueError(f"league {self.shown}: its settings record is damaged")
        return settings

    # -- entrants ---------------------------------------------------------------------------

    def entrants(self) -> list[Entrant]:
        from arena_cli.league import schema

        with self.transaction(read=True) as conn:
            rows = conn.execute(schema.entrants.select().order_by(schema.entrants.c.id)).all()
        out = []
        for r in rows:
            try:
                described = json.loads(r.described)
                if not isinstance(described, dict):
                    raise ValueError
                out.append(
                    Entrant(
                        int(r.id),
                        str(r.name),
                        str(r.spec),
                        str(r.fingerprint),
                        described,
                        float(r.added),
                        None if r.retired is None else float(r.retired),
                    )
                )
            except (TypeError, ValueError, RecursionError):
                raise LeagueError(f"league {self.shown}: its entrant records are damaged") from None
        return out

    def add_entrant(self, name: str, spec: str, fingerprint: str, described: dict) -> Entrant:
        from arena_cli.league import schema

        _check_name(name, spec)
        added = self.clock()  # the clock the blocks' times come from
        with self.transaction() as conn:
            t = schema.entrants
            same = conn.execute(
                t.select().where(t.c.spec == spec, t.c.fingerprint == fingerprint)
            ).first()
            if same is not None:
                raise LeagueError(
                    f"{spec}: already in the league as {same.name} (the same fingerprint); "
                    "a changed checkpoint or plugin version is a new entrant"
                )
            if conn.execute(t.select().where(t.c.name == name)).first() is not None:
                raise LeagueError(f"an entrant is already named {name}: give another --name")
            id_ = _insert_entrant(conn, name, spec, fingerprint, described, added)
        return Entrant(id_, name, spec, fingerprint, described, added, None)

    def retire(self, name: str) -> Entrant:
        from arena_cli.league import schema

        t = schema.entrants
        now = self.clock()
        with self.transaction() as conn:
            row = conn.execute(t.select().where(t.c.name == name)).first()
            if row is None:
                raise LeagueError(f"no entrant named {name} (arena league show lists them)")
            if row.retired is not None:
                raise LeagueError(f"{name} is retired already")
            conn.execute(t.update().where(t.c.id == row.id).values(retired=now))
        return next(e for e in self.entrants() if e.id == row.id)

    # -- blocks -----------------------------------------------------------------------------

    def blocks(self) -> list[tuple[Block, str, str, float]]:
        """Every block: (block, state, owner, expires)."""
        from arena_cli.league import schema

        t = schema.blocks
        with self.transaction(read=True) as conn:
            rows = conn.execute(t.select().order_by(t.c.id)).all()
        out = []
        for r in rows:
            try:
                block = Block(int(r.a), int(r.b), int(r.map), int(r.start), int(r.stop))
                row = (block, str(r.state), str(r.owner), float(r.expires))
            except (TypeError, ValueError):
                row = None
            if (
                row is None
                or not block.a < block.b
                or not 0 <= block.start < block.stop
                or block.map < 0
                or row[1] not in ("claimed", "done")
            ):
                raise LeagueError(f"league {self.shown}: its block records are damaged")
            out.append(row)
        return out

    def claim(self, block: Block) -> bool:
        """Take `block` for this process: a new row, or one whose owner is gone. Whether this
        process has it (another may have taken it since the schedule was made)."""
        import sqlalchemy as sa

        from arena_cli.league import schema

        t = schema.blocks
        now = self.clock()
        with self.transaction() as conn:
            row = conn.execute(t.select().where(*_key(t, block))).first()
            if row is None:
                try:
                    with conn.begin_nested():
                        conn.execute(
                            t.insert().values(
                                a=block.a,
                                b=block.b,
                                map=block.map,
                                start=block.start,
                                stop=block.stop,
                                state="claimed",
                                owner=self.owner,
                                expires=now + LEASE_S,
                            )
                        )
                except sa.exc.IntegrityError:
                    return False  # another process inserted it first
                return True
            gone_now = gone(row.owner, row.expires, now)
            if row.state != "claimed" or row.stop != block.stop or not gone_now:
                return False
            taken = conn.execute(
                t.update()
                .where(t.c.id == row.id, t.c.state == "claimed", t.c.owner == row.owner)
                .values(owner=self.owner, expires=now + LEASE_S)
            )
            return taken.rowcount == 1

    def release(self, blocks: Sequence[Block]) -> None:
        """Give up claimed blocks (their play stopped before they were stored): they are
        free again. One transaction."""
        import sqlalchemy as sa

        from arena_cli.league import schema

        t = schema.blocks
        if not blocks:
            return
        with self.transaction() as conn:
            conn.execute(
                t.delete().where(
                    sa.or_(*(sa.and_(*_key(t, b)) for b in blocks)),
                    t.c.owner == self.owner,
                    t.c.state == "claimed",
                )
            )

    def commit(self, block: Block, played: Sequence[StoredMatch]) -> bool:
        """Store a claimed block's matches and mark it done, in one transaction (the other
        claims are the heartbeat's to renew: two updates of the same rows in one order only).
        False (nothing stored) if the claim was lost meanwhile."""
        from arena_cli.league import schema

        t, m = schema.blocks, schema.matches
        now = self.clock()
        with self.transaction() as conn:
            row = conn.execute(t.select().where(*_key(t, block))).first()
            if row is None:
                return False
            # the owner and state are checked in the update itself: a takeover between the
            # select and here leaves the row as the new owner has it
            marked = conn.execute(
                t.update()
                .where(t.c.id == row.id, t.c.owner == self.owner, t.c.state == "claimed")
                .values(state="done", finished=now)
            )
            if marked.rowcount != 1:
                return False
            if played:
                conn.execute(m.insert(), [_match_row(row.id, r) for r in played])
        return True

    def import_blocks(
        self,
        new: Sequence[tuple[str, str, str, dict[str, Any]]],
        known: dict[str, int],
        groups: dict[tuple[str, str, int], list[tuple[str, StoredMatch]]],
        finished: float,
    ) -> tuple[int, int]:
        """An import, in one transaction: the `new` entrants (name, spec, fingerprint,
        described), then each group's matches (by the specs of entrants a and b, blue's spec
        beside each match, whose a, b and swap are filled in here) as one done block of
        pairs 0..N-1, unless the league has any block of that pairing on that map. Each
        spec's entrant id is in `known` or among `new`. (matches stored, groups left)."""
        from arena_cli.league import schema

        t, m = schema.blocks, schema.matches
        stored = left = 0
        with self.transaction() as conn:
            ids = dict(known)
            for name, spec, print_, described in new:
                _check_name(name, spec)
                ids[spec] = _insert_entrant(conn, name, spec, print_, described, finished)
            for (spec_a, spec_b, map_), played in sorted(groups.items()):
                a, b = sorted((ids[spec_a], ids[spec_b]))
                there = conn.execute(
                    t.select().where(t.c.a == a, t.c.b == b, t.c.map == map_)
                ).first()
                if there is not None:
                    left += 1
                    continue
                row = conn.execute(
                    t.insert().values(
                        a=a,
                        b=b,
                        map=map_,
                        start=0,
                        stop=len(played) // 2,
                        state="done",
                        owner="import",
                        expires=0.0,
                        finished=finished,
                    )
                )
                block = int(row.inserted_primary_key[0])
                rows = []
                for blue, r in played:
                    swap = 0 if ids[blue] == a else 1
                    rows.append(_match_row(block, replace(r, a=a, b=b, swap=swap)))
                conn.execute(m.insert(), rows)
                stored += len(rows)
        return stored, left

    def matches(self) -> list[StoredMatch]:
        """Every stored match, in the order they were stored (tables.check_matches checks
        them against the league)."""
        from arena_cli.league import schema

        m = schema.matches
        with self.transaction(read=True) as conn:
            rows = conn.execute(m.select().order_by(m.c.id)).all()
        try:
            return [
                StoredMatch(
                    int(r.a),
                    int(r.b),
                    int(r.map),
                    int(r.pair),
                    int(r.swap),
                    int(r.seed),
                    str(r.outcome),
                    int(r.steps),
                    bool(r.blue_success),
                    bool(r.red_success),
                    None if r.failure is None else str(r.failure),
                    int(r.id),
                    *_combat_fields(r),
                )
                for r in rows
            ]
        except (TypeError, ValueError):
            raise LeagueError(f"league {self.shown}: its match records are damaged") from None

    def finished_times(self) -> dict[int, float]:
        """Each match id's block's finish time (for the rating history)."""
        from arena_cli.league import schema

        t, m = schema.blocks, schema.matches
        with self.transaction(read=True) as conn:
            rows = conn.execute(
                sa_select(m.c.id, t.c.finished).select_from(m.join(t, m.c.block == t.c.id))
            ).all()
        try:
            return {int(i): float(f or 0.0) for i, f in rows}
        except (TypeError, ValueError):
            raise LeagueError(f"league {self.shown}: its block records are damaged") from None


def sa_select(*columns: Any) -> Any:
    import sqlalchemy as sa

    return sa.select(*columns)


def _combat_fields(r: Any) -> tuple[Any, ...]:
    """A match row's (health, first_2v1, first_2v1_step), None where it has none."""
    health = [getattr(r, f"{robot}_health") for robot in ROBOTS]
    first, step = r.first_2v1, r.first_2v1_step
    if any(h is not None and type(h) is not int for h in (*health, step)):
        raise TypeError("a combat number that is not a whole number")  # a damaged record
    if first is not None and type(first) is not str:
        raise TypeError("a first 2 vs 1 that is not a text")
    cells = (*health, first, step)
    if any(c is None for c in cells) and any(c is not None for c in cells):
        raise TypeError("a match with some of its combat cells empty")  # all or none
    return (None if health[0] is None else tuple(health), first, step)


def _match_row(block_id: int, r: StoredMatch) -> dict[str, Any]:
    health = r.health if r.health is not None else (None,) * len(ROBOTS)
    return {
        **{f"{robot}_health": h for robot, h in zip(ROBOTS, health, strict=True)},
        "first_2v1": r.first_2v1,
        "first_2v1_step": r.first_2v1_step,
        "block": block_id,
        "a": r.a,
        "b": r.b,
        "map": r.map,
        "pair": r.pair,
        "swap": r.swap,
        "seed": r.seed,
        "outcome": r.outcome,
        "steps": r.steps,
        "blue_success": r.blue_success,
        "red_success": r.red_success,
        "failure": r.failure,
    }


def _tables(conn: Any) -> list[str]:
    import sqlalchemy as sa

    return sa.inspect(conn).get_table_names()


def _reason(exc: Exception) -> str:
    text = " ".join(str(getattr(exc, "orig", exc)).split())
    return text.split(" [SQL:")[0][:200] or type(exc).__name__


def _key(t: Any, block: Block) -> tuple[Any, ...]:
    """The conditions that find a block's row: its pairing, map and first pair (unique)."""
    return (t.c.a == block.a, t.c.b == block.b, t.c.map == block.map, t.c.start == block.start)


def _insert_entrant(
    conn: Any, name: str, spec: str, fingerprint: str, described: dict, added: float
) -> int:
    """A new entrant's row; its id."""
    from arena_cli.league import schema

    row = conn.execute(
        schema.entrants.insert().values(
            name=name,
            spec=spec,
            fingerprint=fingerprint,
            described=json.dumps(described, sort_keys=True),
            added=added,
        )
    )
    return int(row.inserted_primary_key[0])


def _check_name(name: str, spec: str) -> None:
    for what, text in (("name", name), ("spec", spec)):
        try:
            text.encode("utf-8")
        except UnicodeError:
            raise LeagueError(
                f"an entrant's {what} must be text (it has bytes that are not)"
            ) from None
        if not text or len(text) > MAX_NAME or not text.isprintable():
            raise LeagueError(
                f"an entrant's {what} must be 1 to {MAX_NAME} printable characters, got "
                f"{text[:40]!r}"
            )


def _check_file(path: Path, where: str, create: bool) -> None:
    """A SQLite league's file: new for `create`, else an existing SQLite database; checked
    before anything opens it, so that opening never changes another program's file."""
    if not where.strip():
        raise LeagueError("league '': give the league's file or a postgresql:// URL")
    if create:
        if path.exists() or path.is_symlink():
            raise LeagueError(f"league {where}: the file exists; give a new file")
        if not path.parent.is_dir():
            raise LeagueError(f"league {where}: no folder {path.parent}")
        return
    if not path.is_file():
        what = "a folder, not a file" if path.is_dir() else "no such file"
        raise LeagueError(f"league {where}: {what}; make one with arena league create")
    try:
        with open(path, "rb") as handle:
            head = handle.read(len(SQLITE_HEADER))
    except OSError as exc:
        raise LeagueError(f"league {where}: cannot be read ({exc.strerror})") from None
    if head != SQLITE_HEADER:
        raise LeagueError(f"league {where}: not a database arena can read (not a SQLite file)")


def _engine(url: Any, shown: str, wal: bool) -> Any:
    import sqlalchemy as sa
    from sqlalchemy import event

    if url.drivername.startswith("sqlite"):
        engine = sa.create_engine(url, connect_args={"timeout": SQLITE_WAIT_MS / 1000})

        @event.listens_for(engine, "connect")
        def _on_connect(dbapi: Any, _record: Any) -> None:
            dbapi.isolation_level = None  # transactions begun below, not by the driver
            cursor = dbapi.cursor()
            cursor.execute(f"PRAGMA busy_timeout={SQLITE_WAIT_MS}")
            if wal:  # a new league's file: WAL is a property of the file, set once
                cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.close()

        @event.listens_for(engine, "begin")
        def _on_begin(conn: Any) -> None:
            # IMMEDIATE: a transaction takes the write lock when it begins, so two processes
            # never both read and then both fail to write
            conn.exec_driver_sql("BEGIN" if conn.info.get("read") else "BEGIN IMMEDIATE")

        return engine
    try:
        return sa.create_engine(url, pool_pre_ping=True)
    except ImportError:
        raise LeagueError(
            f"league {shown}: PostgreSQL needs psycopg: pip install 'arena-cli[postgres]'"
        ) from None
    except (sa.exc.ArgumentError, ValueError, TypeError) as exc:
        raise LeagueError(f"league {shown}: {_reason(exc)}") from None
