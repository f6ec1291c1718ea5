"""Warnings: a name that is both a built-in and a file in the working folder plays the built-in
and says so, a checkpoint played on a map it was not trained on warns, and a warning shown with
its source line is printed, not a crash."""

from __future__ import annotations

import json
from pathlib import Path

from tests.helpers import invoke, one_error_line


def test_rules1_a_file_named_like_a_builtin_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("astar").write_text("not a policy")
    Path("icra2019").write_text("not a map")
    result = invoke(
        "run",
        "--blue",
        "astar",
        "--red",
        "stop",
        "--map",
        "icra2019",
        "--rounds",
        "1",
        "--matches",
        "2",
        "--out",
        "o",
        "--quiet",
    )
    assert result.exit_code == 0, result.output
    assert "using the registered policy astar; write ./astar" in result.output
    assert "using the shipped map icra2019; write ./icra2019" in result.output
    info = json.loads(Path("o/run.json").read_text())
    assert info["map"]["shipped"] == "icra2019"
    result = invoke("run", "--blue", "stop", "--red", "stop", "--map", "./icra2019", "--out", "p")
    assert result.exit_code == 2 and "./icra2019" in one_error_line(result)


def test_a_checkpoint_played_on_another_map_warns(tmp_path):
    result = invoke(
        "run",
        "--blue",
        "dqn:model1.pt",
        "--red",
        "stop",
        "--map",
        "open",
        "--rounds",
        "1",
        "--matches",
        "2",
        "--out",
        str(tmp_path / "o"),
        "--quiet",
    )
    assert result.exit_code == 0
    assert "warning: policy dqn:model1.pt was trained on map icra2019, not on open" in result.output


def test_a_warning_shown_with_its_source_line_is_printed_not_a_crash(capsys):
    from arena_cli.base.errors import ArenaWarning
    from arena_cli.cli.commands.common import _show_warning

    _show_warning(ArenaWarning("careful"), ArenaWarning, "f.py", 3, None, "x = 1")
    _show_warning(UserWarning("a library's"), UserWarning, "f.py", 3, None, "x = 1")
    err = capsys.readouterr().err
    assert "careful" in err and "f.py:3: UserWarning: a library's" in err and "x = 1" in err
