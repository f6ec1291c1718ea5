"""Tables never cut a value, in any terminal; every table also prints as CSV and JSON; long
jobs print plain progress lines where stderr is no terminal (a CI log)."""

from __future__ import annotations

import csv
import io
import json

import pytest
from typer.testing import CliRunner

from arena_cli.base import console
from arena_cli.cli.app import app
from arena_cli.cli.commands.progress import PlainLines
from arena_cli.cli.tables import Column, Table, emit

runner = CliRunner()
RUN = ("run", "--blue", "astar", "--red", "scripted:focus", "--rounds", "2", "--matches", "10")


@pytest.fixture
def terminal(monkeypatch):
    """stdout as a terminal of `width` columns."""

    def set_width(width: int) -> None:
        monkeypatch.setattr(console, "_width", lambda stream: width)

    return set_width


def test_a_table_wider_than_the_terminal_is_stacked_with_every_value_whole(terminal, capsys):
    terminal(40)
    rows = [{"policy": f"scripted:focus-{i}", "rating": f"+{i}61 to +{i}99"} for i in range(3)]
    columns = [
        Column("policy", lambda r: r["policy"], right=False),
        Column("rating interval (95% bootstrap)", lambda r: r["rating"]),
        Column("likelihood of superiority", lambda r: "100.0%"),
    ]
    emit(Table("a wide table", columns, rows))
    shown = capsys.readouterr().out
    assert "…" not in shown and "..." not in shown
    for row in rows:
        assert row["policy"] in shown and row["rating"] in shown


@pytest.mark.parametrize("width", [40, 80])
def test_the_run_table_never_cuts_a_number(tmp_path, terminal, width):
    terminal(width)
    result = runner.invoke(app, [*RUN, "--out", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    assert "…" not in result.stdout
    with open(tmp_path / "o" / "summary.csv", newline="") as handle:
        for row in csv.DictReader(handle):
            assert f"{100 * float(row['blue_success_rate']):.1f}" in result.stdout
            low, high = float(row["red_ci_low"]), float(row["red_ci_high"])
            assert f"{100 * low:.1f}-{100 * high:.1f}" in result.stdout


def test_tournament_standings_fit_an_80_column_terminal_whole(tmp_path, terminal):
    terminal(80)
    args = ["tournament", "astar", "scripted:focus", "random", "--pairs", "3"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "t")])
    assert result.exit_code == 0, result.output
    assert "…" not in result.stdout
    for policy in ("astar", "scripted:focus", "random"):
        assert policy in result.stdout


def test_run_prints_its_summary_as_json_and_csv(tmp_path):
    done = runner.invoke(app, [*RUN, "--out", str(tmp_path / "a"), "--json"])
    assert done.exit_code == 0, done.output
    rows = json.loads(done.stdout)
    with open(tmp_path / "a" / "summary.csv", newline="") as handle:
        written = list(csv.DictReader(handle))
    assert [str(r["round"]) for r in rows] == [r["round"] for r in written]
    for got, want in zip(rows, written, strict=True):
        assert got["blue_success_rate"] == pytest.approx(float(want["blue_success_rate"]))
        assert got["timeouts"] == int(want["timeouts"])
    done = runner.invoke(app, [*RUN, "--out", str(tmp_path / "b"), "--csv"])
    assert done.exit_code == 0, done.output
    assert list(csv.DictReader(io.StringIO(done.stdout)))[-1]["round"] == "all"


@pytest.mark.parametrize(
    "args",
    [("maps",), ("policies",), ("tournament", "stop", "random", "--pairs", "2")],
    ids=["maps", "policies", "tournament"],
)
def test_every_table_command_prints_json(tmp_path, args):
    extra = ("--out", str(tmp_path / "t")) if args[0] == "tournament" else ()
    done = runner.invoke(app, [*args, *extra, "--json"])
    assert done.exit_code == 0, done.output
    rows = json.loads(done.stdout)
    assert isinstance(rows, list) and rows and isinstance(rows[0], dict)


def test_plain_progress_lines_at_every_tenth_and_every_30_s():
    now = [0.0]
    lines = PlainLines("a vs b", "matches", clock=lambda: now[0])
    said: list[str] = []
    lines.line = lambda done, total, elapsed: said.append(f"{done}") or ""  # type: ignore
    import arena_cli.base.console as c

    real = c.tell
    c.tell = lambda text, style=None: None
    try:
        for done in range(0, 1001, 10):
            now[0] += 0.01
            lines.update(done, 1000)
        assert said == [str(d) for d in range(0, 1001, 100)]
        now[0] += 31
        lines.update(1000, 2000)  # no new tenth, but 30 s went by
        assert said[-1] == "1000" and len(said) == 12
    finally:
        c.tell = real


def test_a_run_whose_stderr_is_no_terminal_prints_progress_lines(tmp_path):
    done = runner.invoke(app, [*RUN, "--out", str(tmp_path / "o")])
    assert done.exit_code == 0, done.output
    lines = [x for x in done.stderr.splitlines() if x.startswith("astar vs scripted:focus:")]
    assert lines and "20/20 matches (100%)" in lines[-1], done.stderr


def test_wide_characters_count_as_the_columns_they_take(terminal, capsys):
    terminal(30)
    rows = [{"policy": "dqn:模型模型模型模型模型.pt", "n": "12"}]
    columns = [Column("policy", lambda r: r["policy"], right=False), Column("n", lambda r: r["n"])]
    emit(Table("wide", columns, rows))
    shown = capsys.readouterr().out
    assert "dqn:模型模型模型模型模型.pt" in shown and "…" not in shown


def test_a_duel_whose_stderr_is_no_terminal_prints_progress_lines(tmp_path):
    args = ["duel", "astar", "random", "--pairs", "20", "--out", str(tmp_path / "d")]
    done = runner.invoke(app, args)
    assert done.exit_code == 0, done.output
    lines = [x for x in done.stderr.splitlines() if x.startswith("duel: ")]
    assert any("40/40 matches (100%)" in x for x in lines), done.stderr
