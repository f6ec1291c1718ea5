"""Where a league lives: a SQLite file (WAL mode, the default) or a PostgreSQL database (a
`postgresql://` URL, for a league that several machines feed), opened through SQLAlchemy
Core with one schema (`schema`). Every write is one transaction: an entrant, a claim, or a
finished block with all its matches, so a killed process loses only what it had not
committed, and a block's matches are stored once or not at all.

A block is claimed before it is played: a row that a unique key gives to one process only.
A claim lasts LEASE_S seconds, renewed with every block its owner commits; one whose owner
is gone (a process on this machine that no longer runs, or a lease run out) is taken over.
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arena_cli.base.errors import UsageError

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


def owner_id() -> str:
    """This process, as a claim names it: its machine, process id and start."""
    return f"{socket.gethostname()}:{os.getpid()}:{time.time():.6f}"


def _alive_here(owner: str) -> bool | None:
    """Whether a claim's owner process still runs: None when it is another machine's."""
    host, _, rest = owner.partition(":")
    if host != socket.gethostname():
        return None
    try:
        pid = int(rest.partition(":")[0])
        os.kill(pid, 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


def gone(owner: str, expires: float, now: float) -> bool:
    """Whether a claim's owner is gone: a process of this machine that no longer runs, or
    another machine's whose lease ran out."""
    alive = _alive_here(owner)
    return alive is False or (alive is None and expires < now)


def is_url(where: str) -> bool:
    return "://" in where


def url_of(where: str) -> str:
    """A league's place as SQLAlchemy names it: a URL as given, a path as a SQLite file."""
    if is_url(where):
        scheme = where.split("://", 1)[0].lower()
        if scheme in ("postgres", "postgresql"):
            return "postgresql+psycopg://" + where.split("://", 1)[1]
        if scheme.startswith(("postgresql+", "sqlite")):
            return where
        raise LeagueError(
            f"league {_shown(where)}: not a database this arena uses; give a file path "
            "(SQLite) or a postgresql:// URL"
        )
    return "sqlite:///" + str(Path(where).resolve())


def _shown(where: str) -> str:
    """A league's place for messages: a URL without its password."""
    if "://" in where and "@" in where:
        scheme, rest = where.split("://", 1)
        creds, _, host = rest.rpartition("@")
        user = creds.split(":", 1)[0]
        return f"{scheme}://{user}@{host}"
    return where


class Store:
    """An open league database."""

    def __init__(self, where: str, *, create: bool = False) -> None:
        self.where, self.shown = where, _shown(where)
        if not is_url(where):
            path = Path(where)
            if create and path.exists():
                raise LeagueError(f"league {where}: the file exists; give a new file")
            if not create and not path.is_file():
                raise LeagueError(
                    f"league {where}: no such file; make one with arena league create {where}"
                )
            if create and not path.parent.is_dir():
                raise LeagueError(f"league {where}: no folder {path.parent}")
        self.engine = _engine(url_of(where), self.shown)
        self.owner = owner_id()

    def close(self) -> None:
        self.engine.dispose()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[Any]:
        import sqlalchemy as sa

        try:
            with self.engine.begin() as conn:
                yield conn
        except sa.exc.OperationalError as exc:
            raise LeagueError(f"league {self.shown}: {_reason(exc)}") from None
        except sa.exc.DatabaseError as exc:
            raise LeagueError(
                f"league {self.shown}: not a database arena can read ({_reason(exc)})"
            ) from None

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
            except (ValueError, KeyError, TypeError):
                raise LeagueError(f"league {self.shown}: its schema record is damaged") from None
            if version > schema.SCHEMA_VERSION:
                raise LeagueError(
                    f"league {self.shown}: made by a newer arena (schema {version}; this one "
                    f"reads up to {schema.SCHEMA_VERSION}): upgrade arena to use it"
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

        with self.transaction() as conn:
            rows = conn.execute(schema.entrants.select().order_by(schema.entrants.c.id)).all()
        return [
            Entrant(
                r.id, r.name, r.spec, r.fingerprint, json.loads(r.described), r.added, r.retired
            )
            for r in rows
        ]

    def add_entrant(self, name: str, spec: str, fingerprint: str, described: dict) -> Entrant:
        from arena_cli.league import schema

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
            added = time.time()
            row = conn.execute(
                t.insert().values(
                    name=name,
                    spec=spec,
                    fingerprint=fingerprint,
                    described=json.dumps(described, sort_keys=True),
                    added=added,
                )
            )
            id_ = int(row.inserted_primary_key[0])
        return Entrant(id_, name, spec, fingerprint, described, added, None)

    def retire(self, name: str) -> Entrant:
        from arena_cli.league import schema

        t = schema.entrants
        with self.transaction() as conn:
            row = conn.execute(t.select().where(t.c.name == name)).first()
            if row is None:
                raise LeagueError(f"no entrant named {name} (arena league show lists them)")
            if row.retired is not None:
                raise LeagueError(f"{name} is retired already")
            conn.execute(t.update().where(t.c.id == row.id).values(retired=time.time()))
        return next(e for e in self.entrants() if e.id == row.id)

    # -- blocks -----------------------------------------------------------------------------

    def blocks(self) -> list[tuple[Block, str, str, float]]:
        """Every block: (block, state, owner, expires)."""
        from arena_cli.league import schema

        t = schema.blocks
        with self.transaction() as conn:
            rows = conn.execute(t.select().order_by(t.c.id)).all()
        return [
            (Block(r.a, r.b, r.map, r.start, r.stop), r.state, r.owner, r.expires) for r in rows
        ]

    def claim(self, block: Block) -> bool:
        """Take `block` for this process: a new row, or one whose owner is gone. Whether this
        process has it (another may have taken it since the schedule was made)."""
        import sqlalchemy as sa

        from arena_cli.league import schema

        t = schema.blocks
        now = time.time()
        key = (t.c.a == block.a, t.c.b == block.b, t.c.map == block.map, t.c.start == block.start)
        with self.transaction() as conn:
            row = conn.execute(t.select().where(*key)).first()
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

    def release(self, block: Block) -> None:
        """Give up a claimed block (its play failed before it finished): it is free again."""
        from arena_cli.league import schema

        t = schema.blocks
        with self.transaction() as conn:
            conn.execute(
                t.delete().where(
                    t.c.a == block.a,
                    t.c.b == block.b,
                    t.c.map == block.map,
                    t.c.start == block.start,
                    t.c.owner == self.owner,
                    t.c.state == "claimed",
                )
            )

    def commit(self, block: Block, played: Sequence[StoredMatch]) -> bool:
        """Store a claimed block's matches and mark it done, in one transaction; renew this
        process's other claims. False (nothing stored) if the claim was lost meanwhile."""
        from arena_cli.league import schema

        t, m = schema.blocks, schema.matches
        now = time.time()
        with self.transaction() as conn:
            row = conn.execute(
                t.select().where(
                    t.c.a == block.a,
                    t.c.b == block.b,
                    t.c.map == block.map,
                    t.c.start == block.start,
                    t.c.owner == self.owner,
                    t.c.state == "claimed",
                )
            ).first()
            if row is None:
                return False
            conn.execute(t.update().where(t.c.id == row.id).values(state="done", finished=now))
            if played:
                conn.execute(m.insert(), [_match_row(row.id, r) for r in played])
            conn.execute(
                t.update()
                .where(t.c.owner == self.owner, t.c.state == "claimed")
                .values(expires=now + LEASE_S)
            )
        return True

    def store_done(self, block: Block, played: Sequence[StoredMatch], finished: float) -> bool:
        """An imported block: stored done at once unless a block at its place exists."""
        import sqlalchemy as sa

        from arena_cli.league import schema

        t, m = schema.blocks, schema.matches
        with self.transaction() as conn:
            try:
                with conn.begin_nested():
                    row = conn.execute(
                        t.insert().values(
                            a=block.a,
                            b=block.b,
                            map=block.map,
                            start=block.start,
                            stop=block.stop,
                            state="done",
                            owner="import",
                            expires=0.0,
                            finished=finished,
                        )
                    )
                    id_ = int(row.inserted_primary_key[0])
                    conn.execute(m.insert(), [_match_row(id_, r) for r in played])
            except sa.exc.IntegrityError:
                return False
        return True

    def matches(self) -> list[StoredMatch]:
        """Every stored match, in the order they were stored."""
        from arena_cli.league import schema

        m = schema.matches
        with self.transaction() as conn:
            rows = conn.execute(m.select().order_by(m.c.id)).all()
        return [
            StoredMatch(
                r.a,
                r.b,
                r.map,
                r.pair,
                r.swap,
                int(r.seed),
                r.outcome,
                r.steps,
                bool(r.blue_success),
                bool(r.red_success),
                r.failure,
                r.id,
            )
            for r in rows
        ]

    def finished_times(self) -> dict[int, float]:
        """Each match id's block's finish time (for the rating history)."""
        from arena_cli.league import schema

        t, m = schema.blocks, schema.matches
        with self.transaction() as conn:
            rows = conn.execute(
                sa_select(m.c.id, t.c.finished).select_from(m.join(t, m.c.block == t.c.id))
            ).all()
        return {int(i): float(f or 0.0) for i, f in rows}


def sa_select(*columns: Any) -> Any:
    import sqlalchemy as sa

    return sa.select(*columns)


def _match_row(block_id: int, r: StoredMatch) -> dict[str, Any]:
    return {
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


def _engine(url: str, shown: str) -> Any:
    try:
        import sqlalchemy as sa
        from sqlalchemy import event
    except ImportError:
        raise LeagueError(
            "arena league needs SQLAlchemy: pip install sqlalchemy (it comes with arena)"
        ) from None
    if url.startswith("sqlite"):
        engine = sa.create_engine(url, connect_args={"timeout": SQLITE_WAIT_MS / 1000})

        @event.listens_for(engine, "connect")
        def _on_connect(dbapi: Any, _record: Any) -> None:
            dbapi.isolation_level = None  # transactions begun below, not by the driver
            cursor = dbapi.cursor()
            cursor.execute(f"PRAGMA busy_timeout={SQLITE_WAIT_MS}")
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.close()

        @event.listens_for(engine, "begin")
        def _on_begin(conn: Any) -> None:
            # IMMEDIATE: a transaction takes the write lock when it begins, so two processes
            # never both read and then both fail to write
            conn.exec_driver_sql("BEGIN IMMEDIATE")

        return engine
    try:
        return sa.create_engine(url, pool_pre_ping=True)
    except ModuleNotFoundError:
        raise LeagueError(
            f"league {shown}: PostgreSQL needs psycopg: pip install 'arena-cli[postgres]'"
        ) from None
    except sa.exc.ArgumentError as exc:
        raise LeagueError(f"league {shown}: {_reason(exc)}") from None
