"""A policy that ends the process itself is the policy's failure, never a silent pass: a
plugin's `os._exit(0)` would otherwise make arena exit 0 with no output (docs/rules.md
"Failures")."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SMALL = ("--rounds", "1", "--matches", "4")


def _arena(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    # a real process: inside pytest's own, os._exit would end the test run
    return subprocess.run(
        [sys.executable, "-m", "arena_cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def _one_error(done: subprocess.CompletedProcess[str]) -> str:
    assert "Traceback" not in done.stderr, done.stderr
    lines = [x for x in done.stderr.splitlines() if x.startswith("error")]
    assert len(lines) == 1, done.stderr
    return lines[0]


@pytest.mark.parametrize(
    "command",
    [
        ("run", "--blue", "hardexit", "--red", "stop", *SMALL, "--workers", "1", "--out", "o"),
        ("run", "--blue", "stop", "--red", "hardexit", *SMALL, "--workers", "2", "--out", "o"),
        ("tournament", "hardexit", "stop", "--pairs", "2", "--workers", "1", "--out", "o"),
        ("check-policy", "hardexit"),
    ],
    ids=["run-1-worker", "run-2-workers", "tournament", "check-policy"],
)
def test_a_policy_calling_os_exit_0_fails_the_command(tmp_path, plugins, command):
    done = _arena(tmp_path, *command)
    assert done.returncode == 1, (done.returncode, done.stdout, done.stderr)
    _one_error(done)
    assert "os._exit(0)" in done.stderr
    info = next((tmp_path / "o").glob("*.json"), None)
    if info is not None:
        assert json.loads(info.read_text())["status"] == "failed"


@pytest.mark.parametrize("policy", ["threadexit", "atexit", "exec"])
def test_no_other_way_out_of_a_policy_ends_arena_with_exit_0(tmp_path, plugins, policy):
    done = _arena(tmp_path, "run", "--blue", policy, "--red", "stop", *SMALL, "--out", "o")
    assert done.returncode == 1, (done.returncode, done.stdout, done.stderr)
    assert "error" in done.stderr


def test_a_helper_process_a_policy_forks_ends_as_it_asks_and_leaves_the_run_alone(
    tmp_path, plugins
):
    import time

    done = _arena(tmp_path, "run", "--blue", "forkhelper", "--red", "stop", *SMALL, "--out", "o")
    assert done.returncode == 0, done.stderr
    time.sleep(1.0)  # the helper ends after arena did
    assert done.stdout.count("wrote o") == 1 and "error" not in done.stderr
    info = json.loads((tmp_path / "o" / "run.json").read_text())
    assert info["status"] == "complete" and info["matches_done"] == 4
