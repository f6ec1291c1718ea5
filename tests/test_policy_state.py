"""State a plugin keeps in its module or class is caught by check-policy: each worker process
holds its own, so such a policy's files would depend on --workers (docs/rules.md section 4)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.helpers import invoke


def _arena(cwd, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "arena_cli", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.slow
def test_check_policy_catches_state_kept_in_a_policys_module(tmp_path, plugins):
    # such a policy's files depend on which chunks each worker process happens to play first,
    # which is timing: what must hold is that check-policy says so
    checked = _arena(tmp_path, "check-policy", "firstseed")
    assert checked.returncode == 1, checked.stdout
    assert "depends on the process" in checked.stderr


@pytest.mark.slow
def test_check_policy_stops_within_seconds_while_its_fresh_process_plays(tmp_path, plugins):
    import signal
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "arena_cli", "check-policy", "slowchild"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(6)  # the plays here are done; the fresh process plays 0.5 s a step
    proc.send_signal(signal.SIGTERM)
    started = time.monotonic()
    _, stderr = proc.communicate(timeout=60)
    assert time.monotonic() - started < 10, stderr
    assert proc.returncode == 130, stderr


def test_rules4_a_policy_that_keeps_state_across_resets_gives_the_same_files_on_any_workers(
    tmp_path, plugins
):
    outs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        result = invoke(
            "run",
            "--blue",
            "grudge",
            "--red",
            "random",
            "--rounds",
            "4",
            "--matches",
            "30",
            "--out",
            str(out),
            "--quiet",
            "--workers",
            workers,
        )
        assert result.exit_code == 0, result.output
        outs.append((out / "matches.csv").read_bytes())
    assert outs[0] == outs[1]


@pytest.mark.parametrize("policy", ["grudge", "counter"])
def test_check_policy_catches_play_that_depends_on_what_was_played_before(plugins, policy):
    result = invoke("check-policy", policy)
    assert result.exit_code == 1 and "depends on what it played before" in result.output
