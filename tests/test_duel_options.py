"""`arena duel` refuses options that would be ignored, and a spec against itself (exit 2, one
line, before anything is written)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app
from tests.helpers import invoke, one_error_line

runner = CliRunner()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--sprt", "0,20", "--pairs", "50"], "--pairs"),
        (["--alpha", "0.1"], "--alpha"),
        (["--beta", "0.1"], "--beta"),
        (["--max-pairs", "300"], "--max-pairs"),
        (["--alpha", "0.1", "--max-pairs", "300"], "--alpha, --max-pairs"),
    ],
)
def test_duel_refuses_an_option_it_would_ignore(tmp_path, args, needle):
    out = tmp_path / "d"
    result = runner.invoke(app, ["duel", "stop", "random", *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(lines) == 1 and needle in lines[0] and "--sprt" in lines[0], result.output
    assert not out.exists()


def test_duel_refuses_a_spec_against_itself(tmp_path):
    out = tmp_path / "d"
    result = runner.invoke(app, ["duel", "astar", "astar", "--sprt", "0,20", "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(lines) == 1 and "against itself" in lines[0], result.output
    assert not out.exists()


def test_duel_options_that_belong_together_are_accepted(tmp_path):
    args = ["duel", "scripted:focus", "random", "--sprt", "0,20", "--alpha", "0.1"]
    result = runner.invoke(app, [*args, "--max-pairs", "100", "--out", str(tmp_path / "d")])
    assert result.exit_code in (0, 1, 3), result.output
    result = runner.invoke(
        app, ["duel", "scripted:focus", "random", "--pairs", "5", "--out", str(tmp_path / "e")]
    )
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--sprt", "-5000,5000"], "within +-1000"),
        (["--alpha", "0.7", "--pairs", "10"], "--alpha must be a number between 0 and 0.5"),
    ],
)
def test_duel_refuses_bounds_it_cannot_compute(tmp_path, args, needle):
    out = tmp_path / "d"
    result = invoke("duel", "stop", "random", *args, "--out", str(out))
    assert result.exit_code == 2 and needle in one_error_line(result)
    assert not out.exists()
