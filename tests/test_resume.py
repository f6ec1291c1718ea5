"""`arena run --resume` does not trust what it reads back (docs/rules.md sections 7 and 9): a chunk
file under another round's name is played again, an inconsistent or damaged run.json is refused
and nothing is lost, and a run resumes from another working folder."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests.helpers import THREE_ROUNDS, _interrupted, invoke, one_error_line, status


def _full(tmp_path: Path) -> Path:
    out = tmp_path / "full"
    assert (
        invoke("run", "--blue", "stop", *THREE_ROUNDS, "--out", str(out), "--quiet").exit_code == 0
    )
    return out


def test_rules7_a_chunk_file_under_another_rounds_name_is_played_again(tmp_path, plugins):
    full, cut = _full(tmp_path), _interrupted(tmp_path)
    chunks = sorted((cut / ".chunks").glob("*.json"))
    assert len(chunks) == 3
    # round 0's first chunk, copied over the name round 2's first chunk will have
    shutil.copy(
        chunks[0], cut / ".chunks" / chunks[0].name.replace("round-0000000", "round-0000002")
    )
    result = invoke("run", "--resume", str(cut), "--quiet")
    assert result.exit_code == 0, result.output
    assert (cut / "matches.csv").read_bytes() == (full / "matches.csv").read_bytes()


def _edit_run_json(out: Path, change) -> None:
    info = json.loads((out / "run.json").read_text())
    change(info)
    (out / "run.json").write_text(json.dumps(info))


@pytest.mark.parametrize(
    "change,needle",
    [
        (lambda i: i["settings"].update(rounds=-1), "--rounds must be from 1"),
        (lambda i: i["settings"].update(rounds="five"), "--rounds must be an integer"),
        (lambda i: i["settings"].update(seed=6), "edited since the run started"),
        (lambda i: i["settings"].update(blue="stop"), "edited since the run started"),
        (lambda i: i["settings"].update(colour="red"), "unknown setting 'colour'"),
        (lambda i: i.update(settings=[1, 2]), "settings must be a mapping"),
        (lambda i: i.update(policies=None), "no record of the blue policy"),
    ],
)
def test_rules7_resume_refuses_an_inconsistent_run_json_and_loses_nothing(
    tmp_path, plugins, change, needle
):
    cut = _interrupted(tmp_path)
    before = {p.name: p.read_bytes() for p in (cut / ".chunks").iterdir()}
    matches = (cut / "matches.csv").read_bytes()
    _edit_run_json(cut, change)
    result = invoke("run", "--resume", str(cut))
    assert result.exit_code == 2 and needle in one_error_line(result)
    assert {p.name: p.read_bytes() for p in (cut / ".chunks").iterdir()} == before
    assert (cut / "matches.csv").read_bytes() == matches


def _chunks_linked(cut: Path) -> None:
    shutil.rmtree(cut / ".chunks")
    (cut / ".chunks").symlink_to(cut.parent)


def _matches_a_folder(cut: Path) -> None:
    (cut / "matches.csv").unlink()
    (cut / "matches.csv").mkdir()


def _chunk_a_folder(cut: Path) -> None:
    first = sorted((cut / ".chunks").glob("*.json"))[0]
    first.unlink()
    first.mkdir()


def _chunks_a_file(cut: Path) -> None:
    shutil.rmtree(cut / ".chunks")
    (cut / ".chunks").write_text("not a folder")


@pytest.mark.parametrize(
    "damage", [_chunks_linked, _matches_a_folder, _chunk_a_folder, _chunks_a_file]
)
def test_a_refused_resume_leaves_run_json_as_the_last_attempt_left_it(tmp_path, plugins, damage):
    # run.json said "running" and had lost its failure after a refusal; a folder where a
    # file goes failed with exit 1 only after the matches were played
    cut = _interrupted(tmp_path)
    damage(cut)
    info = (cut / "run.json").read_bytes()
    result = invoke("run", "--resume", str(cut))
    assert result.exit_code == 2, result.output
    assert "(remove" in one_error_line(result)
    assert (cut / "run.json").read_bytes() == info


def test_resume_refuses_a_run_json_that_is_not_json(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "run.json").write_bytes(b"\x00\xff" * 10)
    result = invoke("run", "--resume", str(out))
    assert result.exit_code == 2 and "not valid JSON" in one_error_line(result)


def test_resume_works_from_another_working_directory(tmp_path, plugins, monkeypatch):
    from arena_cli.world.mapfile import resolve_map

    home = tmp_path / "home"
    home.mkdir()
    shutil.copy(resolve_map("open"), home / "mine.yaml")
    monkeypatch.chdir(home)
    result = invoke(
        "run",
        "--blue",
        "interrupt:2",
        "--red",
        "random",
        "--map",
        "mine.yaml",
        "--rounds",
        "2",
        "--matches",
        "150",
        "--out",
        "runs/cut",
        "--quiet",
    )
    assert result.exit_code == 130
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    result = invoke("run", "--resume", str(home / "runs" / "cut"), "--quiet")
    assert result.exit_code == 0, result.output
    assert status(home / "runs" / "cut") == "complete"
