"""A tournament's files whatever stops it (docs/rules.md sections 9 and 10): a policy that ignores
its timeout or Ctrl-C, a stop signal during the final write; a map given twice, maps that share
a name, a spec that holds a control character, a worker that dies."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app

runner = CliRunner()
ARENA = [sys.executable, "-m", "arena_cli"]
MAPS = Path(__file__).resolve().parents[1] / "maps"


def invoke(*args: str):
    return runner.invoke(app, list(args))


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def error_lines(text: str) -> list[str]:
    assert "Traceback" not in text, text
    return [x for x in text.splitlines() if x.startswith("error")]


def info_of(out: Path) -> dict:
    return json.loads((out / "tournament.json").read_text())


def assert_consistent(out: Path) -> dict:
    """tournament.json has a final status and describes exactly the files beside it."""
    info = info_of(out)
    assert info["status"] in ("complete", "interrupted", "failed"), info["status"]
    done = info["matches_done"]
    assert len(rows(out / "matches.csv")) == done
    assert sum(int(r["matches"]) for r in rows(out / "pairings.csv")) == done
    assert sum(int(r["matches"]) for r in rows(out / "standings.csv")) == 2 * done
    assert (out / "crosstable.csv").is_file()
    assert (out / "crosstable.png").is_file() == ("crosstable.png" in info["files"])
    for name in info["files"]:
        assert (out / name).is_file(), name
    return info


def _stopped_by(cmd: list[str], out: Path, ready, sig: int) -> tuple[subprocess.Popen, str, float]:
    """Start `cmd`, wait until `ready(out)`, send `sig`; (the process, its stderr, seconds the
    stop took)."""
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ)
    )
    try:
        deadline = time.monotonic() + 120
        while not ready(out) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()[1]
        sent = time.monotonic()
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
        return proc, stderr, time.monotonic() - sent
    finally:
        proc.kill()


# 11. the final files are consistent, and a stop takes seconds


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_policy_that_ignores_its_timeout_ends_a_tournament_with_consistent_files(
    tmp_path, plugins, workers
):
    # 100,000 bootstrap resamples would take many seconds: a stop must not wait for them
    out = tmp_path / "o"
    cmd = [*ARENA, "tournament", "stop", "random", "spin", "--pairs", "20", "--bootstrap"]
    cmd += ["100000", "--policy-timeout", "0.5", "--workers", workers, "--quiet"]
    start = time.monotonic()
    done = subprocess.run(
        [*cmd, "--out", str(out)], capture_output=True, text=True, timeout=120, env=dict(os.environ)
    )
    assert time.monotonic() - start < 40
    assert done.returncode == 1, done.stderr
    (line,) = error_lines(done.stderr)
    assert "while playing stop vs spin on icra2019, pairs 0-19" in line
    assert f"40 finished matches kept in {out}" in line and "--resume" in line
    info = assert_consistent(out)
    assert info["status"] == "failed" and info["matches_done"] == 40
    assert "ignor" in info["failure"]


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(signal, "SIGALRM"), reason="no SIGALRM here")
def test_ctrl_c_ends_a_tournament_whose_policy_swallows_it_with_consistent_files(tmp_path, plugins):
    out = tmp_path / "o"
    cmd = [*ARENA, "tournament", "stop", "random", "spin", "--pairs", "20", "--bootstrap"]
    cmd += ["100000", "--policy-timeout", "600", "--workers", "1", "--quiet", "--out", str(out)]
    started = []

    def ready(out: Path) -> bool:  # inside the spinning policy, a second after the first chunk
        if not list(out.glob(".chunks/*.json")) and not started:
            return False
        started.append(time.monotonic())
        return time.monotonic() - started[0] > 1.5

    proc, stderr, took = _stopped_by(cmd, out, ready, signal.SIGINT)
    assert took < 15
    assert proc.returncode == 130, stderr
    (line,) = error_lines(stderr)
    assert "after Ctrl-C, ignoring it" in line and "40 finished matches kept" in line
    info = assert_consistent(out)
    assert info["status"] == "interrupted" and info["matches_done"] == 40


def _final_write_started(out: Path) -> bool:
    return (out / "matches.csv").is_file()


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signal timing")
def test_a_sigterm_during_the_final_write_leaves_consistent_files_that_resume(tmp_path):
    # every match is played in a second; the bootstrap of the final write takes many more
    out = tmp_path / "o"
    cmd = [*ARENA, "tournament", "stop", "random", "scripted:focus", "--pairs", "20"]
    cmd += ["--bootstrap", "100000", "--quiet", "--out", str(out)]
    proc, stderr, took = _stopped_by(cmd, out, _final_write_started, signal.SIGTERM)
    assert took < 10
    assert proc.returncode == 130, stderr
    (line,) = error_lines(stderr)
    assert "120 finished matches kept" in line
    info = assert_consistent(out)
    assert info["status"] == "interrupted" and info["matches_done"] == 120
    assert "crosstable.png" not in info["files"] and "intervals" in info
    result = invoke("tournament", "--resume", str(out), "--quiet")
    assert result.exit_code == 0, result.output
    info = assert_consistent(out)
    assert info["status"] == "complete" and "crosstable.png" in info["files"]
    assert all(r["ci_low"] for r in rows(out / "standings.csv")) and "intervals" not in info


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signal timing")
def test_a_sigterm_during_a_resumed_final_write_never_leaves_the_last_status(tmp_path, plugins):
    # the first attempt stops at 40 matches; its resume is stopped again in its final write:
    # tournament.json must not still say "interrupted at 40" beside 120 matches
    out = tmp_path / "o"
    base = ["--pairs", "20", "--bootstrap", "100000", "--quiet", "--out", str(out)]
    result = invoke("tournament", "interrupt:3", "random", "scripted:focus", *base)
    assert result.exit_code == 130 and info_of(out)["matches_done"] == 40
    (out / "matches.csv").unlink()  # to see when the resume's final write starts
    cmd = [*ARENA, "tournament", "--resume", str(out), "--quiet"]
    proc, stderr, took = _stopped_by(cmd, out, _final_write_started, signal.SIGTERM)
    assert took < 10 and proc.returncode == 130, stderr
    info = assert_consistent(out)
    assert info["status"] == "interrupted" and info["matches_done"] == 120


class _StopInFinalizer:
    """Runs arena's stop handler inside a finalizer, where Python prints and drops the
    KeyboardInterrupt it raises (as a signal handled in an import's module-lock callback)."""

    def __del__(self) -> None:
        from arena_cli.engine import guard

        guard._on_stop_signal(signal.SIGTERM, None)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_stop_whose_interrupt_a_finalizer_dropped_still_stops_the_final_write(
    tmp_path, monkeypatch
):
    # a signal handled while Python runs a finalizer (here an import's module-lock callback in
    # a fresh-clone CI run) has its KeyboardInterrupt printed and dropped: the final write went
    # on and the job said "complete" with exit 0, as if no stop had come
    from arena_cli.engine import guard
    from arena_cli.jobs.tournament import Tournament

    write = Tournament.write_outputs

    def spy(self, finished):
        _StopInFinalizer()  # collected at once: the handler runs inside its __del__
        return write(self, finished)

    monkeypatch.setattr(Tournament, "write_outputs", spy)
    out = tmp_path / "o"
    with guard.interrupt_handlers():
        result = invoke(
            "tournament", "stop", "random", "--pairs", "2", "--quiet", "--out", str(out)
        )
    assert result.exit_code == 130, result.output
    info = assert_consistent(out)
    assert info["status"] == "interrupted" and info["matches_done"] == 4


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_stop_whose_interrupt_a_finalizer_dropped_while_playing_stops_after_that_chunk(
    tmp_path, monkeypatch
):
    # the same dropped stop between two chunks: the job must not play the rest
    from arena_cli.engine import guard
    from arena_cli.jobs.rundir import RunDir

    save, saved = RunDir.save, []

    def spy(self, outcome, fingerprint):
        save(self, outcome, fingerprint)
        saved.append(outcome.chunk.size)
        if len(saved) == 1:
            _StopInFinalizer()

    monkeypatch.setattr(RunDir, "save", spy)
    out = tmp_path / "o"
    with guard.interrupt_handlers():
        result = invoke(
            "tournament",
            "stop",
            "random",
            "--pairs",
            "200",
            "--workers",
            "2",
            "--quiet",
            "--out",
            str(out),
        )
    assert result.exit_code == 130, result.output
    info = assert_consistent(out)
    assert info["status"] == "interrupted" and info["matches_done"] == saved[0] < 400
    assert len(saved) == 1


def test_the_info_file_says_running_while_the_outputs_are_rewritten(tmp_path, plugins, monkeypatch):
    from arena_cli.jobs.tournament import Tournament

    out = tmp_path / "o"
    base = ["--pairs", "20", "--bootstrap", "20", "--quiet", "--out", str(out)]
    assert invoke("tournament", "interrupt:3", "random", "stop", *base).exit_code == 130
    seen = []
    write = Tournament.write_outputs

    def spy(self, finished):
        seen.append(info_of(out)["status"])
        return write(self, finished)

    monkeypatch.setattr(Tournament, "write_outputs", spy)
    assert invoke("tournament", "--resume", str(out), "--quiet").exit_code == 0
    assert seen == ["running"] and info_of(out)["status"] == "complete"


# 18. one map under two spellings; two maps under one name


def test_the_same_map_under_two_spellings_is_refused(tmp_path):
    out = tmp_path / "o"
    path = str(MAPS / "icra2019.yaml")
    for command in (["tournament", "stop", "random"], ["duel", "stop", "random"]):
        result = invoke(*command, "--map", "icra2019", "--map", path, "--out", str(out))
        assert result.exit_code == 2, result.output
        (line,) = error_lines(result.output)
        assert "same map" in line and "icra2019" in line and "sha256" in line
        assert not out.exists()


def _twin(path: Path, blocked: str) -> Path:
    """A copy of icra2019 named `twin`, with the free cell at `blocked` (x,y) made a wall."""
    text = (MAPS / "icra2019.yaml").read_text()
    head, _, layout = text.partition("layout: |\n")
    lines = layout.splitlines()
    x, y = (int(v) for v in blocked.split(","))
    row = lines[y]
    col = len(row) - len(row.lstrip()) + x
    assert row[col] == ".", row
    lines[y] = row[:col] + "#" + row[col + 1 :]
    head = "\n".join("name: twin" if h.startswith("name:") else h for h in head.splitlines())
    path.write_text(head + "\nlayout: |\n" + "\n".join(lines) + "\n")
    return path


def test_two_maps_that_share_a_name_are_told_apart_in_the_files(tmp_path):
    one, two = _twin(tmp_path / "one.yaml", "1,1"), _twin(tmp_path / "two.yaml", "2,1")
    out = tmp_path / "o"
    result = invoke(
        "tournament", "stop", "random", "--map", str(one), "--map", str(two), "--pairs", "2",
        "--out", str(out), "--quiet",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    names = [r["map"] for r in rows(out / "pairings.csv")]
    assert len(set(names)) == 2 and all(n.startswith("twin@") for n in names)
    info = info_of(out)
    assert names == [f"twin@{m['sha256'][:8]}" for m in info["maps"]]
    assert {r["map"] for r in rows(out / "matches.csv")} == set(names)


def test_a_single_map_keeps_its_plain_name(tmp_path):
    out = tmp_path / "o"
    assert invoke("tournament", "stop", "random", "--pairs", "2", "--out", str(out)).exit_code == 0
    assert {r["map"] for r in rows(out / "pairings.csv")} == {"icra2019"}


# 21. specs with control characters; a worker death names its pairing


@pytest.mark.parametrize(
    "spec", ["astar:safe=2\n", "astar:safe=2\r", "astar:\x1bsafe=2", "astar:\u200bsafe=2"]
)
def test_a_spec_with_a_control_character_is_refused_before_anything_is_written(tmp_path, spec):
    out = tmp_path / "o"
    for args in (
        ["tournament", spec, "random", "--pairs", "2"],
        ["duel", spec, "random", "--pairs", "2"],
        ["run", "--blue", spec, "--red", "random", "--matches", "2"],
    ):
        result = invoke(*args, "--out", str(out))
        assert result.exit_code == 2, result.output
        (line,) = error_lines(result.output)
        assert "invisible or control character" in line
        assert not out.exists()


@pytest.mark.parametrize(
    "a,b",
    [("stop", "stop:"), ("astar:safe=3", "astar: safe=3 "), ("astar:safe=3", "astar:safe = 3")],
)
def test_one_policy_under_two_spellings_is_refused_as_given_twice(tmp_path, a, b):
    # only the exact text was compared: a duel of stop against stop: was played
    duel = invoke("duel", a, b, "--pairs", "2", "--out", str(tmp_path / "d"))
    assert duel.exit_code == 2 and "against itself" in error_lines(duel.output)[0]
    cup = invoke("tournament", a, b, "random", "--pairs", "2", "--out", str(tmp_path / "t"))
    assert cup.exit_code == 2 and f"(as {a!r})" in error_lines(cup.output)[0]
    assert not (tmp_path / "d").exists() and not (tmp_path / "t").exists()
    from arena_cli.jobs.settings import spec_key

    assert spec_key("dqn:a b.pt") != spec_key("dqn:ab.pt")  # a space inside a name counts


def test_report_reads_a_table_whose_cells_hold_line_breaks(tmp_path):
    from arena_cli.jobs.files import read_table

    path = tmp_path / "t.csv"
    path.write_bytes(b'a,b\n"x\ny",1\n"u\x1cv",2\n')
    assert read_table(path, ("a", "b")) == [{"a": "x\ny", "b": "1"}, {"a": "u\x1cv", "b": "2"}]


@pytest.mark.slow
def test_a_worker_that_dies_is_named_by_its_pairing(tmp_path, plugins):
    out = tmp_path / "o"
    cmd = [*ARENA, "tournament", "stop", "spin", "--pairs", "3", "--policy-timeout", "0.5"]
    cmd += ["--workers", "2", "--quiet", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert done.returncode == 1, done.stderr
    (line,) = error_lines(done.stderr)
    assert "a worker process ended while playing stop vs spin on icra2019, pairs 0-2" in line
    assert "round 0" not in line
