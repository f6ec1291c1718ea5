"""`arena replay` and `arena report` end to end, through the real CLI, on small real runs.

Expectations come from the run's own files (matches.csv, trace.jsonl, summary.csv,
standings.csv, ...), never from hard-coded outcomes, so a change to a policy's play changes
what is checked, not whether it passes. The browser tests start Debian's `chromium` (the
helpers of tests/test_replay.py) and skip, saying why, when it is not installed.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.output.replay_facts import ReplayMatch
from arena_cli.output.replay_gif import write_gif
from arena_cli.output.style import STYLE
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map

RUN = ("--blue", "scripted:focus", "--red", "astar", "--rounds", "2", "--matches", "10")


def arena_cli(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def ok(*args: str):
    result = arena_cli(*args)
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    return result


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def trace_lines(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "trace.jsonl").read_text().splitlines()]


def key(row: dict) -> tuple[int, int]:
    return int(row["round"]), int(row["match"])


def first_loss(matches: list[dict]) -> dict | None:
    return next((r for r in matches if r["blue_success"] == "0"), None)


def worst(matches: list[dict]) -> dict:
    """The blue failure with the most steps (the first on a tie); else the longest match."""
    pool = [r for r in matches if r["blue_success"] == "0"] or matches
    return max(pool, key=lambda r: (int(r["steps"]), -matches.index(r)))


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def arena():
    return build_arena(load_map("icra2019"))


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """The same run twice, with and without --trace, and a copy in which blue never fails."""
    base = tmp_path_factory.mktemp("runs")
    ok("run", *RUN, "--trace", "--out", base / "traced", "--quiet")
    ok("run", *RUN, "--out", base / "untraced", "--quiet")
    traced = base / "traced"
    matches = rows(traced / "matches.csv")
    assert first_loss(matches) is not None, "this matchup must give blue some failures"
    # blue never fails: the rows of blue's successes only, as an interrupted run could hold
    clean = base / "no-failures"
    shutil.copytree(traced, clean)
    keep = [k for k, r in enumerate(matches) if r["blue_success"] == "1"]
    assert keep, "this matchup must give blue some successes"
    header = (traced / "matches.csv").read_text().splitlines()[0]
    body = [(traced / "matches.csv").read_text().splitlines()[k + 1] for k in keep]
    (clean / "matches.csv").write_text("\n".join([header, *body]) + "\n")
    lines = (traced / "trace.jsonl").read_text().splitlines()
    (clean / "trace.jsonl").write_text("".join(lines[k] + "\n" for k in keep))
    return {"traced": traced, "untraced": base / "untraced", "no-failures": clean}


def status_colour_pixels(img: np.ndarray, box: tuple[int, int, int, int], team: str) -> int:
    x0, y0, x1, y1 = box
    v = int(STYLE[team].lstrip("#"), 16)
    rgb = np.array([(v >> 16) & 255, (v >> 8) & 255, v & 255])
    return int(np.all(np.abs(img[y0:y1, x0:x1].astype(int) - rgb) <= 2, axis=2).sum())


# -- arena replay: the GIF ------------------------------------------------------------------------


def test_replay_gif_has_a_frame_per_step_and_its_caption_shows_the_outcome(arena, runs, tmp_path):
    folder = runs["traced"]
    row = first_loss(rows(folder / "matches.csv"))
    r, m, steps = *key(row), int(row["steps"])
    result = ok("replay", folder, "--match", f"{r}:{m}")
    gif_path = folder / f"replay-{r}-{m}.gif"  # the default --out
    assert f"wrote {gif_path}" in result.stdout and "replayed from its seed" not in result.stdout
    gif = Image.open(gif_path)
    assert gif.n_frames == steps + 1
    # the same picture as the library draws from the trace line; its caption ends on the outcome
    line = trace_lines(folder)[rows(folder / "matches.csv").index(row)]
    match = ReplayMatch.from_trace(line, "scripted:focus", "astar", map_name="icra2019")
    info = write_gif(arena, match, tmp_path / "same.gif")
    assert (tmp_path / "same.gif").read_bytes() == gif_path.read_bytes()
    verdict = {"red": "red wins", "timeout": "timeout: no 2 vs 1", "blue": "blue wins"}
    assert info.captions[-1][2].startswith(f"step {steps} / {steps} · ")
    assert verdict[row["outcome"]] in info.captions[-1][2]
    assert all(verdict[row["outcome"]] not in c[2] for c in info.captions[:-1])
    assert info.captions[0][0] == f"icra2019 · round {r} · match {m} · seed {row['seed']}"
    if row["outcome"] == "red":  # the last status line is drawn in the winner's colour
        gif.seek(steps)
        last = np.asarray(gif.convert("RGB"))
        gif.seek(steps - 1)
        before = np.asarray(gif.convert("RGB"))
        assert status_colour_pixels(last, info.status_box, "red") > 30
        assert status_colour_pixels(before, info.status_box, "red") == 0


def test_replay_without_a_trace_replays_from_the_seed_and_gives_the_same_gif(runs, tmp_path):
    matches = rows(runs["traced"] / "matches.csv")
    assert matches == rows(runs["untraced"] / "matches.csv")  # the same seeds, the same play
    for row in (first_loss(matches), worst(matches)):
        r, m = key(row)
        one, two = tmp_path / f"a-{r}-{m}.gif", tmp_path / f"b-{r}-{m}.gif"
        traced = ok("replay", runs["traced"], "--match", f"{r}:{m}", "--out", one, "--overwrite")
        again = ok("replay", runs["untraced"], "--match", f"{r}:{m}", "--out", two, "--overwrite")
        assert "replayed from its seed" not in traced.stdout
        assert "replayed from its seed" in again.stdout and "no trace.jsonl" in again.stdout
        a, b = Image.open(one), Image.open(two)
        assert a.n_frames == b.n_frames == int(row["steps"]) + 1
        assert one.read_bytes() == two.read_bytes()


def test_match_worst_and_first_loss_pick_the_right_matches(runs, tmp_path):
    folder = runs["traced"]
    matches = rows(folder / "matches.csv")
    expect = {"first-loss": first_loss(matches), "worst": worst(matches)}
    assert expect["worst"]["blue_success"] == "0"
    for choice, row in expect.items():
        out = tmp_path / f"{choice}.gif"
        result = ok("replay", folder, "--match", choice, "--out", out)
        r, m = key(row)
        assert f"round {r} match {m} (seed {row['seed']})" in result.stdout, result.stdout
        assert Image.open(out).n_frames == int(row["steps"]) + 1
    longest = max(int(r["steps"]) for r in matches if r["blue_success"] == "0")
    assert int(expect["worst"]["steps"]) == longest
    # the default is first-loss when blue failed a match
    result = ok("replay", folder, "--out", tmp_path / "default.gif")
    r, m = key(expect["first-loss"])
    assert f"round {r} match {m} " in result.stdout and "first match blue failed" in result.stdout


def test_match_choices_when_blue_never_failed(runs, tmp_path):
    folder = runs["no-failures"]
    matches = rows(folder / "matches.csv")
    before = snapshot(folder)
    failed = arena_cli("replay", folder, "--match", "first-loss")
    assert failed.exit_code == 2
    assert failed.stderr.strip().startswith("error: --match first-loss: blue failed none")
    assert snapshot(folder) == before  # nothing written
    # the default falls back to the first match, worst to the longest match
    result = ok("replay", folder)
    r, m = key(matches[0])
    assert (folder / f"replay-{r}-{m}.gif").is_file() and "blue failed none" in result.stdout
    result = ok("replay", folder, "--match", "worst", "--out", tmp_path / "w.gif")
    r, m = key(worst(matches))
    assert f"round {r} match {m} " in result.stdout and "longest match" in result.stdout


def test_replay_that_does_not_end_as_recorded_fails_with_one_line(runs, tmp_path):
    """A match that replays otherwise than matches.csv says (a policy that is not deterministic,
    or a changed checkpoint) is refused, not drawn: here matches.csv's steps are edited."""
    folder = tmp_path / "edited"
    shutil.copytree(runs["untraced"], folder)
    text = (folder / "matches.csv").read_text().splitlines()
    k = next(k for k, line in enumerate(text) if line.split(",")[3] == "red")
    cells = text[k].split(",")
    cells[4] = str(int(cells[4]) + 1)
    text[k] = ",".join(cells)
    (folder / "matches.csv").write_text("\n".join(text) + "\n")
    before = snapshot(folder)
    result = arena_cli("replay", folder, "--match", f"{cells[0]}:{cells[1]}")
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "not deterministic" in lines[0]
    assert result.stdout == "" and snapshot(folder) == before


# -- arena replay: the HTML player, in a browser ------------------------------------------------


def player_data(page: str) -> list[dict]:
    found = re.findall(
        r'<script type="application/json" class="arena-player-data">(.*?)</script>', page, re.S
    )
    return [json.loads(text) for text in found]


@pytest.mark.slow
def test_html_replay_holds_the_trace_and_plays_every_frame_in_a_browser(arena, runs, tmp_path):
    from tests.test_replay import BROWSER_FLAGS, check_player_report, chromium, self_test

    exe = chromium()  # skips, saying why, without chromium
    folder = runs["traced"]
    matches = rows(folder / "matches.csv")
    row = worst(matches)
    r, m = key(row)
    page = tmp_path / "match.html"
    result = ok("replay", folder, "--match", f"{r}:{m}", "--out", page, "--fps", "12")
    assert f"wrote {page}" in result.stdout
    line = trace_lines(folder)[matches.index(row)]
    (data,) = player_data(page.read_text(encoding="utf-8"))
    assert data["fps"] == 12 and len(data["matches"]) == 1
    assert data["matches"][0]["positions"] == line["positions"]  # every position of the trace
    match = ReplayMatch.from_trace(line, "scripted:focus", "astar", map_name="icra2019")
    # the player, driven through its own buttons, drew every frame where the trace says
    (report,) = self_test(page, tmp_path)
    check_player_report(arena, report, [match])

    import subprocess

    shot = tmp_path / "shot.png"
    cmd = [
        exe,
        *BROWSER_FLAGS,
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--screenshot={shot}",
        "--window-size=900,800",
        f"{page.as_uri()}#frame=last",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    assert done.returncode == 0, done.stderr[-2000:]
    img = np.asarray(Image.open(shot).convert("RGB"))
    colours = {tuple(c) for c in img.reshape(-1, 3)[::7].tolist()}
    assert len(colours) > 20  # not blank: a grid, walls, robots, text

    def count(name: str) -> int:
        v = int(STYLE[name].lstrip("#"), 16)
        rgb = np.array([(v >> 16) & 255, (v >> 8) & 255, v & 255])
        return int(np.all(np.abs(img.astype(int) - rgb) <= 3, axis=2).sum())

    assert count("wall") > 2000  # icra2019's wall blocks, in the walls' grey
    assert count("floor") > 100_000
    assert count("blue") > 200 and count("red") > 200  # robots (and the caption's names)


# -- arena report -------------------------------------------------------------------------------


def test_report_of_a_run_holds_its_tables_and_players(runs):
    from tests.test_report import parse

    for name in ("traced", "untraced"):
        folder = runs[name]
        result = ok("report", folder)
        assert f"wrote {folder / 'report.html'}" in result.stdout
        page = (folder / "report.html").read_text(encoding="utf-8")
        doc = parse(page)
        summary = rows(folder / "summary.csv")
        got = doc.tables["summary"]["rows"]
        assert [g[0] for g in got] == [s["round"] for s in summary]
        for g, s in zip(got, summary, strict=True):
            assert g[1] == s["matches"]
            assert g[2] == f"{100 * float(s['blue_success_rate']):.1f}%"
            assert g[6:8] == [f"{100 * float(s[k]):.1f}%" for k in ("blue_ci_low", "blue_ci_high")]
        pooled = summary[-1]
        outcomes = {r[0]: r[1] for r in doc.tables["outcomes"]["rows"]}
        assert outcomes["blue"] == pooled["blue_wins"] and outcomes["red"] == pooled["red_wins"]
        assert outcomes["draw"] == pooled["draws"] and outcomes["timeout"] == pooled["timeouts"]
        assert dict(doc.tables["settings"]["rows"])["blue policy"] == "scripted:focus"
        assert len(doc.images) == 2  # the rates per round (2 rounds) and the outcomes
        # players: the first failure of each team (and the first draw), one per match
        matches = rows(folder / "matches.csv")
        firsts = [
            next((k for k, r in enumerate(matches) if test(r)), None)
            for test in (
                lambda r: r["blue_success"] == "0",
                lambda r: r["red_success"] == "0",
                lambda r: r["outcome"] == "draw",
            )
        ]
        wanted = list(dict.fromkeys(k for k in firsts if k is not None))
        players = player_data(page)
        assert len(players) == len(wanted) > 0
        traced = trace_lines(runs["traced"])  # the same seeds: the same positions, traced or not
        for data, k in zip(players, wanted, strict=True):
            assert data["matches"][0]["positions"] == traced[k]["positions"]
        replayed = "played again from their seeds" in page
        assert replayed == (name == "untraced")
        assert "first match blue failed" in page


def test_report_of_a_tournament_holds_standings_crosstable_and_pairings(tmp_path):
    from tests.test_report import parse

    folder = tmp_path / "t"
    ok("tournament", "stop", "random", "scripted:focus", "--pairs", "4", "--out", folder, "--quiet")
    ok("report", folder, "--out", tmp_path / "t.html")
    doc = parse((tmp_path / "t.html").read_text(encoding="utf-8"))
    standings = rows(folder / "standings.csv")
    got = doc.tables["standings"]["rows"]
    assert [g[1] for g in got] == [s["policy"] for s in standings]
    assert [g[5] for g in got] == [f"{float(s['score']):g}" for s in standings]  # points
    pairings = rows(folder / "pairings.csv")
    got = doc.tables["pairings"]["rows"]
    assert len(got) == len(pairings) == 3
    for g, p in zip(got, pairings, strict=True):
        # pairings.csv holds points; the page shows each side's share of the matches' points
        n = int(p["matches"])
        assert g[:5] == [p["map"], p["a"], p["b"], p["pairs"], p["matches"]]
        assert g[5:7] == [f"{100 * float(p[k]) / n:.1f}%" for k in ("a_score", "b_score")]
    # the crosstable on the page is the one tournament.py wrote (crosstable.csv, in %)
    cross = rows(folder / "crosstable.csv")
    table = doc.tables["crosstable"]["rows"]
    for k, c in enumerate(cross):
        assert table[k][0] == f"{k + 1}. {c['policy']}"
        shown = [cell.rstrip("%") for cell in table[k][1:]]
        want = [f"{float(c[p]):.0f}" if c[p] else "–" for p in list(c)[1:]]
        assert shown == want
    assert len(doc.images) == 1  # the heat map


# -- bad input: one line, exit 2, nothing written ------------------------------------------------


def _not_json(d: Path) -> list:
    (d / "run.json").write_text("{nope")
    return ["replay", d]


def _bad_settings(d: Path) -> list:
    (d / "run.json").write_text(json.dumps({"settings": {"blue": "astar"}}))
    return ["replay", d]


def _bad_row(d: Path) -> list:
    lines = (d / "matches.csv").read_text().splitlines()
    cells = lines[1].split(",")
    cells[5:7] = ["0", "1"] if cells[3] != "red" else ["1", "0"]  # successes against the outcome
    lines[1] = ",".join(cells)
    (d / "matches.csv").write_text("\n".join(lines) + "\n")
    return ["replay", d, "--match", "0:0"]


def _no_matches(d: Path) -> list:
    (d / "matches.csv").unlink()
    return ["report", d]


def _teleport(d: Path) -> list:
    """Blue 1 jumps from its spawn to a free cell far away: on the map, against the rules."""
    lines = (d / "trace.jsonl").read_text().splitlines()
    entry = json.loads(lines[0])
    x0, y0 = entry["positions"][0][0]
    arena = build_arena(load_map("icra2019"))
    far = next(c for c in arena.cells.tolist() if abs(c[0] - x0) + abs(c[1] - y0) > 5)
    entry["positions"][1][0] = far
    lines[0] = json.dumps(entry)
    (d / "trace.jsonl").write_text("\n".join(lines) + "\n")
    return ["replay", d, "--match", "0:0"]


def _swap_trace(d: Path) -> list:
    lines = (d / "trace.jsonl").read_text().splitlines()
    lines[0], lines[1] = lines[1], lines[0]
    (d / "trace.jsonl").write_text("\n".join(lines) + "\n")
    return ["replay", d, "--match", "0:0"]


BAD = {  # case: (the command line, made from the run folder; a word its error line holds)
    "no such folder": (lambda d: ["replay", d / "missing"], "no such folder"),
    "a file": (lambda d: ["replay", d / "run.json"], "not a folder"),
    "an empty folder": (lambda d: ["replay", d / "empty"], "not a run folder"),
    "a tournament folder": (lambda d: ["replay", d / "tour"], "is a tournament folder"),
    "malformed --match": (lambda d: ["replay", d, "--match", "first"], "ROUND:MATCH"),
    "half a --match": (lambda d: ["replay", d, "--match", "1:"], "ROUND:MATCH"),
    "negative --match": (lambda d: ["replay", d, "--match", "-1:0"], "ROUND:MATCH"),
    "no such match": (lambda d: ["replay", d, "--match", "9:0"], "no such match"),
    "--fps 0": (lambda d: ["replay", d, "--fps", "0"], "--fps"),
    "--fps 61": (lambda d: ["replay", d, "--fps", "61"], "--fps"),
    "--fps 55 for a GIF": (lambda d: ["replay", d, "--fps", "55"], "at most 50"),
    "--out .png": (lambda d: ["replay", d, "--out", d / "x.png"], ".gif or"),
    "--out a folder": (lambda d: ["replay", d, "--out", d / "empty.gif"], "is a folder"),
    "report of nothing": (lambda d: ["report", d / "empty"], "not a run or tournament"),
    "report --out .txt": (lambda d: ["report", d, "--out", d / "r.txt"], ".html"),
    "run.json not JSON": (_not_json, "not valid JSON"),
    "run.json settings": (_bad_settings, "missing setting 'red'"),
    "matches.csv row": (_bad_row, "successes do not fit"),
    "matches.csv missing": (_no_matches, "missing"),
    "trace that jumps": (_teleport, "jumps"),
    "trace of another match": (_swap_trace, "does not fit"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_error_line_with_exit_2_and_writes_nothing(runs, tmp_path, case):
    folder = tmp_path / "run"
    # without what other tests wrote there (replays, reports)
    shutil.copytree(runs["traced"], folder, ignore=shutil.ignore_patterns("*.gif", "*.html"))
    (folder / "empty").mkdir()
    (folder / "empty.gif").mkdir()
    (folder / "tour").mkdir()
    (folder / "tour" / "tournament.json").write_text("{}")
    make, needle = BAD[case]
    args = make(folder)
    before = snapshot(folder)
    result = arena_cli(*args)
    assert result.exit_code == 2, result.output
    lines = [x for x in result.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error"), result.stderr
    assert needle in lines[0], lines[0]
    assert "Traceback" not in result.output and result.stdout == ""
    assert snapshot(folder) == before  # nothing written, not even a temporary file
    written = [p for p in folder.rglob("*") if p.is_file() and p.suffix in (".gif", ".html")]
    assert written == []


def _edit_row(path, k: int, column: str, value: str) -> None:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[k].split(",")
    cells[header.index(column)] = value
    lines[k] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "edit",
    [
        lambda f: _edit_row(f / "pairings.csv", 1, "pairs", "99"),
        lambda f: _edit_row(f / "matches.csv", 3, "outcome", "blue"),
        lambda f: (f / "matches.csv").write_text(
            "\n".join((f / "matches.csv").read_text().splitlines()[:-2]) + "\n"
        ),
        lambda f: _edit_row(f / "standings.csv", 1, "score", "99"),
        lambda f: (f / "standings.csv").write_text(
            "\n".join((f / "standings.csv").read_text().splitlines()[:-1]) + "\n"
        ),
    ],
    ids=["pairs", "outcome", "truncated", "score", "a-policy-gone"],
)
def test_a_tournament_report_refuses_tables_that_matches_csv_does_not_add_up_to(tmp_path, edit):
    # an edited pairings.csv was drawn as it was, and matches.csv was never read
    folder = tmp_path / "t"
    ok("tournament", "stop", "random", "scripted:focus", "--pairs", "4", "--out", folder, "--quiet")
    edit(folder)
    result = arena_cli("report", folder, "--out", tmp_path / "t.html")
    assert result.exit_code == 2, result.output
    (line,) = [x for x in result.output.splitlines() if x.startswith("error:")]
    assert ".csv" in line and not (tmp_path / "t.html").exists()


def test_a_tournament_report_needs_no_map_file(tmp_path):
    # the check of its tables read every map again: a folder whose map moved was refused
    mine = tmp_path / "mine.yaml"
    mine.write_bytes((Path(load_map("open").source)).read_bytes())
    folder = tmp_path / "t"
    ok("tournament", "stop", "random", "--pairs", "2", "--map", mine, "--out", folder, "--quiet")
    mine.unlink()
    ok("report", folder, "--out", tmp_path / "t.html")


def test_a_tournament_matches_csv_over_the_limit_is_refused_unread(tmp_path, monkeypatch):
    # read back whole for the report's check (and a league import): its size is bounded
    from arena_cli.base import limits

    folder = tmp_path / "t"
    ok("tournament", "stop", "random", "--pairs", "2", "--out", folder, "--quiet")
    monkeypatch.setattr(limits, "MAX_MATCHES_CSV_BYTES", 100)
    result = arena_cli("report", folder, "--out", tmp_path / "t.html")
    assert result.exit_code == 2, result.output
    assert "matches.csv: over 100 bytes, not a file arena wrote" in result.output
