"""Report pages: built from sample data, self-contained, escaped, and alive in a browser."""

from __future__ import annotations

import base64
import html.parser
import re

import numpy as np
import pytest

from arena_cli.jobs.results import RoundSummary
from arena_cli.jobs.runfolder import RunInfo
from arena_cli.jobs.standings import Crosstable, Pairing, Standing
from arena_cli.output.replay_facts import ReplayMatch
from arena_cli.output.report_models import (
    ReplayPick,
    RunReport,
    TournamentReport,
    pick_replays,
)
from arena_cli.output.report_pages import (
    PAIRINGS_SHOWN,
    STANDINGS_SHOWN,
    SUMMARY_SHOWN,
    run_report_html,
    tournament_report_html,
    write_run_report,
    write_tournament_report,
)
from arena_cli.stats.intervals import wilson
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map

HOSTILE = "<script>alert(\"x\")</script> & 'quoted' $x^2$"
ESCAPED = "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#x27;quoted&#x27; $x^2$"


class _Tables(html.parser.HTMLParser):
    """Each <table> by class: its header rows (in <thead>) and body rows, as cell text."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, dict[str, list[list[str]]]] = {}
        self.images: list[str] = []
        self._table: dict | None = None
        self._part = "rows"
        self._row: list[str] | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = self.tables[a.get("class", "")] = {"header": [], "rows": []}
        elif tag == "thead":
            self._part = "header"
        elif tag == "tr" and self._table is not None:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []
        elif tag == "img":
            self.images.append(a.get("src", ""))

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        elif tag == "tr" and self._row is not None and self._table is not None:
            self._table[self._part].append(self._row)
            self._row = None
        elif tag == "thead":
            self._part = "rows"
        elif tag == "table":
            self._table = None


def parse(page: str) -> _Tables:
    parser = _Tables()
    parser.feed(page)
    return parser


def summary_rows(rounds: int = 4, n: int = 50) -> list[RoundSummary]:
    rng = np.random.default_rng(7)
    rows, tot = [], np.zeros(4, dtype=int)
    for r in range(rounds):
        blue, red, draws = (
            int(rng.integers(15, 35)),
            int(rng.integers(5, 15)),
            int(rng.integers(0, 4)),
        )
        timeouts = n - (blue + red - draws)
        rows.append(_row(r, n, blue, red, draws, timeouts))
        tot += (blue, red, draws, timeouts)
    rows.append(_row("all", rounds * n, *tot.tolist()))
    return rows


def _row(label, n, blue_s, red_s, draws, timeouts) -> RoundSummary:
    (bl, bh), (rl, rh) = wilson(blue_s, n), wilson(red_s, n)
    return RoundSummary(label, n, blue_s / n, red_s / n, draws, timeouts, bl, bh, rl, rh, 17.25)


def info() -> RunInfo:
    return RunInfo(
        blue="astar",
        red=HOSTILE,
        map="icra2019",
        rounds=4,
        matches=50,
        seed=3,
        observability="fused",
        status="complete",
        arena_version="9.9.9",
        max_steps=200,
        extra={"map sha256": "f00d"},
    )


def _png_ok(src: str) -> bool:
    assert src.startswith("data:image/png;base64,")
    return base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_report_has_settings_summary_figures_and_outcomes(tmp_path):
    rows = summary_rows()
    page = run_report_html(RunReport(info(), rows))
    doc = parse(page)
    settings = dict(doc.tables["settings"]["rows"])
    for key, value in (
        ("blue policy", "astar"),
        ("red policy", HOSTILE),
        ("map", "icra2019"),
        ("rounds", "4"),
        ("matches per round", "50"),
        ("base seed", "3"),
        ("observability", "fused"),
        ("status", "complete"),
        ("arena version", "9.9.9"),
        ("map sha256", "f00d"),
    ):
        assert settings[key] == value
    summary = doc.tables["summary"]
    assert summary["header"][0] == list(SUMMARY_SHOWN)
    assert [r[0] for r in summary["rows"]] == ["0", "1", "2", "3", "all"]
    pooled = summary["rows"][-1]
    assert pooled[1] == "200" and pooled[2] == f"{100 * rows[-1].blue_success_rate:.1f}%"
    assert pooled[6] == f"{100 * rows[-1].blue_ci_low:.1f}%" and pooled[10] == "17.2"
    outcomes = {r[0]: int(r[1]) for r in doc.tables["outcomes"]["rows"]}
    counts = rows[-1].outcome_counts()
    assert outcomes == {**counts, "all": 200} and sum(counts.values()) == 200
    assert len(doc.images) == 2 and all(_png_ok(src) for src in doc.images)  # rates, outcomes
    path = write_run_report(RunReport(info(), rows), tmp_path / "report.html")
    assert path.read_text(encoding="utf-8") == page


def test_reports_escape_hostile_names_and_load_nothing():
    run = run_report_html(RunReport(info(), summary_rows(), title=HOSTILE))
    tour = tournament_report_html(tournament(policies=["astar", HOSTILE, "stop"]))
    for page in (run, tour):
        assert "<script>alert" not in page and 'alert("x")' not in page
        assert ESCAPED in page
        assert not re.search(r"https?://", page)
        assert not re.search(r"<(link|iframe|object|embed)\b|\bsrc=\"(?!data:)|@import|url\(", page)
        assert "default-src 'none'" in page


def test_reports_with_a_dollar_sign_still_draw_their_figures():
    # matplotlib reads $...$ as mathtext: an odd `$` in a name must not break savefig
    page = tournament_report_html(tournament(policies=["a$b", "c$", "$$$"]))
    assert len(parse(page).images) == 1


def test_run_report_embeds_one_player_per_replay():
    arena = build_arena(load_map("icra2019"))
    picks = pick_replays(sample_matches(arena))
    page = run_report_html(RunReport(info(), summary_rows(), picks, arena))
    assert page.count('class="arena-player" id=') == len(picks) == 3
    assert page.count("window.ArenaPlayer = {") == 1  # the script once, for every player
    assert ESCAPED in page and HOSTILE not in page
    with pytest.raises(ValueError, match="needs the arena"):
        run_report_html(RunReport(info(), summary_rows(), picks))


def sample_matches(arena) -> list[ReplayMatch]:
    """Four short hand-made walks on icra2019 (spawn plus a few steps), outcomes as labelled."""
    start = np.array([[1, 1], [1, 3], [30, 18], [28, 18]])
    walk = [start + [[k, 0], [k, 0], [-k, 0], [-k, 0]] for k in range(4)]
    out = []
    for k, outcome in enumerate(("blue", "timeout", "red", "draw")):
        out.append(ReplayMatch(np.array(walk), outcome, "astar", HOSTILE, f"match {k}"))
    return out


def test_pick_replays_takes_the_first_failure_of_each_team_and_a_draw():
    arena = build_arena(load_map("icra2019"))
    matches = sample_matches(arena)
    picks = pick_replays(matches)
    assert [p.label for p in picks] == [
        "first match blue failed",
        "first match red failed",
        "first draw",
    ]
    assert [p.match.title for p in picks] == ["match 1", "match 0", "match 3"]
    assert pick_replays(matches[2:3]) == [ReplayPick("first match blue failed", matches[2])]
    # a timeout is a failure of both: one player under both headings
    both = pick_replays(matches[1:2])
    assert both == [ReplayPick("first match blue failed; match red failed", matches[1])]
    assert pick_replays(matches, limit=1) == picks[:1]


def test_summary_rows_parse_from_csv_text():
    row = {
        "round": "all",
        "matches": "500",
        "blue_success_rate": "0.512000",
        "red_success_rate": "0.300000",
        "draws": "12",
        "timeouts": "50",
        "blue_ci_low": "0.468",
        "blue_ci_high": "0.556",
        "red_ci_low": "0.26",
        "red_ci_high": "0.34",
        "mean_steps": "23.5",
        "blue_wins": "244",
        "red_wins": "138",
        "blue_successes": "256",
    }
    s = RoundSummary.from_row(row)
    assert s.pooled and s.matches == 500 and s.blue_success_rate == 0.512
    assert s.outcome_counts() == {"blue": 244, "red": 138, "draw": 12, "timeout": 50}
    s = RoundSummary.from_row({**row, "round": "3", "blue_wins": ""})
    assert s.round == 3 and not s.pooled and s.outcome_counts()["blue"] == 256 - 12


def test_run_info_reads_run_json():
    data = {
        "arena_version": "0.1.0",
        "command": ["arena", "run"],
        "base_seed": 5,
        "settings": {
            "blue": "astar",
            "red": "stop",
            "map": "icra2019",
            "rounds": 2,
            "matches": 10,
            "seed": 5,
            "max_steps": 200,
            "observability": "full",
        },
        "map": {"name": "icra2019", "source": "<shipped>", "sha256": "ab"},
        "status": "interrupted",
        "matches_done": 7,
    }
    got = RunInfo.from_run_json(data)
    assert (got.blue, got.red, got.rounds, got.matches, got.seed) == ("astar", "stop", 2, 10, 5)
    assert got.status == "interrupted" and got.max_steps == 200
    assert dict(got.rows())["map sha256"] == "ab" and dict(got.rows())["command"] == "arena run"


# -- tournaments ---------------------------------------------------------------------------------


def tournament(policies: list[str] | None = None, maps=("icra2019", "open")) -> TournamentReport:
    policies = policies or [f"policy{k}" for k in range(9)]
    n = len(policies)
    standings = [
        Standing(
            k + 1,
            p,
            200.0 - 50 * k,
            150.0 - 50 * k,
            250.0 - 50 * k,
            (1 - (k + 0.5) / n) * 40 * (n - 1),
            40 * (n - 1),
            0.5 - 0.03 * k,
        )
        for k, p in enumerate(policies)
    ]
    pairings = []
    for m in maps:
        for i in range(n):
            for j in range(i + 1, n):
                a = min(0.95, 0.5 + 0.05 * (j - i))
                pairings.append(
                    Pairing(m, policies[i], policies[j], 10, 20, a, 1 - a, 0.4, 0.2, 1, 2)
                )
    return TournamentReport(standings, pairings, settings=[("maps", ", ".join(maps))])


def test_tournament_report_has_standings_heat_map_and_pairings(tmp_path):
    report = tournament()
    page = tournament_report_html(report)
    doc = parse(page)
    standings = doc.tables["standings"]
    assert standings["header"][0] == list(STANDINGS_SHOWN)
    assert [r[1] for r in standings["rows"]] == [f"policy{k}" for k in range(9)]
    assert standings["rows"][0][2:4] == ["200.0", "150.0"] and standings["rows"][0][7] == "50.0%"
    pairings = doc.tables["pairings"]
    assert pairings["header"][0] == list(PAIRINGS_SHOWN)
    assert len(pairings["rows"]) == 2 * 36
    assert pairings["rows"][0][:7] == [
        "icra2019",
        "policy0",
        "policy1",
        "10",
        "20",
        "55.0%",
        "45.0%",
    ]
    cross = doc.tables["crosstable"]
    assert cross["header"][0] == ["policy", *[str(k) for k in range(1, 10)]]
    assert cross["rows"][0][:3] == ["1. policy0", "–", "55%"]
    assert cross["rows"][1][1] == "45%"
    assert len(doc.images) == 1 and _png_ok(doc.images[0])
    out = write_tournament_report(report, tmp_path / "tournament.html")
    assert out.read_text(encoding="utf-8") == page


def test_crosstable_from_pairings_weights_maps_by_matches():
    p = [
        Pairing("m1", "a", "b", 5, 10, 0.8, 0.2, 0, 0, 0, 0),
        Pairing("m2", "b", "a", 15, 30, 0.5, 0.5, 0, 0, 0, 0),
    ]
    table = Crosstable.from_pairings(p, ["a", "b", "c"])
    assert table.score[0][1] == pytest.approx((0.8 * 10 + 0.5 * 30) / 40)
    assert table.score[1][0] == pytest.approx((0.2 * 10 + 0.5 * 30) / 40)
    assert table.score[0][2] is None and table.score[0][0] is None
    with pytest.raises(ValueError, match="3 x 3"):
        Crosstable(["a", "b", "c"], [[None] * 3] * 2)


def test_standings_and_pairings_parse_from_csv_text():
    row = {
        "rank": "2",
        "policy": "astar:safe=0",
        "rating": "-12.5",
        "ci_low": "-40",
        "ci_high": "15",
        "score": "57.5",
        "matches": "120",
        "2v1_rate": "0.41",
    }
    s = Standing.from_row(row)
    assert s.rank == 2 and s.rate_2v1 == 0.41 and s.rating == -12.5
    # no complete pair yet: standings.csv leaves the rating and its interval empty
    s = Standing.from_row({**row, "rating": "", "ci_low": "", "ci_high": ""})
    assert (s.rating, s.ci_low, s.ci_high) == (None, None, None)
    page = tournament_report_html(TournamentReport([s], []))
    assert parse(page).tables["standings"]["rows"][0][2:5] == ["–", "–", "–"]
    # pairings.csv holds points (jobs/standings.py's writer): a's 6 of the 10 matches' points
    p = Pairing.from_row(
        {
            "map": "open",
            "a": "x",
            "b": "y",
            "pairs": "5",
            "matches": "10",
            "a_score": "6",
            "b_score": "4",
            "a_2v1_rate": "0.5",
            "b_2v1_rate": "0.3",
            "draws": "1",
            "timeouts": "2",
        }
    )
    assert (p.pairs, p.matches, p.a_score, p.b_score, p.timeouts) == (5, 10, 0.6, 0.4, 2)
    assert Pairing.from_row({**p.__dict__, "matches": "0", "a_score": "0"}).a_score == 0.0


# -- in a real browser ---------------------------------------------------------------------------


@pytest.mark.slow
def test_run_report_players_work_in_a_browser(tmp_path):
    from tests.test_replay import check_player_report, self_test

    arena = build_arena(load_map("icra2019"))
    picks = pick_replays(sample_matches(arena))
    page = write_run_report(RunReport(info(), summary_rows(), picks, arena), tmp_path / "r.html")
    # each player reports when its playback ends, so in any order: match them by id
    reports = {r["id"]: r for r in self_test(page, tmp_path)}
    assert sorted(reports) == [f"replay-{k + 1}" for k in range(len(picks))]
    for k, pick in enumerate(picks):
        check_player_report(arena, reports[f"replay-{k + 1}"], [pick.match])
