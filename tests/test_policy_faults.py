"""A policy's failure, in every command (docs/rules.md "Failures"): a crash, in reset or in a
move, and a `SystemExit`, `KeyboardInterrupt` it raises, is one line naming it and exit 1; a call
that takes longer than --policy-timeout fails the same way, and one that ignores its timeout ends
the process it runs in, keeping what is finished."""

from __future__ import annotations

import os
import subprocess
import time

import pytest

from tests.helpers import ARENA, invoke, one_error_line, small_run, status

# every call into a policy is guarded, in every command


def test_rules9_a_policy_crashing_in_reset_stops_the_run_with_one_line(tmp_path, plugins):
    out = tmp_path / "o"
    result = small_run(out, "stop", "resetcrash")
    assert result.exit_code == 1
    line = one_error_line(result)
    assert "policy resetcrash (red)" in line and "in reset raised ValueError: no reset" in line
    assert "round 0, match 0 (seed" in line
    assert status(out) == "failed" and (out / "matches.csv").is_file()


def test_plot_paths_with_a_crashing_policy_is_one_line(tmp_path, plugins):
    result = invoke("plot-paths", "--blue", "crash", "--out", str(tmp_path / "p.png"))
    assert result.exit_code == 1
    assert "policy crash (blue) at step 0 raised RuntimeError" in one_error_line(result)
    assert not (tmp_path / "p.png").exists()


def test_check_policy_with_a_policy_crashing_in_reset(plugins):
    result = invoke("check-policy", "resetcrash")
    assert result.exit_code == 1 and "raised ValueError" in result.output
    assert "Traceback" not in result.output


def test_train_against_a_crashing_opponent_saves_the_checkpoint_and_says_so(tmp_path, plugins):
    out = tmp_path / "m.pt"
    result = invoke(
        "train",
        "--opponent",
        "crash",
        "--steps",
        "2000",
        "--envs",
        "8",
        "--hidden",
        "8",
        "--eval-matches",
        "2",
        "--out",
        str(out),
        "--quiet",
    )
    assert result.exit_code == 1
    line = one_error_line(result)
    assert "opponent crash (red) raised RuntimeError: boom" in line and str(out) in line
    assert "at training step 0" in line
    assert out.is_file()


# a policy's SystemExit, KeyboardInterrupt and GeneratorExit are its crash, not arena's exit


@pytest.mark.parametrize("workers", ["1", "2"])
@pytest.mark.parametrize(
    "policy,raised", [("selfexit", "SystemExit"), ("owninterrupt", "KeyboardInterrupt")]
)
def test_rules9_a_policy_that_exits_or_interrupts_is_a_crash(
    tmp_path, plugins, workers, policy, raised
):
    out = tmp_path / "o"
    result = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        policy,
        "--rounds",
        "3",
        "--matches",
        "10",
        "--quiet",
        "--out",
        str(out),
        "--workers",
        workers,
    )
    assert result.exit_code == 1, result.output
    assert f"policy {policy} (red) at step 0 raised {raised}" in one_error_line(result)
    assert status(out) == "failed"


def test_check_policy_reports_a_policy_that_calls_sys_exit(plugins):
    result = invoke("check-policy", "selfexit")
    assert result.exit_code == 1 and "raised SystemExit" in result.output


# a time limit on every call, and a policy that ignores it


def test_rules9_a_policy_that_hangs_times_out_as_a_crash(tmp_path, plugins):
    out = tmp_path / "o"
    start = time.monotonic()
    result = small_run(out, "stop", "hang", "--policy-timeout", "0.5")
    assert time.monotonic() - start < 20
    assert result.exit_code == 1
    assert "policy hang (red) at step 0 took longer than 0.5 s" in one_error_line(result)
    assert status(out) == "failed"


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2", "dask"])
def test_a_policy_that_ignores_its_timeout_ends_the_run_with_what_is_finished(
    tmp_path, plugins, workers
):
    # `spin` swallows every exception in a loop: nothing can unwind it, so arena gives up on the
    # process it runs in (its own, or a worker) after the grace period, keeping what is finished
    out = tmp_path / "o"
    cmd = [
        *ARENA,
        "run",
        "--blue",
        "stop",
        "--red",
        "spin",
        "--rounds",
        "2",
        "--matches",
        "10",
        "--policy-timeout",
        "0.5",
        "--workers",
        "1" if workers == "1" else "2",
        "--quiet",
        "--out",
        str(out),
    ]
    if workers == "dask":
        pytest.importorskip("dask.distributed")
        cmd += ["--backend", "dask"]
    start = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert time.monotonic() - start < 30
    assert done.returncode == 1, done.stderr
    lines = [x for x in done.stderr.splitlines() if x.startswith("error")]
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert ("ignoring it" if workers == "1" else "ignored its --policy-timeout") in lines[0]
    assert "while playing round 0, matches 0-9" in lines[0]
    assert status(out) == "failed" and (out / "matches.csv").is_file()


@pytest.mark.slow
def test_training_against_an_opponent_that_ignores_its_timeout_saves_and_says_so(tmp_path, plugins):
    pytest.importorskip("torch")
    out = tmp_path / "m.pt"
    cmd = [*ARENA, "train", "--opponent", "spin", "--policy-timeout", "0.5", "--steps", "2000"]
    done = subprocess.run(
        [*cmd, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ),
    )
    assert done.returncode == 1, done.stderr
    lines = [x for x in done.stderr.splitlines() if x.startswith("error")]
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "opponent spin (red)" in lines[0] and f"saved in {out}" in lines[0]
    assert out.is_file()
