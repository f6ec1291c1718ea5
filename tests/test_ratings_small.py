"""Ratings from too little data (docs/rules.md section 10): no interval from a bootstrap over
too few pairs, no rating without a match, and a rating that is only a bound says so in
standings.csv."""

from __future__ import annotations

import csv
from pathlib import Path

from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.jobs.settings import TournamentSettings
from arena_cli.jobs.standings import PairingTally, standings
from arena_cli.stats.ratings import MIN_BOOTSTRAP_PAIRS

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args))


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def tally(a: int, b: int, scores: list[tuple[float, float]]) -> PairingTally:
    t = PairingTally("icra2019", a, b)
    for p, (s1, s2) in enumerate(scores):
        t.score1[p], t.score2[p] = s1, s2
        t.matches += 2
        t.a_points += s1 + s2
    return t


def test_one_pair_per_pairing_gives_ratings_without_intervals(tmp_path):
    out = tmp_path / "o"
    result = invoke(
        "tournament", "stop", "random", "scripted:focus", "--pairs", "1", "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    table = rows(out / "standings.csv")
    assert all(r["rating"] for r in table)
    assert all(r["ci_low"] == r["ci_high"] == r["los_next"] == "" for r in table)
    assert "100.0%" not in result.output and "n/a" in result.output
    assert f"fewer than {MIN_BOOTSTRAP_PAIRS} complete spawn pairs" in result.output


def test_enough_pairs_give_intervals_and_los(tmp_path):
    out = tmp_path / "o"
    pairs = str(MIN_BOOTSTRAP_PAIRS)
    result = invoke("tournament", "stop", "random", "--pairs", pairs, "--out", str(out), "--quiet")
    assert result.exit_code == 0, result.output
    table = rows(out / "standings.csv")
    assert all(r["ci_low"] and r["ci_high"] for r in table) and table[0]["los_next"]
    assert float(table[0]["ci_low"]) < float(table[0]["ci_high"])


def test_a_perfect_score_is_marked_a_bound_in_standings_csv(tmp_path):
    out = tmp_path / "o"
    result = invoke("tournament", "scripted:focus", "stop", "--pairs", "1", "--out", str(out))
    assert result.exit_code == 0, result.output
    table = {r["policy"]: r for r in rows(out / "standings.csv")}
    assert table["scripted:focus"]["bound"] == "lower" and table["stop"]["bound"] == "upper"


def test_a_bound_has_no_interval_even_with_many_pairs():
    s = TournamentSettings(("a", "b", "c"), pairs=20, bootstrap=50)
    won = tally(0, 1, [(1.0, 1.0)] * 20)  # a beats b in every match
    split = tally(0, 2, [(1.0, 0.0)] * 20)
    other = tally(1, 2, [(1.0, 0.5)] * 10 + [(0.0, 0.5)] * 10)
    table, _ = standings(s, [won, split, other])
    by = {row.policy: row for row in table}
    assert by["a"].bound == "" and by["b"].bound == "" and by["a"].ci_low is not None
    lone = standings(s, [won, tally(0, 2, [(1.0, 1.0)] * 20), other])[0]
    top = next(r for r in lone if r.policy == "a")
    assert top.bound == "lower" and top.rating is not None and top.ci_low is None


def test_a_policy_without_a_complete_pair_has_no_rating():
    s = TournamentSettings(("a", "b", "c"), pairs=20, bootstrap=50)
    played = tally(0, 1, [(1.0, 0.5), (0.0, 0.5)] * 10)
    half = PairingTally("icra2019", 0, 2)  # only the first colour of one pair came back
    half.score1[0], half.matches, half.a_points = 1.0, 1, 1.0
    table, _ = standings(s, [played, half, PairingTally("icra2019", 1, 2)])
    by = {row.policy: row for row in table}
    assert by["c"].rating is None and by["c"].ci_low is None and by["c"].ci_high is None
    assert by["c"].rank == 3 and by["c"].matches == 1
    assert by["a"].rating is not None and by["b"].rating is not None
    assert abs(by["a"].rating + by["b"].rating) < 1e-9  # centred on the rated policies
    assert by["b"].los_next is None  # nothing rated below it


def test_a_policy_without_matches_has_an_empty_rating_in_the_files(tmp_path, plugins):
    out = tmp_path / "o"
    result = invoke("tournament", "stop", "random", "crash", "--pairs", "12", "--out", str(out))
    assert result.exit_code == 1
    table = {r["policy"]: r for r in rows(out / "standings.csv")}
    assert table["crash"]["matches"] == "0" and table["crash"]["rating"] == ""
    assert table["crash"]["rank"] == "3" and table["stop"]["rating"] != ""


def test_standings_columns_end_with_the_bound():
    from arena_cli.jobs.standings import STANDING_COLUMNS

    assert STANDING_COLUMNS[-1] == "bound" and STANDING_COLUMNS[:-1] == (
        "rank", "policy", "rating", "ci_low", "ci_high", "score", "matches", "2v1_rate",
        "los_next",
    )  # fmt: skip
