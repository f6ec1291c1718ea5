"""A run folder is untrusted and shared: what arena reads back from it, and what it writes
and deletes there, is checked (docs/rules.md "Failures")."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import (
    THREE_ROUNDS,
    _interrupted,
    invoke,
    one_error_line,
    small_run,
    status,
)

fcntl = pytest.importorskip("fcntl")


def _chunk_bytes(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in (out / ".chunks").iterdir()}


def test_a_folder_another_arena_is_playing_is_refused_and_left_alone(tmp_path, plugins):
    cut = _interrupted(tmp_path)
    before = _chunk_bytes(cut)
    with open(cut / ".lock", "a+") as handle:  # the other arena
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        result = invoke("run", "--resume", str(cut), "--quiet")
    assert result.exit_code == 2
    assert "being played by another arena" in one_error_line(result)
    assert _chunk_bytes(cut) == before and status(cut) == "interrupted"
    assert invoke("run", "--resume", str(cut), "--quiet").exit_code == 0  # lock released


def test_a_run_whose_chunks_vanish_while_it_plays_is_not_called_complete(
    tmp_path, plugins, monkeypatch
):
    out = tmp_path / "o"
    monkeypatch.setenv("ARENA_TEST_ERASE", str(out))
    result = small_run(out, "eraser:2", "stop")
    assert result.exit_code == 1
    assert "only 10 of the 20 planned matches were found" in one_error_line(result)
    assert status(out) == "failed"


def test_a_chunks_folder_that_is_a_link_is_refused_and_its_target_untouched(tmp_path, plugins):
    cut = _interrupted(tmp_path)
    elsewhere = tmp_path / "precious"
    (cut / ".chunks").rename(elsewhere)
    (elsewhere / "mine.json").write_text("{}")
    (cut / ".chunks").symlink_to(elsewhere)
    before = {p.name: p.read_bytes() for p in elsewhere.iterdir()}
    result = invoke("run", "--resume", str(cut), "--quiet")
    assert result.exit_code == 2 and "is a link" in one_error_line(result)
    assert {p.name: p.read_bytes() for p in elsewhere.iterdir()} == before


def test_finishing_deletes_only_the_planned_chunk_files(tmp_path, plugins):
    cut = _interrupted(tmp_path)
    (cut / ".chunks" / "notes.json").write_text('{"mine": true}')
    assert invoke("run", "--resume", str(cut), "--quiet").exit_code == 0
    assert status(cut) == "complete"
    assert [p.name for p in (cut / ".chunks").iterdir()] == ["notes.json"]


def _refingerprint(info: dict) -> None:
    from arena_cli.jobs.settings import RunSettings

    info["settings_sha256"] = RunSettings.from_json(info["settings"], "x").fingerprint()


@pytest.mark.parametrize(
    "change,needle",
    [
        (lambda i: i.update(arena_version="0.0.1"), "started with arena 0.0.1"),
        (
            lambda i: (i["settings"].update(max_steps=None), _refingerprint(i)),
            "max_steps is not recorded",
        ),
    ],
)
def test_resume_refuses_another_arena_version_and_a_missing_step_limit(
    tmp_path, plugins, change, needle
):
    cut = _interrupted(tmp_path)
    before = _chunk_bytes(cut)
    info = json.loads((cut / "run.json").read_text())
    change(info)
    (cut / "run.json").write_text(json.dumps(info))
    result = invoke("run", "--resume", str(cut))
    assert result.exit_code == 2 and needle in one_error_line(result)
    assert _chunk_bytes(cut) == before


def test_resume_records_the_execution_it_was_given(tmp_path, plugins):
    cut = _interrupted(tmp_path)
    result = invoke("run", "--resume", str(cut), "--workers", "2", "--quiet")
    assert result.exit_code == 0, result.output
    assert json.loads((cut / "run.json").read_text())["execution"]["workers"] == 2


def _traced(out: Path, blue: str):
    return invoke(
        "run",
        "--blue",
        blue,
        "--red",
        "random",
        "--rounds",
        "3",
        "--matches",
        "150",
        "--seed",
        "5",
        "--trace",
        "--out",
        str(out),
        "--quiet",
    )


@pytest.mark.slow
def test_traced_positions_on_a_wall_are_played_again(tmp_path, plugins):
    from arena_cli.world.mapfile import load_map, resolve_map

    full = tmp_path / "full"
    assert _traced(full, "stop").exit_code == 0
    cut = tmp_path / "cut"
    assert _traced(cut, "interrupt:4").exit_code == 130
    wall_y, wall_x = (int(v[0]) for v in load_map(resolve_map("icra2019")).walls.nonzero())
    first = sorted((cut / ".chunks").glob("*.json"))[0]
    data = json.loads(first.read_text())
    data["records"][0]["positions"][0][0] = [wall_x, wall_y]  # a robot inside a wall
    first.write_text(json.dumps(data))
    assert invoke("run", "--resume", str(cut), "--quiet").exit_code == 0
    assert (cut / "trace.jsonl").read_bytes() == (full / "trace.jsonl").read_bytes()


def test_a_lock_that_is_a_link_is_refused_and_its_target_untouched(tmp_path, plugins):
    cut = _interrupted(tmp_path)
    (cut / ".lock").unlink(missing_ok=True)
    outside = tmp_path / "outside.txt"
    (cut / ".lock").symlink_to(outside)  # a dangling link: following it would create the file
    result = invoke("run", "--resume", str(cut), "--quiet")
    assert result.exit_code == 2 and ".lock is a link" in one_error_line(result)
    assert not outside.exists() and status(cut) == "interrupted"


def test_chunks_played_on_another_map_at_the_same_path_are_played_again(
    tmp_path, plugins, monkeypatch
):
    from arena_cli.world.mapfile import resolve_map

    monkeypatch.chdir(tmp_path)
    shipped = resolve_map("icra2019").read_text()
    arena_file = tmp_path / "arena.yaml"
    arena_file.write_text(resolve_map("open").read_text().replace("name: open", "name: icra2019"))
    args = ("--map", "arena.yaml", *THREE_ROUNDS, "--quiet")
    assert invoke("run", "--blue", "interrupt:4", *args, "--out", "other").exit_code == 130
    arena_file.write_text(shipped)  # the same path, now another layout
    import arena_test_plugins

    arena_test_plugins._BATCHES[0] = 0  # it counts batches per process: count this run's
    assert invoke("run", "--blue", "interrupt:4", *args, "--out", "cut").exit_code == 130
    assert invoke("run", "--blue", "stop", *args, "--out", "full").exit_code == 0
    for chunk in (tmp_path / "other" / ".chunks").glob("*.json"):
        (tmp_path / "cut" / ".chunks" / chunk.name).write_bytes(chunk.read_bytes())
    assert invoke("run", "--resume", "cut", "--quiet").exit_code == 0
    assert (tmp_path / "cut" / "matches.csv").read_bytes() == (
        tmp_path / "full" / "matches.csv"
    ).read_bytes()
