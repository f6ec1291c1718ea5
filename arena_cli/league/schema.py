"""A league's tables (SQLAlchemy Core), the same on SQLite and PostgreSQL, and its schema
version: a database arena made records it in `meta`, one arena reads only schemas up to its
own, and an older one is migrated forward, step by step, in one transaction.

- `meta`: key and value (the schema version, the league's settings as JSON, who made it);
- `entrants`: a policy spec and the fingerprint of what it plays; a name shown in tables;
- `blocks`: the unit a `play` claims, plays and commits: spawn pairs start..stop-1 of one
  pairing on one map, both colours; `state` claimed (by `owner`, until `expires`) or done;
- `matches`: every match played, with the block it came in and, for a policy's crash, why.
"""

from __future__ import annotations

from collections.abc import Callable

import sqlalchemy as sa

from arena_cli.base.codes import ROBOTS

SCHEMA_VERSION = 2

metadata = sa.MetaData()

meta = sa.Table(
    "arena_meta",
    metadata,
    sa.Column("key", sa.String(64), primary_key=True),
    sa.Column("value", sa.Text, nullable=False),
)

entrants = sa.Table(
    "arena_entrants",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("name", sa.String(400), nullable=False, unique=True),
    sa.Column("spec", sa.String(400), nullable=False),
    sa.Column("fingerprint", sa.String(64), nullable=False),
    sa.Column("described", sa.Text, nullable=False),  # describe_policy's JSON
    sa.Column("added", sa.Float, nullable=False),  # seconds since the epoch
    sa.Column("retired", sa.Float, nullable=True),
    sa.UniqueConstraint("spec", "fingerprint", name="arena_entrant_once"),
)

blocks = sa.Table(
    "arena_blocks",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("a", sa.Integer, sa.ForeignKey("arena_entrants.id"), nullable=False),
    sa.Column("b", sa.Integer, sa.ForeignKey("arena_entrants.id"), nullable=False),
    sa.Column("map", sa.Integer, nullable=False),  # index into the league's maps
    sa.Column("start", sa.Integer, nullable=False),
    sa.Column("stop", sa.Integer, nullable=False),
    sa.Column("state", sa.String(16), nullable=False),  # claimed, done
    sa.Column("owner", sa.String(200), nullable=False),
    sa.Column("expires", sa.Float, nullable=False),
    sa.Column("finished", sa.Float, nullable=True),
    sa.UniqueConstraint("a", "b", "map", "start", name="arena_block_once"),
)

matches = sa.Table(
    "arena_matches",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("block", sa.Integer, sa.ForeignKey("arena_blocks.id"), nullable=False),
    sa.Column("a", sa.Integer, nullable=False),
    sa.Column("b", sa.Integer, nullable=False),
    sa.Column("map", sa.Integer, nullable=False),
    sa.Column("pair", sa.Integer, nullable=False),
    sa.Column("swap", sa.Integer, nullable=False),  # 0: a blue; 1: b blue
    sa.Column("seed", sa.BigInteger, nullable=False),
    sa.Column("outcome", sa.String(16), nullable=False),  # blue, red, draw, timeout
    sa.Column("steps", sa.Integer, nullable=False),
    sa.Column("blue_success", sa.Boolean, nullable=False),
    sa.Column("red_success", sa.Boolean, nullable=False),
    sa.Column("failure", sa.Text, nullable=True),  # a crash's reason: the crasher lost
    # combat rules (version 2): each robot's health at the end and the first 2 vs 1; null
    # under stag-hunt, and for a match a crash decided
    *(sa.Column(f"{robot}_health", sa.Integer, nullable=True) for robot in ROBOTS),
    sa.Column("first_2v1", sa.String(8), nullable=True),
    sa.Column("first_2v1_step", sa.Integer, nullable=True),
    sa.UniqueConstraint("a", "b", "map", "pair", "swap", name="arena_match_once"),
)


def _combat_columns(conn: sa.Connection) -> None:
    """Version 1 to 2: the matches' combat columns (null in every match stored before)."""
    table = conn.dialect.identifier_preparer.quote(matches.name)
    for column in matches.columns:
        if column.name.endswith("_health") or column.name.startswith("first_2v1"):
            kind = column.type.compile(dialect=conn.dialect)
            name = conn.dialect.identifier_preparer.quote(column.name)
            conn.execute(sa.text(f"ALTER TABLE {table} ADD COLUMN {name} {kind}"))


#: version -> the step that takes a database from it to the next; each runs inside the
#: transaction that records the new version
MIGRATIONS: dict[int, Callable[[sa.Connection], None]] = {1: _combat_columns}
