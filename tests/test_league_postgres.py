"""arena league on a real PostgreSQL server: the one ARENA_TEST_POSTGRES_URL names, or one
these tests start from the machine's PostgreSQL programs (Debian's `postgresql` package;
.ci/run installs it) in a folder of their own. Without either, they skip and say why."""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.helpers import invoke, one_error_line

ARENA = [sys.executable, "-m", "arena_cli"]
SKIP = (
    "no PostgreSQL server: set ARENA_TEST_POSTGRES_URL, or install PostgreSQL's programs "
    "(apt-get install postgresql) so the tests can start one"
)


def _program(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    versions = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return versions[-1] if versions else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """A server's URL, without a database name."""
    given = os.environ.get("ARENA_TEST_POSTGRES_URL")
    if given:
        yield given.rsplit("/", 1)[0]
        return
    initdb, pg_ctl = _program("initdb"), _program("pg_ctl")
    if initdb is None or pg_ctl is None:
        pytest.skip(SKIP)
    pytest.importorskip("psycopg", reason="arena-cli[postgres] is not installed")
    root = Path(tempfile.mkdtemp(prefix="arena-pg-", dir="/tmp"))
    prefix: list[str] = []
    if os.geteuid() == 0:  # PostgreSQL refuses to run as root: as its own user
        import pwd

        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            pytest.skip(SKIP + " (running as root, and there is no postgres user)")
        os.chown(root, user.pw_uid, user.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    data, port = root / "data", _free_port()
    made = subprocess.run(
        [*prefix, initdb, "-D", str(data), "-A", "trust", "-U", "arena", "--no-sync"],
        capture_output=True,
        text=True,
    )
    if made.returncode != 0:
        pytest.skip(f"{SKIP} (initdb failed: {made.stderr.strip()[-200:]})")
    options = f"-p {port} -k {root} -c listen_addresses='' -c fsync=off"
    started = subprocess.run(
        [*prefix, pg_ctl, "-D", str(data), "-o", options, "-l", str(root / "log"), "-w", "start"],
        capture_output=True,
        text=True,
    )
    if started.returncode != 0:
        pytest.skip(f"{SKIP} (the server did not start: {started.stderr.strip()[-200:]})")
    try:
        yield f"postgresql://arena@/?host={root}&port={port}"
    finally:
        subprocess.run([*prefix, pg_ctl, "-D", str(data), "-m", "immediate", "stop"])
        shutil.rmtree(root, ignore_errors=True)


_DATABASES = [0]


@pytest.fixture
def url(server: str) -> str:
    """A new, empty database on the server."""
    import sqlalchemy as sa

    _DATABASES[0] += 1
    name = f"arena_test_{os.getpid()}_{_DATABASES[0]}"
    base, _, query = server.partition("?")
    admin = sa.create_engine(
        base.replace("postgresql://", "postgresql+psycopg://", 1).rstrip("/")
        + "/postgres"
        + (f"?{query}" if query else ""),
        isolation_level="AUTOCOMMIT",
    )
    with admin.connect() as conn:
        conn.exec_driver_sql(f"CREATE DATABASE {name}")
    admin.dispose()
    return base.rstrip("/") + f"/{name}" + (f"?{query}" if query else "")


def _league(url: str, *specs: str, pairs: int = 2) -> None:
    assert invoke("league", "create", url, "--pairs", str(pairs)).exit_code == 0
    for spec in specs:
        added = invoke("league", "add", url, spec)
        assert added.exit_code == 0, added.output


def _counts(url: str) -> tuple[int, int, list[tuple[int, int, int]]]:
    import sqlalchemy as sa

    engine = sa.create_engine(url.replace("postgresql://", "postgresql+psycopg://", 1))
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
