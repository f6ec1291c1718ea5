"""No command writes over a file it did not write for this job, and every output path is
checked before any work starts (docs/rules.md section 9: bad input, exit 2)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import yaml

from tests.helpers import invoke, one_error_line

TINY_RUN = ("--blue", "stop", "--red", "stop", "--rounds", "1", "--matches", "2", "--quiet")


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _run(tmp_path: Path) -> Path:
    out = tmp_path / "run"
    assert invoke("run", *TINY_RUN, "--out", str(out)).exit_code == 0
    return out


def _refused(result, needle: str) -> None:
    assert result.exit_code == 2, result.output
    assert needle in one_error_line(result)


def test_plot_paths_never_replaces_a_run_folders_own_csv(tmp_path):
    run = _run(tmp_path)
    before = _files(run)
    result = invoke("plot-paths", "--blue", "stop", "--out", str(run / "matches.png"))
    _refused(result, "would replace a file of the job folder")
    assert _files(run) == before


def test_plot_paths_never_writes_over_its_own_figure_with_its_csv(tmp_path):
    result = invoke("plot-paths", "--blue", "stop", "--out", str(tmp_path / "x.PNG"))
    assert result.exit_code == 0, result.output  # x.PNG and x.csv: two files
    again = invoke("plot-paths", "--blue", "stop", "--out", str(tmp_path / "x.PNG"))
    _refused(again, "already exists")
    assert (
        invoke(
            "plot-paths", "--blue", "stop", "--out", str(tmp_path / "x.PNG"), "--overwrite"
        ).exit_code
        == 0
    )


def _baseline(tmp_path: Path) -> Path:
    path = tmp_path / "base.yaml"
    matchup = {"name": "stop-stop", "blue": "stop", "red": "stop", "rounds": 1, "matches": 4}
    path.write_text(yaml.safe_dump({"matchups": [matchup]}))
    assert invoke("check", str(path), "--update").exit_code == 0
    return path


@pytest.mark.parametrize("target", ["base.yaml", "base.stop-stop.csv"])
def test_check_never_writes_its_report_over_the_baseline_or_its_references(tmp_path, target):
    path = _baseline(tmp_path)
    before = _files(tmp_path)
    result = invoke("check", str(path), "--report", str(tmp_path / target), "--overwrite")
    _refused(result, "is an input of this command")
    assert _files(tmp_path) == before


def test_check_refuses_a_report_path_that_is_a_folder_before_it_plays(tmp_path):
    path = _baseline(tmp_path)
    started = time.monotonic()
    _refused(invoke("check", str(path), "--report", str(tmp_path)), "is a folder")
    assert time.monotonic() - started < 5


def test_train_refuses_one_file_for_checkpoint_and_log(tmp_path):
    x = tmp_path / "x.pt"
    result = invoke("train", "--steps", "200", "--out", str(x), "--log", str(x), "--quiet")
    _refused(result, "is also --out")
    assert not x.exists()


@pytest.mark.parametrize("existing", ["out", "log"])
def test_train_never_replaces_an_existing_checkpoint_or_log(tmp_path, existing):
    out, log = tmp_path / "m.pt", tmp_path / "m.csv"
    precious = out if existing == "out" else log
    precious.write_bytes(b"mine")
    result = invoke("train", "--steps", "200", "--out", str(out), "--quiet")
    _refused(result, "already exists")
    assert precious.read_bytes() == b"mine"


def test_train_refuses_a_folder_as_checkpoint_before_training(tmp_path):
    folder = tmp_path / "models.pt"
    folder.mkdir()
    _refused(invoke("train", "--steps", "200", "--out", str(folder), "--quiet"), "is a folder")


def test_bench_refuses_an_output_under_a_file_before_measuring(tmp_path):
    afile = tmp_path / "FILE"
    afile.write_text("x")
    started = time.monotonic()
    result = invoke("bench", "--quick", "--out", str(afile / "x.json"))
    _refused(result, "is a file, not a folder")
    assert time.monotonic() - started < 5


def test_an_output_that_is_not_a_regular_file_is_refused(tmp_path):
    import os

    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    _refused(
        invoke("plot-paths", "--blue", "stop", "--out", str(fifo), "--overwrite"),
        "not a regular file",
    )


def test_replay_and_report_keep_an_existing_file_unless_told(tmp_path):
    run = _run(tmp_path)
    page = tmp_path / "page.html"
    page.write_text("mine")
    _refused(invoke("report", str(run), "--out", str(page)), "already exists")
    assert page.read_text() == "mine"
    assert invoke("report", str(run), "--out", str(page), "--overwrite").exit_code == 0
    gif = tmp_path / "m.gif"
    gif.write_text("mine")
    _refused(invoke("replay", str(run), "--out", str(gif)), "already exists")
    assert gif.read_text() == "mine"


def test_a_full_disk_at_the_end_leaves_run_json_failed_and_the_chunks_to_resume(
    tmp_path, monkeypatch
):
    import errno
    import json

    from arena_cli.base import atomic

    real = atomic.open_binary

    def full(path):
        if Path(path).name == "matches.csv":
            raise OSError(errno.ENOSPC, "cannot write (No space left on device)", str(path))
        return real(path)

    monkeypatch.setattr(atomic, "open_binary", full)
    out = tmp_path / "o"
    result = invoke("run", *TINY_RUN, "--out", str(out))
    assert result.exit_code == 1
    assert "No space left on device" in one_error_line(result)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "matches.csv" in info["failure"]
    monkeypatch.setattr(atomic, "open_binary", real)  # room again
    assert invoke("run", "--resume", str(out), "--quiet").exit_code == 0
    assert json.loads((out / "run.json").read_text())["status"] == "complete"


def test_a_dotdot_after_a_missing_folder_reaches_the_same_checks(tmp_path, monkeypatch):
    run = _run(tmp_path)
    before = _files(run)
    monkeypatch.chdir(tmp_path)
    path = _baseline(tmp_path)
    target = f"{run.name}/nope/../run.json"
    _refused(invoke("check", str(path), "--report", target), "would replace a file of the job")
    log = tmp_path / "in.csv"
    log.write_text("steps\n1\n")
    _refused(invoke("plot-training", str(log), "--out", "nope/../in.csv"), "is an input")
    assert _files(run) == before and log.read_text() == "steps\n1\n"


def test_the_files_a_baseline_plays_with_are_inputs_of_check(tmp_path):
    shutil = pytest.importorskip("shutil")
    from arena_cli.world.mapfile import resolve_map

    mine = tmp_path / "mymap.yaml"
    shutil.copy(resolve_map("open"), mine)
    path = tmp_path / "base.yaml"
    matchup = {"name": "m", "blue": "stop", "red": "stop", "map": str(mine), "matches": 4}
    path.write_text(yaml.safe_dump({"matchups": [{**matchup, "rounds": 1}]}))
    assert invoke("check", str(path), "--update").exit_code == 0
    before = mine.read_bytes()
    result = invoke("check", str(path), "--report", str(mine), "--overwrite")
    _refused(result, "is an input")
    assert mine.read_bytes() == before


def test_a_shipped_map_named_by_its_name_is_an_input(tmp_path):
    from arena_cli.world.mapfile import resolve_map

    shipped = resolve_map("icra2019")
    result = invoke("sense", "--map", "icra2019", "--out", str(shipped), "--overwrite")
    assert result.exit_code == 2 and "is an input" in one_error_line(result)


def test_a_report_made_again_replaces_its_own_default_page(tmp_path):
    run = _run(tmp_path)
    assert invoke("report", str(run)).exit_code == 0
    assert invoke("report", str(run)).exit_code == 0  # its own page, not another file


def test_a_lock_that_is_a_fifo_is_one_line(tmp_path):
    import os

    run = _run(tmp_path)
    import json as jsonlib

    info = jsonlib.loads((run / "run.json").read_text())
    info["status"] = "interrupted"
    (run / "run.json").write_text(jsonlib.dumps(info))
    (run / ".lock").unlink(missing_ok=True)
    os.mkfifo(run / ".lock")
    result = invoke("run", "--resume", str(run), "--quiet")
    assert result.exit_code == 2 and "not a regular file" in one_error_line(result)


TRAIN = ("--steps", "640", "--envs", "8", "--learning-starts", "64", "--eval-matches", "4")
TRAIN_MORE = ("--log-every", "128", "--quiet")


def _trained(tmp_path: Path) -> Path:
    out = tmp_path / "a.pt"
    result = invoke("train", *TRAIN, *TRAIN_MORE, "--out", str(out))
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.slow
def test_a_resumed_training_keeps_its_log_and_never_takes_another_file(tmp_path):
    a = _trained(tmp_path)
    log = a.with_suffix(".csv")
    rows = log.read_text().splitlines()
    notes = tmp_path / "notes.txt"
    notes.write_text("precious")
    more = ("--steps", "896", "--envs", "8", "--learning-starts", "64", "--eval-matches", "4")
    for extra, needle in (
        (("--out", str(tmp_path / "d.pt"), "--log", str(notes)), "already exists"),
        (("--out", str(tmp_path / "e.pt"), "--log", str(a)), "is an input"),
    ):
        result = invoke("train", "--resume", str(a), *more, *TRAIN_MORE, *extra)
        _refused(result, needle)
    assert notes.read_text() == "precious"
    result = invoke("train", "--resume", str(a), *more, *TRAIN_MORE, "--out", str(a))
    assert result.exit_code == 0, result.output
    after = log.read_text().splitlines()
    assert after[: len(rows)] == rows and len(after) > len(rows)


def test_a_full_disk_names_the_file_it_could_not_write(tmp_path, monkeypatch):
    import errno

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    out = tmp_path / "o"
    result = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        "stop",
        "--rounds",
        "1",
        "--matches",
        "2",
        "--out",
        str(out),
    )
    assert result.exit_code == 1
    line = one_error_line(result)
    assert str(out / "run.json") in line and "No space left on device" in line
    assert not [p for p in tmp_path.rglob("*.tmp")]
