"""arena league on a real PostgreSQL server: the one ARENA_TEST_POSTGRES_URL names (.ci/run
starts one with tests.postgres_server), or one these tests start the same way from the
machine's PostgreSQL programs. Without either, they skip and say why."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

from tests import postgres_server
from tests.helpers import invoke, one_error_line

ARENA = [sys.executable, "-m", "arena_cli"]
SKIP = (
    "no PostgreSQL server: set ARENA_TEST_POSTGRES_URL (a server whose user may create "
    "databases), or install PostgreSQL's programs (apt-get install postgresql) so the tests "
    "can start one"
)


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """A server's URL (its database part is not used)."""
    pytest.importorskip("psycopg", reason="arena-cli[postgres] is not installed")
    given = os.environ.get("ARENA_TEST_POSTGRES_URL")
    if given:
        yield given
        return
    try:
        url, stop = postgres_server.start()
    except postgres_server.Unavailable as exc:
        pytest.skip(f"{SKIP} ({exc})")
    try:
        yield url
    finally:
        stop()


_DATABASES = [0]


@pytest.fixture
def url(server: str) -> str:
    """A new, empty database on the server, as a URL arena takes."""
    import sqlalchemy as sa

    _DATABASES[0] += 1
    name = f"arena_test_{os.getpid()}_{_DATABASES[0]}"
    base = sa.engine.make_url(server).set(drivername="postgresql+psycopg")
    admin = sa.create_engine(base.set(database="postgres"), isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.exec_driver_sql(f"CREATE DATABASE {name}")
    admin.dispose()
    return base.set(database=name).render_as_string(hide_password=False)


def _league(url: str, *specs: str, pairs: int = 2) -> None:
    assert invoke("league", "create", url, "--pairs", str(pairs)).exit_code == 0
    for spec in specs:
        added = invoke("league", "add", url, spec)
        assert added.exit_code == 0, added.output


def _counts(url: str) -> tuple[int, int, list[tuple[int, int, int]]]:
    import sqlalchemy as sa

    engine = sa.create_engine(url)
    with engine.connect() as conn:
        total = conn.exec_driver_sql("select count(*) from arena_matches").scalar()
        distinct = conn.exec_driver_sql(
            "select count(*) from (select distinct a, b, map, pair, swap from arena_matches) d"
        ).scalar()
        blocks = conn.exec_driver_sql(
            "select b.stop - b.start, b.state = 'done', count(m.id) from arena_blocks b "
            "left join arena_matches m on m.block = b.id group by b.id"
        ).all()
    engine.dispose()
    return int(total), int(distinct), [tuple(r) for r in blocks]


def test_a_league_on_postgresql_is_played_shown_and_exported(url, tmp_path):
    _league(url, "stop", "random", "scripted:focus")
    played = invoke("league", "play", url, "--matches", "24", "--workers", "2", "--quiet")
    assert played.exit_code == 0, played.output
    shown = invoke("league", "show", url, "--csv")
    assert shown.exit_code == 0 and "scripted:focus" in shown.stdout
    assert "arena@" in shown.stdout or "league postgresql" not in shown.stdout
    out = tmp_path / "m.csv"
    assert invoke("league", "export", url, "--out", str(out)).exit_code == 0
    assert len(out.read_text().splitlines()) == 1 + 24
    again = invoke("league", "create", url)
    assert "already holds tables" in one_error_line(again)


def test_two_plays_on_postgresql_never_play_a_block_twice(url, plugins):
    _league(url, "slow", "stop", "random", "scripted:focus", pairs=1)
    cmd = [*ARENA, "league", "play", url, "--matches", "24", "--quiet"]
    procs = [
        subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    stored = [int(out.split("stored ")[1].split()[0]) for out in outs]
    total, distinct, blocks = _counts(url)
    assert total == distinct == sum(stored) and min(stored) >= 24
    assert all(n == (2 * size if done else 0) for size, done, n in blocks)


def test_a_killed_play_on_postgresql_loses_no_stored_match(url, plugins):
    _league(url, "slow", "stop", "random")
    cmd = [*ARENA, "league", "play", url, "--matches", "400", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if _counts(url)[0] >= 8:
                    break
            except Exception:  # the tables are made by the first command; poll on
                pass
            time.sleep(0.1)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    before, distinct, blocks = _counts(url)
    assert before == distinct >= 8
    assert all(n == (2 * size if done else 0) for size, done, n in blocks)
    more = invoke("league", "play", url, "--matches", "16", "--quiet")
    assert more.exit_code == 0, more.output
    after, distinct, blocks = _counts(url)
    assert after == distinct >= before + 16
    assert all(n == (2 * size if done else 0) for size, done, n in blocks)


def test_two_arenas_opening_a_version_1_league_at_once_migrate_it_once(url, monkeypatch):
    from tests.test_league import opened_at_once

    assert invoke("league", "create", url, "--map", "icra2019").exit_code == 0
    opened_at_once(url, monkeypatch)
