"""arena league: the workflow through the real CLI on SQLite (and, in test_league_postgres,
on a PostgreSQL server), scheduling, imports, kills and concurrent plays."""

from __future__ import annotations

import csv
import json
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import combat_tournament, invoke, one_error_line

ARENA = [sys.executable, "-m", "arena_cli"]


def league(
    tmp_path: Path, *entrants: str, maps=("icra2019",), pairs: int = 4, rules: str = "stag-hunt"
) -> str:
    db = str(tmp_path / "league.db")
    made = invoke(
        "league",
        "create",
        db,
        *(f"--map={m}" for m in maps),
        "--pairs",
        str(pairs),
        "--rules",
        rules,
    )
    assert made.exit_code == 0, made.output
    for spec in entrants:
        added = invoke("league", "add", db, spec)
        assert added.exit_code == 0, added.output
    return db


def exported(db: str, tmp_path: Path, name: str = "m.csv") -> list[dict[str, str]]:
    out = tmp_path / name
    done = invoke("league", "export", db, "--out", str(out), "--overwrite")
    assert done.exit_code == 0, done.output
    with open(out) as handle:
        return list(csv.DictReader(handle))


def test_a_league_is_made_filled_played_shown_exported_and_reported(tmp_path):
    db = league(tmp_path, "stop", "random", "scripted:focus", maps=("icra2019", "gen:3"))
    played = invoke("league", "play", db, "--matches", "40", "--quiet")
    assert played.exit_code == 0, played.output
    assert "stored 40 matches in 5 block(s)" in played.output
    rows = exported(db, tmp_path)
    assert len(rows) == 40
    # new entrants first: every pairing has a block before any pairing has two
    pairings = [(r["a"], r["b"]) for r in rows]
    assert len(set(pairings[:24])) == 3
    shown = invoke("league", "show", db, "--csv")
    assert shown.exit_code == 0, shown.output
    table = list(csv.DictReader(shown.stdout.splitlines()))
    assert {r["policy"] for r in table} == {"stop", "random", "scripted:focus"}
    assert sum(int(r["matches"]) for r in table) == 2 * 40
    per_map = invoke("league", "show", db, "--per-map", "--json")
    assert per_map.exit_code == 0 and '"map": "gen:3"' in per_map.stdout
    assert invoke("league", "retire", db, "random").exit_code == 0
    again = invoke("league", "play", db, "--matches", "8", "--quiet")
    assert again.exit_code == 0, again.output
    later = exported(db, tmp_path, "later.csv")
    assert rows == later[:40] and all("random" not in (r["a"], r["b"]) for r in later[40:])
    assert invoke("league", "add", db, "scripted:chase").exit_code == 0  # a newcomer
    assert invoke("league", "play", db, "--matches", "16", "--quiet").exit_code == 0
    report = tmp_path / "report.html"
    made = invoke("league", "report", db, "--out", str(report))
    assert made.exit_code == 0, made.output
    page = report.read_text()
    assert "Rating history" in page and "scripted:focus" in page and "retired" in page


def test_the_same_league_and_seed_play_the_same_schedule_on_any_number_of_workers(tmp_path):
    runs = []
    for k, how in enumerate((["--workers", "1"], ["--workers", "2"], ["--backend", "dask"])):
        where = tmp_path / f"w{k}"
        where.mkdir()
        db = league(where, "stop", "random", "scripted:chase", "scripted:focus", pairs=3)
        done = invoke("league", "play", db, "--matches", "60", *how, "--quiet")
        assert done.exit_code == 0, done.output
        runs.append(exported(db, where))
    assert runs[0] == runs[1] == runs[2] and len(runs[0]) == 60


def test_a_tournament_imported_into_a_league_gives_its_standings_exactly(tmp_path):
    out = tmp_path / "t"
    specs = ["stop", "random", "scripted:focus"]
    played = invoke(
        "tournament", *specs, "--map", "icra2019", "--map", "gen:5", "--pairs", "10",
        "--seed", "7", "--bootstrap", "200", "--out", str(out), "--quiet",
    )  # fmt: skip
    assert played.exit_code == 0, played.output
    db = str(tmp_path / "l.db")
    made = invoke(
        "league", "create", db, "--map", "icra2019", "--map", "gen:5", "--seed", "7",
        "--bootstrap", "200",
    )  # fmt: skip
    assert made.exit_code == 0, made.output
    done = invoke("league", "import", db, str(out))
    assert done.exit_code == 0 and "imported 120 matches" in done.output
    shown = invoke("league", "show", db, "--csv")
    mine = list(csv.DictReader(shown.stdout.splitlines()))
    with open(out / "standings.csv") as handle:
        theirs = list(csv.DictReader(handle))
    keys = ("rank", "policy", "rating", "ci_low", "ci_high", "score", "matches", "los_next")

    def shown(rows):  # standings.csv writes 6 significant digits
        return [
            [r[k] if k == "policy" or not r[k] else f"{float(r[k]):.6g}" for k in keys]
            for r in rows
        ]

    assert shown(mine) == shown(theirs)
    again = invoke("league", "import", db, str(out))  # nothing twice
    assert again.exit_code == 0 and "imported 0 matches" in again.output
    assert len(exported(db, tmp_path)) == 120


def test_a_league_plays_the_matches_a_tournament_of_its_seed_plays(tmp_path):
    out = tmp_path / "t"
    played = invoke(
        "tournament", "stop", "scripted:chase", "--pairs", "4", "--seed", "3", "--out", str(out),
        "--quiet",
    )  # fmt: skip
    assert played.exit_code == 0, played.output
    db = str(tmp_path / "l.db")
    assert invoke("league", "create", db, "--seed", "3", "--pairs", "4").exit_code == 0
    for spec in ("stop", "scripted:chase"):
        assert invoke("league", "add", db, spec).exit_code == 0
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0
    with open(out / "matches.csv") as handle:
        theirs = [
            (r["pair"], r["swap"], r["seed"], r["outcome"], r["steps"])
            for r in csv.DictReader(handle)
        ]
    mine = [
        (r["pair"], r["swap"], r["seed"], r["outcome"], r["steps"]) for r in exported(db, tmp_path)
    ]
    assert sorted(mine) == sorted(theirs)


def test_bad_leagues_and_entrants_are_one_line_and_keep_what_is_stored(tmp_path):
    db = league(tmp_path, "stop", "random")
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0
    before = Path(db).read_bytes()
    for args, needle in (
        (("league", "add", db, "stop"), "already in the league as stop"),
        (("league", "add", db, "nosuchpolicy"), "nosuchpolicy"),
        (("league", "retire", db, "astar"), "no entrant named astar"),
        (("league", "show", str(tmp_path / "none.db")), "no such file"),
        (("league", "create", db), "the file exists"),
        (("league", "play", db), "--matches N or --until"),
        (("league", "play", db, "--matches", "0"), "--matches must be from 1"),
        (("league", "play", db, "--until", "-1"), "--until must be a positive width"),
        (("league", "show", "mysql://x@y/z"), "not a database this arena uses"),
    ):
        done = invoke(*args)
        assert done.exit_code != 0 and needle in one_error_line(done), (args, done.output)
    assert Path(db).read_bytes() == before
    text = tmp_path / "notes.txt"
    text.write_text("not a database\n" * 100)
    foreign = tmp_path / "foreign.db"
    with sqlite3.connect(foreign) as conn:
        conn.execute("create table people (name text)")
    newer = tmp_path / "newer.db"
    newer.write_bytes(Path(db).read_bytes())
    with sqlite3.connect(newer) as conn:
        conn.execute("update arena_meta set value = '99' where key = 'schema_version'")
    for where, needle in (
        (text, "not a database arena can read"),
        (foreign, "not an arena league (the database holds other tables)"),
        (newer, "made by a newer arena (schema 99"),
    ):
        done = invoke("league", "show", str(where))
        assert done.exit_code != 0 and needle in one_error_line(done), done.output
    assert text.read_text() == "not a database\n" * 100


def test_a_changed_checkpoint_is_a_new_entrant_and_the_old_one_plays_no_more(tmp_path):
    from arena_cli.learn.ppo import checkpoint

    shipped = Path("policies/checkpoints/ppo-league.pt")
    mine = tmp_path / "mine.pt"
    mine.write_bytes(shipped.read_bytes())
    db = league(tmp_path, "stop", f"ppo:{mine}")
    meta, network, _, _ = checkpoint.load(mine)
    checkpoint.save(mine, {**meta, "steps_trained": 1}, network)  # another checkpoint
    refused = invoke("league", "play", db, "--matches", "8", "--quiet")
    assert "what it plays changed since it was added" in one_error_line(refused)
    added = invoke("league", "add", db, f"ppo:{mine}")
    assert added.exit_code == 0 and f"added ppo:{mine}#2" in added.output
    assert invoke("league", "retire", db, f"ppo:{mine}").exit_code == 0
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0


def test_a_policy_that_crashes_loses_its_matches_with_the_reason_and_the_league_goes_on(
    tmp_path, plugins
):
    db = league(tmp_path, "stop", "crash", "random")
    done = invoke("league", "play", db, "--matches", "24", "--quiet")
    assert done.exit_code == 0, done.output
    assert "crash lost by failing" in done.output
    rows = exported(db, tmp_path)
    crashed = [r for r in rows if "crash" in (r["a"], r["b"])]
    assert crashed and all("boom" in r["failure"] for r in crashed)
    assert all(r[{"blue": "red", "red": "blue"}[r["outcome"]]] == "crash" for r in crashed)
    assert all(not r["failure"] for r in rows if "crash" not in (r["a"], r["b"]))
    stopped = invoke("league", "play", db, "--matches", "24", "--on-crash", "stop", "--quiet")
    assert stopped.exit_code == 1 and "stopped (--on-crash stop)" in one_error_line(stopped)


def _count(db: str) -> tuple[int, int]:
    with sqlite3.connect(db) as conn:
        total = conn.execute("select count(*) from arena_matches").fetchone()[0]
        distinct = conn.execute(
            "select count(*) from (select distinct a, b, map, pair, swap from arena_matches)"
        ).fetchone()[0]
    return total, distinct


def _blocks_whole(db: str) -> None:
    """Every done block holds its matches, every pair in both colours, and blocks of one
    pairing on one map never overlap."""
    with sqlite3.connect(db) as conn:
        blocks = conn.execute(
            "select id, a, b, map, start, stop, state from arena_blocks"
        ).fetchall()
        for id_, _, _, _, start, stop, state in blocks:
            n = conn.execute(
                "select count(*) from arena_matches where block = ?", (id_,)
            ).fetchone()[0]
            assert n == (2 * (stop - start) if state == "done" else 0)
    spans: dict = {}
    for _, a, b, m, start, stop, _ in blocks:
        spans.setdefault((a, b, m), []).append((start, stop))
    for ranges in spans.values():
        ranges.sort()
        assert all(x[1] <= y[0] for x, y in zip(ranges, ranges[1:], strict=False))


def test_a_killed_play_loses_only_its_unfinished_blocks_and_the_next_play_takes_them(
    tmp_path, plugins
):
    db = league(tmp_path, "slow", "stop", "random", pairs=2)
    cmd = [*ARENA, "league", "play", db, "--matches", "400", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while _count(db)[0] < 8 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _count(db)[0] >= 8
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    total, distinct = _count(db)
    assert total == distinct
    _blocks_whole(db)
    with sqlite3.connect(db) as conn:
        dead = conn.execute("select count(*) from arena_blocks where state = 'claimed'").fetchone()[
            0
        ]
    assert dead >= 1  # the kill left a claimed block behind
    more = invoke("league", "play", db, "--matches", "40", "--quiet")
    assert more.exit_code == 0, more.output
    total, distinct = _count(db)
    assert total == distinct
    _blocks_whole(db)


def test_two_plays_on_one_league_never_play_a_block_twice(tmp_path, plugins):
    db = league(tmp_path, "slow", "stop", "random", "scripted:focus", pairs=1)
    cmd = [*ARENA, "league", "play", db, "--matches", "24", "--quiet"]
    procs = [
        subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    stored = [int(out.split("stored ")[1].split()[0]) for out in outs]
    total, distinct = _count(db)
    assert total == distinct == sum(stored) and min(stored) >= 24
    _blocks_whole(db)


# -- the schedule's parts -------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 6),
    seed=st.integers(0, 10**6),
    pairs=st.integers(1, 20),
)
def test_one_block_s_update_of_the_covariance_is_the_inverse_of_the_new_information(n, seed, pairs):
    from arena_cli.league import schedule

    rng = np.random.default_rng(seed)
    theta = rng.normal(size=n)
    games = rng.integers(0, 30, size=(n, n)).astype(float)
    games = np.triu(games, 1) + np.triu(games, 1).T
    info = schedule._fisher(theta, games)
    i, j = sorted(rng.choice(n, 2, replace=False).tolist())
    updated = schedule._after(np.linalg.inv(info), theta, (i, j), pairs)
    more = games.copy()
    more[i, j] += 2 * pairs
    more[j, i] += 2 * pairs
    assert np.allclose(updated, np.linalg.inv(schedule._fisher(theta, more)), atol=1e-6)


def _entrants(n: int):
    from arena_cli.league.store import Entrant

    return [Entrant(k + 1, f"e{k}", f"s{k}", "", {}, float(k), None) for k in range(n)]


def _simulated(strength: list[float], rounds: int) -> Counter:
    """Blocks of 5 pairs chosen one a round, results drawn from fixed strengths."""
    from arena_cli.league.schedule import Coverage, plan_round
    from arena_cli.league.store import StoredMatch

    rng = np.random.default_rng(0)
    people, played, cover, count = _entrants(len(strength)), [], Coverage(), Counter()
    for _ in range(rounds):
        for b in plan_round(people, played, cover, 1, 5, 1):
            i, j = b.a - 1, b.b - 1
            count[(i, j)] += 1
            p = 1 / (1 + np.exp(-(strength[i] - strength[j])))
            for pair in range(b.start, b.stop):
                for swap in (0, 1):
                    a_won = rng.random() < p
                    outcome = "blue" if a_won == (swap == 0) else "red"
                    played.append(
                        StoredMatch(b.a, b.b, 0, pair, swap, 0, outcome, 1, False, False, None)
                    )
    return count


def test_the_schedule_plays_every_new_pairing_first_and_no_pairing_takes_every_block():
    count = _simulated([3.0, 0.0, 0.2, -0.3], 30)  # e0 beats the others nearly always
    assert len(count) == 6 and all(n >= 2 for n in count.values())
    assert max(count.values()) <= 12


def test_the_schedule_plays_the_pairing_with_fewer_games_among_even_entrants():
    from arena_cli.league.schedule import Coverage, plan_round
    from arena_cli.league.store import StoredMatch

    def even(a: int, b: int, n: int) -> list[StoredMatch]:
        return [
            StoredMatch(a, b, 0, p, s, 0, "blue", 1, False, False, None)
            for p in range(n)
            for s in (0, 1)
        ]

    played = even(1, 2, 4) + even(1, 3, 10) + even(2, 3, 10)
    cover = Coverage()
    for (a, b), n in (((1, 2), 4), ((1, 3), 10), ((2, 3), 10)):
        cover.add((a, b, 0), 0, n)
    (block,) = plan_round(_entrants(3), played, cover, 1, 5, 1)
    assert (block.a, block.b, block.start, block.stop) == (1, 2, 4, 9)


def test_an_older_schema_is_migrated_forward_in_one_step_and_recorded(tmp_path, monkeypatch):
    import sqlalchemy as sa

    from arena_cli.league import schema
    from arena_cli.league.store import Store

    db = league(tmp_path, "stop", "random")
    ran = []

    def step(conn):
        ran.append(1)
        conn.execute(sa.text("create table arena_notes (note text)"))

    monkeypatch.setattr(schema, "SCHEMA_VERSION", 3)
    monkeypatch.setitem(schema.MIGRATIONS, 2, step)
    with Store(db) as store:
        store.open()
        store.open()  # once migrated, never again
    assert ran == [1]
    with sqlite3.connect(db) as conn:
        assert conn.execute(
            "select value from arena_meta where key = 'schema_version'"
        ).fetchone() == ("3",)
        assert conn.execute("select count(*) from arena_notes").fetchone() == (0,)
    monkeypatch.setattr(schema, "SCHEMA_VERSION", 4)
    with pytest.raises(Exception, match="schema 3 has no migration to 4"), Store(db) as store:
        store.open()


def test_a_version_1_league_gains_the_combat_columns_and_keeps_its_matches(tmp_path):
    db = league(tmp_path, "stop", "random", pairs=2)
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0
    before = invoke("league", "show", db, "--csv").stdout
    as_version_1(db)  # the league as arena's schema 1 made it
    assert invoke("league", "show", db, "--csv").stdout == before
    with sqlite3.connect(db) as conn:
        columns = [row[1] for row in conn.execute("pragma table_info(arena_matches)")]
        version = conn.execute("select value from arena_meta where key = 'schema_version'")
        assert version.fetchone() == ("2",)
    assert columns[-6:] == [
        "blue1_health",
        "blue2_health",
        "red1_health",
        "red2_health",
        "first_2v1",
        "first_2v1_step",
    ]
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0  # plays on


def test_ctrl_c_in_a_play_keeps_the_stored_blocks_and_gives_the_others_back(tmp_path, plugins):
    db = league(tmp_path, "slow", "stop", "random", pairs=2)
    proc = subprocess.Popen(
        [*ARENA, "league", "play", db, "--matches", "400", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while _count(db)[0] < 8 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted:" in err and "given back" in err, err
    with sqlite3.connect(db) as conn:
        left = conn.execute("select count(*) from arena_blocks where state = 'claimed'").fetchone()
    assert left == (0,)
    _blocks_whole(db)


def test_a_checkpoint_replaced_during_a_play_stops_it_and_no_match_is_made_up(
    tmp_path, monkeypatch
):
    from arena_cli.league import play as league_play
    from arena_cli.learn.ppo import checkpoint

    mine = tmp_path / "mine.pt"
    mine.write_bytes(Path("policies/checkpoints/ppo-league.pt").read_bytes())
    db = league(tmp_path, "stop", f"ppo:{mine}")
    real = league_play.check_entrants

    def then_replaced(*args):  # training writes the same path once the play has begun
        out = real(*args)
        meta, network, _, _ = checkpoint.load(mine)
        checkpoint.save(mine, {**meta, "steps_trained": 1}, network)
        return out

    monkeypatch.setattr(league_play, "check_entrants", then_replaced)
    done = invoke("league", "play", db, "--matches", "16", "--quiet")
    assert done.exit_code == 1 and "its file changed" in one_error_line(done)
    assert "add it again as a new entrant" in one_error_line(done)
    assert _count(db) == (0, 0)
    with sqlite3.connect(db) as conn:
        assert conn.execute("select count(*) from arena_blocks").fetchone() == (0,)


def _tournament(tmp_path: Path) -> Path:
    out = tmp_path / "t"
    done = invoke(
        "tournament", "stop", "random", "scripted:focus", "--pairs", "10", "--bootstrap", "50",
        "--out", str(out), "--quiet",
    )  # fmt: skip
    assert done.exit_code == 0, done.output
    return out


def test_an_import_is_all_or_nothing_and_refuses_a_damaged_tournament(tmp_path):
    out = _tournament(tmp_path)
    lines = (out / "matches.csv").read_text().splitlines()
    db = str(tmp_path / "l.db")
    assert invoke("league", "create", db).exit_code == 0
    for k, (text, needle) in enumerate(
        (
            ("\n".join(lines[:-1]) + "\n", "are not 0..N-1 in both colours"),  # a row short
            ("\n".join([*lines[:-1], lines[-3]]) + "\n", "twice"),  # one twice, one missing
            (
                "\n".join([lines[0], lines[1].replace(",200,", ",99999999999,"), *lines[2:]]),
                "line 2",
            ),
        )
    ):
        bad = tmp_path / f"bad{k}"
        bad.mkdir()
        (bad / "tournament.json").write_bytes((out / "tournament.json").read_bytes())
        (bad / "matches.csv").write_text(text)
        done = invoke("league", "import", db, str(bad))
        assert done.exit_code == 2 and needle in one_error_line(done), done.output
    with sqlite3.connect(db) as conn:
        assert conn.execute("select count(*) from arena_entrants").fetchone() == (0,)
    assert _count(db) == (0, 0)
    done = invoke("league", "import", db, str(out))
    assert done.exit_code == 0 and "imported 60 matches" in done.output


def test_bad_places_and_names_are_one_line_and_never_change_a_file(tmp_path):
    import hashlib

    foreign = tmp_path / "foreign.db"
    with sqlite3.connect(foreign) as conn:
        conn.execute("create table people (name text)")
    empty = tmp_path / "empty.txt"
    empty.write_bytes(b"")
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (foreign, empty)}
    for where, needle in (
        (str(foreign), "not an arena league"),
        (str(empty), "not a SQLite file"),
        (str(tmp_path), "a folder, not a file"),
        ("", "give the league's file or a postgresql:// URL"),  # it said "a folder"
        (f"sqlite:///{tmp_path}/nosuch.db", "no such file"),
        (f"sqlite:///{tmp_path}/x.db?timeout=abc", "a SQLite league is a file"),
        ("sqlite+pysqlcipher:///x.db", "not a database this arena uses"),
        ("postgresql://u:secret@h:notaport/db", "not a database URL arena can read"),
    ):
        done = invoke("league", "show", where)
        assert done.exit_code != 0 and needle in one_error_line(done), (where, done.output)
        assert "secret" not in done.output
    assert not (tmp_path / "nosuch.db").exists()
    assert before == {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (foreign, empty)}
    db = league(tmp_path, "stop")
    for name in ("a\udcffb", "x" * 401, "two\nlines"):
        done = invoke("league", "add", db, "random", "--name", name)
        assert done.exit_code == 2 and "an entrant's name must be" in one_error_line(done)
    with sqlite3.connect(db) as conn:
        conn.execute("update arena_entrants set described = '{'")
    done = invoke("league", "show", db)
    assert done.exit_code == 2 and "its entrant records are damaged" in one_error_line(done)


def test_a_claim_s_owner_is_alive_only_while_its_very_process_runs(tmp_path):
    from arena_cli.league import store

    me = store.owner_id()
    assert store._alive_here(me) is True
    host, boot, pidns, pid, started, when = me.split("|")
    assert (
        store._alive_here("|".join([host, boot, pidns, pid, str(int(started) + 1), when])) is False
    )
    assert store._alive_here("|".join([host, boot, pidns, "999999999", started, when])) is False
    assert store._alive_here("|".join(["elsewhere", boot, pidns, pid, started, when])) is None
    assert store._alive_here("|".join([host, boot, "pid:[1]", pid, started, when])) is None
    assert store.gone("elsewhere|x|y|1|2|3", expires=10.0, now=11.0)
    assert not store.gone("elsewhere|x|y|1|2|3", expires=12.0, now=11.0)


def test_a_claim_lost_to_another_process_is_not_committed_and_a_heartbeat_renews_claims(
    tmp_path,
):
    from arena_cli.league.store import Block, Store, StoredMatch

    db = league(tmp_path, "stop", "random")
    block = Block(1, 2, 0, 0, 1)
    played = [StoredMatch(1, 2, 0, 0, s, 0, "timeout", 5, False, False, None) for s in (0, 1)]
    with Store(db) as store:
        store.open()
        assert store.claim(block)
        with sqlite3.connect(db) as conn:
            before = conn.execute("select expires from arena_blocks").fetchone()[0]
        with store.heartbeat(every=0.05):
            time.sleep(0.3)
        with sqlite3.connect(db) as conn:
            assert conn.execute("select expires from arena_blocks").fetchone()[0] > before
            conn.execute("update arena_blocks set owner = 'elsewhere|x|y|1|2|3'")
        assert not store.commit(block, played)  # taken over meanwhile: nothing stored
    assert _count(db) == (0, 0)


def test_a_policy_that_cannot_be_made_is_blamed_but_a_file_that_changed_is_not(plugins):
    from arena_cli.engine.prepare import read_map
    from arena_cli.jobs.chunks import Chunk, Job, Matchup, play_chunk

    source = read_map("icra2019")
    shipped = "ppo:ppo-league.pt"

    def outcome(blue: str, red: str, pinned: dict):
        matchup = Matchup(blue, red, source.sha256, 20)
        job = Job({source.sha256: source}, (matchup,), 5.0, pinned)
        return play_chunk(job, Chunk(0, 0, 0, 2, 0))

    made_badly = outcome("stop", "broken", {})
    assert made_badly.failure and made_badly.culprit == "red"
    changed = outcome(shipped, "stop", {shipped: "0" * 64})
    assert "its file changed" in changed.failure and changed.culprit is None


def damaged_copy(db: str, bad: Path, change: str) -> Path:
    """A copy of league `db` at `bad` with one SQL `change` made to it."""
    bad.write_bytes(Path(db).read_bytes())
    with sqlite3.connect(bad) as conn:
        conn.execute(change)
    return bad


def test_damaged_block_records_are_one_line(tmp_path):
    db = league(tmp_path, "stop", "random", pairs=2)
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0
    for change in (
        "update arena_blocks set start = 'x' where id = 1",
        "update arena_blocks set stop = -5 where id = 1",
        "update arena_blocks set state = 'claimed', owner = 'q', expires = 'abc' where id = 1",
    ):
        bad = damaged_copy(db, tmp_path / "bad.db", change)
        done = invoke("league", "play", str(bad), "--matches", "8", "--quiet")
        assert done.exit_code == 2 and "its block records are damaged" in one_error_line(done)
    with sqlite3.connect(bad) as conn:
        conn.execute("update arena_blocks set finished = 'x'")
    done = invoke("league", "report", str(bad), "--out", str(tmp_path / "r.html"))
    assert done.exit_code == 2 and "damaged" in one_error_line(done), done.output


def test_rules12_a_combat_league_stores_health_and_matches_a_combat_tournament(tmp_path):
    db = league(tmp_path, "astar", "scripted:focus", pairs=10, rules="combat")
    assert invoke("league", "play", db, "--matches", "20", "--quiet").exit_code == 0
    rows = exported(db, tmp_path)
    folder = tmp_path / "t"
    combat_tournament(folder, "astar", "scripted:focus")
    with open(folder / "matches.csv") as handle:
        played = list(csv.DictReader(handle))
    keys = ("pair", "swap", "seed", "outcome", "steps", "blue1_health", "red2_health", "first_2v1")

    def key(r):
        return int(r["pair"]), int(r["swap"])

    assert [{k: r[k] for k in keys} for r in sorted(rows, key=key)] == [
        {k: r[k] for k in keys} for r in sorted(played, key=key)
    ]
    # the league's table is the tournament's: points and the first-2 vs 1 rate
    shown = invoke("league", "show", db, "--csv")
    table = {r["policy"]: r for r in csv.DictReader(shown.stdout.splitlines())}
    with open(folder / "standings.csv") as handle:
        standings = {r["policy"]: r for r in csv.DictReader(handle)}
    for name in ("astar", "scripted:focus"):
        for column in ("2v1_rate", "score", "rating"):
            assert float(table[name][column]) == pytest.approx(float(standings[name][column]))
    # a combat tournament goes into a combat league, never into a stag-hunt one
    (tmp_path / "x").mkdir()
    (tmp_path / "y").mkdir()
    other = league(tmp_path / "x", "astar", "scripted:focus", pairs=10)
    refused = invoke("league", "import", other, str(folder))
    assert refused.exit_code != 0 and "rules" in one_error_line(refused)
    fresh = league(tmp_path / "y", pairs=10, rules="combat")
    assert invoke("league", "import", fresh, str(folder)).exit_code == 0
    assert invoke("league", "show", fresh, "--csv").stdout == shown.stdout


def as_version_1(league: str) -> None:
    """Make a league look as a version 1 arena left it: no combat columns, version 1."""
    import sqlalchemy as sa

    from arena_cli.league.store import Store

    with Store(league) as store, store.transaction() as conn:
        for column in ("blue1", "blue2", "red1", "red2"):
            conn.execute(sa.text(f"alter table arena_matches drop column {column}_health"))
        conn.execute(sa.text("alter table arena_matches drop column first_2v1"))
        conn.execute(sa.text("alter table arena_matches drop column first_2v1_step"))
        conn.execute(sa.text("update arena_meta set value = '1' where key = 'schema_version'"))


def opened_at_once(league: str, monkeypatch) -> None:
    """Two openers of a version 1 league at once (its migration slowed so that both are
    inside it together): both open it, the columns are added once, and it reads version 2."""
    import threading

    from arena_cli.league import schema
    from arena_cli.league.store import Store

    as_version_1(league)
    step = schema.MIGRATIONS[1]

    def slow(conn):
        time.sleep(0.5)
        step(conn)

    monkeypatch.setitem(schema.MIGRATIONS, 1, slow)
    errors: list[BaseException] = []

    def open_it() -> None:
        try:
            with Store(league) as store:
                store.open()
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=open_it) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert invoke("league", "add", league, "stop").exit_code == 0  # and it is a league


def test_two_arenas_opening_a_version_1_league_at_once_migrate_it_once(tmp_path, monkeypatch):
    opened_at_once(league(tmp_path), monkeypatch)


def test_a_match_row_with_some_combat_cells_empty_is_damaged(tmp_path):
    # regression: one health cell set on a stag-hunt row (the others empty) was read as no
    # health at all, and the row passed as a stag-hunt match
    db = league(tmp_path, "astar", "stop")
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0
    for change in (
        "update arena_matches set blue1_health = 5 where id = 1",
        "update arena_matches set first_2v1 = 'none' where id = 1",
    ):
        bad = damaged_copy(db, tmp_path / "bad.db", change)
        done = invoke("league", "show", str(bad), "--csv")
        assert done.exit_code == 2 and "match records are damaged" in one_error_line(done), change


def test_a_stored_match_whose_outcome_seed_steps_or_pair_do_not_fit_is_damaged(tmp_path):
    # each of these passed show, export and play (an outcome edited changed the ratings)
    db = league(tmp_path, "astar", "stop")
    assert invoke("league", "play", db, "--matches", "8", "--quiet").exit_code == 0
    with sqlite3.connect(db) as conn:
        winner = conn.execute("select outcome from arena_matches where id = 1").fetchone()[0]
    other = "red" if winner == "blue" else "blue"
    for change in (
        f"update arena_matches set outcome = '{other}' where id = 1",
        "update arena_matches set seed = 42 where id = 1",
        "update arena_matches set steps = -5 where id = 1",
        "update arena_matches set steps = 99999999 where id = 1",
        "insert",  # a copy as pair 5, its seed another pair's
    ):
        if change == "insert":
            with sqlite3.connect(db) as conn:
                names = [r[1] for r in conn.execute("pragma table_info(arena_matches)")]
            kept = [n for n in names if n != "id"]
            picked = ", ".join("5" if n == "pair" else n for n in kept)
            change = f"insert into arena_matches ({', '.join(kept)}) select {picked} from "
            change += "arena_matches where id = 1"
        bad = damaged_copy(db, tmp_path / "bad.db", change)
        # one check reads them for every command (show's standings cost seconds: export's none)
        done = invoke("league", "export", str(bad), "--out", str(tmp_path / "x.csv"))
        assert done.exit_code == 2, (change, done.output)
        assert "match records are damaged" in one_error_line(done), change
    shown = invoke("league", "show", str(bad))
    assert shown.exit_code == 2 and "match records are damaged" in one_error_line(shown)


def test_an_import_refuses_a_row_the_rules_do_not_allow_and_edited_settings(tmp_path):
    # a timeout edited into a win (its successes left), or ended short of max_steps, and a
    # tournament.json whose pairs were edited were imported
    out = _tournament(tmp_path)
    lines = (out / "matches.csv").read_text().splitlines()
    db = str(tmp_path / "l.db")
    assert invoke("league", "create", db).exit_code == 0
    row = next(k for k, x in enumerate(lines) if ",timeout,200,0,0" in x)
    info = json.loads((out / "tournament.json").read_text())
    info["settings"]["pairs"] += 1

    def edited(old: str, new: str) -> list[str]:
        return [*lines[:row], lines[row].replace(old, new), *lines[row + 1 :]]

    for k, (rows, record) in enumerate(
        (
            (edited(",timeout,200,0,0", ",blue,200,0,0"), None),
            (edited(",timeout,200,", ",timeout,199,"), None),
            (lines, json.dumps(info)),
        )
    ):
        bad = tmp_path / f"bad{k}"
        bad.mkdir()
        (bad / "tournament.json").write_text(record or (out / "tournament.json").read_text())
        (bad / "matches.csv").write_text("\n".join(rows) + "\n")
        done = invoke("league", "import", db, str(bad))
        assert done.exit_code == 2, done.output
        needle = "edited since the tournament was played" if record else f"line {row + 1}"
        assert needle in one_error_line(done), done.output
    assert _count(db) == (0, 0)


def test_rules12_a_combat_import_reads_the_leagues_maps_only_as_they_were_made(tmp_path):
    # regression: the max_steps a combat import checks its rows against was read from the map
    # file as it is now, unchecked; a map edited since the league was made is refused as such
    map_file = tmp_path / "arena.yaml"
    map_file.write_bytes(Path("maps/icra2019.yaml").read_bytes())
    db = league(tmp_path, maps=(str(map_file),), pairs=4, rules="combat")
    folder = tmp_path / "t"
    made = invoke(
        "tournament", "astar", "stop", "--map", str(map_file), "--pairs", "4",
        "--rules", "combat", "--out", str(folder), "--quiet",
    )  # fmt: skip
    assert made.exit_code == 0, made.output
    text = map_file.read_text()
    assert "max_steps: 200" in text
    map_file.write_text(text.replace("max_steps: 200", "max_steps: 300"))
    refused = invoke("league", "import", db, str(folder))
    assert refused.exit_code == 2 and "layout changed" in one_error_line(refused), refused.output


def test_an_export_or_report_never_replaces_the_league_it_reads(tmp_path):
    # `--out L.db --overwrite` wrote the CSV (the page) over the league's own file
    import hashlib

    db = league(tmp_path, "stop")
    before = hashlib.sha256(Path(db).read_bytes()).hexdigest()
    for command in ("export", "report"):
        for place in (db, f"sqlite:///{db}"):
            done = invoke("league", command, place, "--out", db, "--overwrite")
            assert done.exit_code == 2, done.output
            assert "is an input of this command" in one_error_line(done)
    assert hashlib.sha256(Path(db).read_bytes()).hexdigest() == before


def test_a_stag_hunt_import_needs_no_map_file(tmp_path):
    # the check of each row read the league's maps again: a map moved away refused it
    from arena_cli.world.mapfile import load_map

    mine = tmp_path / "mine.yaml"
    mine.write_bytes(Path(load_map("open").source).read_bytes())
    out = tmp_path / "t"
    played = invoke("tournament", "stop", "random", "--map", str(mine), "--pairs", "2",
                    "--out", str(out), "--quiet")  # fmt: skip
    assert played.exit_code == 0, played.output
    db = str(tmp_path / "l.db")
    assert invoke("league", "create", db, "--map", str(mine), "--pairs", "2").exit_code == 0
    mine.unlink()
    done = invoke("league", "import", db, str(out))
    assert done.exit_code == 0 and "imported 4 matches" in done.output, done.output
