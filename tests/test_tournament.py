"""arena tournament and arena duel: pairings, colour-swapped pairs, scores, ratings, SPRT,
resume, workers and the Dask backend (docs/rules.md section 10)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from arena_cli.base.seeds import match_seed
from arena_cli.cli.app import app
from arena_cli.jobs.settings import Format, TournamentSettings
from arena_cli.jobs.standings import score_of

runner = CliRunner()
FILES = ("matches.csv", "pairings.csv", "standings.csv", "crosstable.csv")


def invoke(*args: str):
    return runner.invoke(app, list(args))


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


#: A small round robin: three scripted policies, 30 pairs, seed 4, 200 bootstrap resamples.
SMALL = (
    "tournament",
    "scripted:focus",
    "scripted:chase",
    "random",
    "--pairs",
    "30",
    "--seed",
    "4",
    "--bootstrap",
    "200",
)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("t") / "rr"
    result = invoke(
        *SMALL,
        "--out",
        str(out),
    )
    assert result.exit_code == 0, result.output
    return out, result


def test_rules10_round_robin_plays_every_unordered_pair_and_gauntlet_the_first_against_all():
    rr = TournamentSettings(("a", "b", "c", "d"))
    assert rr.pairings() == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    g = TournamentSettings(("a", "b", "c", "d"), Format.GAUNTLET)
    assert g.pairings() == [(0, 1), (0, 2), (0, 3)]


@pytest.mark.parametrize(
    "args,needle",
    [
        (["astar", "astar"], "given twice"),
        (["astar"], "at least two"),
        (["astar", "stop", "--map", "open", "--map", "open"], "given twice"),
    ],
)
def test_rules10_bad_tournaments_are_one_line_and_exit_2(tmp_path, args, needle):
    result = invoke("tournament", *args, "--out", str(tmp_path / "o"))
    assert result.exit_code == 2 and needle in result.output
    assert not (tmp_path / "o").exists()


def test_rules10_each_spawn_is_played_twice_with_the_colours_swapped(small):
    out, _ = small
    matches = rows(out / "matches.csv")
    assert len(matches) == 3 * 2 * 30
    by = {}
    for r in matches:
        by.setdefault((r["pairing"], int(r["pair"])), []).append(r)
    for (pairing, pair), two in by.items():
        a, b = pairing.split(" vs ")
        assert [int(r["swap"]) for r in two] == [0, 1]
        assert (two[0]["blue"], two[0]["red"]) == (a, b)
        assert (two[1]["blue"], two[1]["red"]) == (b, a)
        # the same match seed, hence the same spawn, for both colours and every pairing
        assert int(two[0]["seed"]) == int(two[1]["seed"]) == match_seed(4, 0, pair)


def test_rules10_a_match_scores_1_0_or_a_half_each():
    assert score_of("blue", "blue") == 1 and score_of("red", "blue") == 0
    assert score_of("draw", "red") == 0.5 and score_of("timeout", "blue") == 0.5


def test_rules10_pairings_and_standings_add_up_from_the_matches(small):
    out, _ = small
    matches = rows(out / "matches.csv")
    for p in rows(out / "pairings.csv"):
        mine = [r for r in matches if r["pairing"] == f"{p['a']} vs {p['b']}"]
        a_score, pent = 0.0, [0] * 5
        pairs: dict[int, float] = {}
        for r in mine:
            team = "blue" if r["blue"] == p["a"] else "red"
            s = score_of(r["outcome"], team)
            a_score += s
            pairs[int(r["pair"])] = pairs.get(int(r["pair"]), 0.0) + s
        for total in pairs.values():
            pent[int(round(2 * total))] += 1
        assert float(p["a_score"]) == pytest.approx(a_score)
        assert float(p["b_score"]) == pytest.approx(len(mine) - a_score)
        assert [
            int(p[k]) for k in ("pairs_0", "pairs_0.5", "pairs_1", "pairs_1.5", "pairs_2")
        ] == pent
        assert int(p["matches"]) == len(mine) == 2 * int(p["pairs"])
        assert int(p["draws"]) == sum(r["outcome"] == "draw" for r in mine)
    table = rows(out / "standings.csv")
    assert [int(r["rank"]) for r in table] == [1, 2, 3]
    ratings = [float(r["rating"]) for r in table]
    assert ratings == sorted(ratings, reverse=True) and sum(ratings) == pytest.approx(0, abs=1e-2)
    for r in table:
        assert float(r["ci_low"]) <= float(r["rating"]) <= float(r["ci_high"])
        assert int(r["matches"]) == 2 * 2 * 30
    assert table[-1]["los_next"] == "" and 0.5 <= float(table[0]["los_next"]) <= 1
    cross = rows(out / "crosstable.csv")
    assert [r["policy"] for r in cross] == [r["policy"] for r in table]
    assert (out / "crosstable.png").read_bytes()[:4] == b"\x89PNG"
    info = json.loads((out / "tournament.json").read_text())
    assert info["status"] == "complete" and len(info["maps"][0]["sha256"]) == 64


def test_rules10_the_same_command_gives_the_same_files_and_intervals_on_two_workers(
    small, tmp_path
):
    out, _ = small
    again = tmp_path / "w2"
    result = invoke(
        *SMALL,
        "--out",
        str(again),
        "--workers",
        "2",
        "--quiet",
    )
    assert result.exit_code == 0, result.output
    for name in FILES:
        assert (again / name).read_bytes() == (out / name).read_bytes(), name


def test_rules10_another_seed_gives_other_intervals(small, tmp_path):
    out, _ = small
    other = tmp_path / "s5"
    assert (
        invoke(
            *SMALL[:-4],
            "--seed",
            "5",
            "--bootstrap",
            "200",
            "--out",
            str(other),
            "--quiet",
        ).exit_code
        == 0
    )
    assert (other / "standings.csv").read_bytes() != (out / "standings.csv").read_bytes()


def test_rules10_an_interrupted_tournament_resumes_to_the_same_files(tmp_path, plugins):
    base = ["--pairs", "120", "--seed", "2", "--bootstrap", "100", "--quiet"]
    full, cut = tmp_path / "full", tmp_path / "cut"
    # `interrupt:5` stands still like `stop` and presses Ctrl-C on the fifth batch
    assert (
        invoke(
            "tournament", "stop", "random", "scripted:focus", *base, "--out", str(full)
        ).exit_code
        == 0
    )
    specs = ["interrupt:5", "random", "scripted:focus"]
    result = invoke("tournament", *specs, *base, "--out", str(cut))
    assert result.exit_code == 130 and "arena tournament --resume" in result.output
    assert json.loads((cut / "tournament.json").read_text())["status"] == "interrupted"
    result = invoke("tournament", "--resume", str(cut), "--quiet")
    assert result.exit_code == 0, result.output
    for name in ("pairings.csv", "crosstable.csv"):
        assert (cut / name).read_text().replace("interrupt:5", "stop") == (
            (full / name).read_text()
        )
    assert json.loads((cut / "tournament.json").read_text())["status"] == "complete"


def test_rules10_a_crashing_policy_is_named_with_its_pairing_and_seed(tmp_path, plugins):
    out = tmp_path / "o"
    result = invoke("tournament", "stop", "crash", "--pairs", "5", "--out", str(out), "--quiet")
    assert result.exit_code == 1
    line = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(line) == 1 and "policy crash (red) at step 0 raised RuntimeError" in line[0]
    assert "stop vs crash on icra2019: pair 0 (seed" in line[0]
    assert json.loads((out / "tournament.json").read_text())["status"] == "failed"


def test_rules10_duel_accepts_h1_for_a_clearly_stronger_policy(tmp_path):
    out = tmp_path / "d"
    result = invoke("duel", "astar", "random", "--sprt", "0,20", "--out", str(out))
    assert result.exit_code == 0, result.output
    info = json.loads((out / "duel.json").read_text())
    assert info["verdict"] == "H1" and info["pairs"] <= 500 and info["llr"] >= info["upper"]
    assert sum(info["pentanomial"]) == info["pairs"] and "H1 accepted" in result.output
    assert len(rows(out / "matches.csv")) == 2 * info["pairs"]


def test_rules10_duel_of_a_policy_against_itself_accepts_h0(tmp_path):
    # the same policy under two spellings (one spec twice is refused: tests/test_duel_options.py)
    out = tmp_path / "d"
    a, b = "astar", "astar:look=1"
    result = invoke("duel", a, b, "--sprt", "0,20", "--out", str(out))
    assert result.exit_code == 1, result.output
    info = json.loads((out / "duel.json").read_text())
    assert info["verdict"] == "H0" and info["llr"] <= info["lower"]
    assert info["pentanomial"][2] == info["pairs"]  # every pair scores exactly 1


def test_rules10_duel_without_a_decision_at_max_pairs_exits_3(tmp_path):
    out = tmp_path / "d"
    result = invoke(
        "duel", "astar", "astar:safe=0", "--sprt", "0,5", "--max-pairs", "100", "--out", str(out)
    )
    assert result.exit_code == 3, result.output
    assert json.loads((out / "duel.json").read_text())["verdict"] == "inconclusive"


@pytest.mark.slow
@pytest.mark.parametrize(
    "a,b,sprt,ranges",
    [("scripted:focus", "random", "0,20", 1), ("astar", "astar:stag=nearest", "-5,5", 2)],
)
def test_rules10_duel_decides_at_the_same_chunk_on_any_workers(tmp_path, a, b, sprt, ranges):
    outs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        result = invoke(
            "duel",
            a,
            b,
            "--sprt",
            sprt,
            "--out",
            str(out),
            "--workers",
            workers,
            "--quiet",
        )
        assert result.exit_code == 0, result.output
        outs.append(out)
    assert (outs[0] / "matches.csv").read_bytes() == (outs[1] / "matches.csv").read_bytes()
    one, two = (json.loads((o / "duel.json").read_text()) for o in outs)
    assert (one["pairs"], one["llr"], one["verdict"]) == (two["pairs"], two["llr"], two["verdict"])
    assert one["pairs"] == 100 * ranges  # decided after this many ranges of 100 pairs


def test_rules10_duel_without_sprt_plays_its_pairs_and_reports_elo(tmp_path):
    out = tmp_path / "d"
    result = invoke("duel", "scripted:focus", "random", "--pairs", "20", "--out", str(out))
    assert result.exit_code == 0, result.output
    info = json.loads((out / "duel.json").read_text())
    assert info["verdict"] is None and info["pairs"] == 20 and info["llr"] is None
    lo, hi = info["elo_ci"]
    assert lo <= info["elo"] <= hi


def test_rules10_the_dask_backend_gives_the_same_files_as_the_local_one(small, tmp_path):
    pytest.importorskip("dask.distributed")
    out, _ = small
    dask = tmp_path / "dask"
    result = invoke(
        *SMALL,
        "--out",
        str(dask),
        "--backend",
        "dask",
        "--workers",
        "2",
        "--quiet",
    )
    assert result.exit_code == 0, result.output
    for name in FILES:
        assert (dask / name).read_bytes() == (out / name).read_bytes(), name
    run_local, run_dask = tmp_path / "rl", tmp_path / "rd"
    args = [
        "run",
        "--blue",
        "astar",
        "--red",
        "scripted:focus",
        "--rounds",
        "2",
        "--matches",
        "60",
        "--trace",
        "--quiet",
    ]
    assert invoke(*args, "--out", str(run_local)).exit_code == 0
    assert invoke(*args, "--out", str(run_dask), "--backend", "dask").exit_code == 0
    for name in ("matches.csv", "trace.jsonl"):
        assert (run_dask / name).read_bytes() == (run_local / name).read_bytes()


def test_rules10_an_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr("arena_cli.jobs.backends.SCHEDULER_TIMEOUT_S", 0.5)  # the test's patience
    result = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        "stop",
        "--backend",
        "dask",
        "--scheduler",
        "tcp://127.0.0.1:9",
        "--out",
        str(tmp_path / "o"),
        "--quiet",
    )
    assert result.exit_code == 2 and "cannot reach the Dask scheduler" in result.output


@pytest.mark.parametrize("command", ["duel", "tournament"])
def test_resuming_a_finished_one_says_what_it_is(tmp_path, command):
    out = tmp_path / "o"
    assert invoke(
        command, "stop", "random", "--pairs", "5", "--out", str(out), "--quiet"
    ).exit_code in (0, 1)
    result = invoke(command, "--resume", str(out))
    assert result.exit_code == 2 and f"holds a complete {command};" in result.output
