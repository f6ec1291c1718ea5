"""A stop signal (SIGINT, SIGTERM, SIGHUP) ends a run or a training within seconds, whatever its
workers or its policy do, keeping what is finished to resume; workers die with their parent
(docs/rules.md "Failures"). Real signals to real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import ARENA, status

pytestmark = pytest.mark.slow


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        found += [int(c) for c in (task / "children").read_text().split()]
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(") ")[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def _busy_run(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, list[int]]:
    """`arena run` with two workers stuck in a policy that hangs; its worker pids."""
    cmd = [
        *ARENA,
        "run",
        "--blue",
        "hang",
        "--red",
        "stop",
        "--rounds",
        "4",
        "--matches",
        "10",
        "--workers",
        "2",
        "--quiet",
        "--out",
        str(tmp_path / "o"),
        *extra,
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ)
    )
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = [c for c in _children(proc.pid) if "spawn_main" in _cmdline(c)]
    assert len(workers) == 2, "the workers did not start"
    time.sleep(2)  # both are inside the hanging policy by now
    return proc, workers


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except FileNotFoundError:
        return ""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("signal_name", ["SIGTERM", "SIGINT"])
def test_a_stop_signal_ends_a_run_within_seconds_whatever_the_workers_do(
    tmp_path, plugins, signal_name
):
    proc, workers = _busy_run(tmp_path)
    sent = time.monotonic()
    proc.send_signal(getattr(signal, signal_name))
    _, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 10
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "--resume" in stderr
    assert status(tmp_path / "o") == "interrupted"
    time.sleep(0.5)
    assert not any(_alive(w) for w in workers)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_their_parent(tmp_path, plugins):
    proc, workers = _busy_run(tmp_path)
    proc.kill()
    proc.wait(timeout=10)
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="no SIGHUP here")
def test_sighup_stops_a_run_like_sigterm_and_it_resumes(tmp_path, plugins):
    cmd = [
        *ARENA,
        "run",
        "--blue",
        "slow",
        "--red",
        "random",
        "--rounds",
        "4",
        "--matches",
        "100",
        "--quiet",
    ]
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*cmd, "--out", str(cut)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    deadline = time.monotonic() + 60
    while not list((cut / ".chunks").glob("*.json")) and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGHUP)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert status(cut) == "interrupted"
    done = subprocess.run(
        [*ARENA, "run", "--resume", str(cut), "--quiet"],
        capture_output=True,
        text=True,
        env=dict(os.environ),
    )
    assert done.returncode == 0, done.stderr
    assert status(cut) == "complete"


@pytest.mark.skipif(not hasattr(signal, "SIGALRM"), reason="no SIGALRM here")
def test_ctrl_c_ends_a_run_whose_policy_swallows_it(tmp_path, plugins):
    out = tmp_path / "o"
    cmd = [*ARENA, "run", "--blue", "spin", "--red", "stop", "--policy-timeout", "600"]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1", "--quiet", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    deadline = time.monotonic() + 60
    while not (out / "run.json").is_file() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.5)  # inside the spinning policy by now
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()  # if it did not stop, do not leave it spinning
    assert time.monotonic() - sent < 10
    assert proc.returncode == 130, stderr
    lines = [x for x in stderr.splitlines() if x.startswith("error")]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert "after Ctrl-C, ignoring it" in lines[0] and "--resume" in lines[0]
    assert status(out) == "interrupted"


def test_train_on_sigterm_saves_a_checkpoint_that_resumes(tmp_path):
    out, log = tmp_path / "m.pt", tmp_path / "m.csv"
    cmd = [
        *ARENA,
        "train",
        "--envs",
        "16",
        "--hidden",
        "16",
        "--learning-starts",
        "500",
        "--log-every",
        "2000",
        "--eval-matches",
        "5",
        "--quiet",
        "--steps",
        "100000000",
        "--out",
        str(out),
        "--log",
        str(log),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not log.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "--resume" in stderr and "Traceback" not in stderr and out.is_file()
