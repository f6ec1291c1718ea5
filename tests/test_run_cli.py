"""docs/rules.md sections 6-7 through the real CLI: arena run, files, workers, resume, errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from arena_cli.base.seeds import match_seed
from arena_cli.cli.app import app
from arena_cli.engine.lockstep import two_vs_one
from arena_cli.stats.intervals import wilson
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map

runner = CliRunner()
FILES = ("matches.csv", "summary.csv", "trace.jsonl")


def run(*args: str):
    return runner.invoke(app, ["run", *args])


def read_csv(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def focus_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "focus"
    result = run(
        "--blue",
        "scripted:focus",
        "--red",
        "random",
        "--trace",
        "--rounds",
        "3",
        "--matches",
        "40",
        "--seed",
        "3",
        "--out",
        str(out),
    )
    assert result.exit_code == 0, result.output
    return out, result


def test_rules7_run_writes_the_files_and_a_table(focus_run):
    out, result = focus_run
    for name in (*FILES, "run.json"):
        assert (out / name).is_file()
    assert not (out / ".chunks").exists()
    assert "all" in result.output and "95% CI" in result.output


def test_rules7_matches_csv_agrees_with_the_trace_and_the_rules(focus_run):
    out, _ = focus_run
    rows = read_csv(out / "matches.csv")
    traces = [json.loads(line) for line in (out / "trace.jsonl").read_text().splitlines()]
    assert len(rows) == len(traces) == 120
    arena = build_arena(load_map("icra2019"))
    for row, tr in zip(rows, traces, strict=True):
        assert set(tr) == {"round", "match", "seed", "outcome", "positions"}
        r, m = int(row["round"]), int(row["match"])
        assert (tr["round"], tr["match"]) == (r, m)
        assert int(row["seed"]) == tr["seed"] == match_seed(3, r, m)
        assert row["outcome"] == tr["outcome"]
        pos = np.array(tr["positions"])
        assert pos.shape == (int(row["steps"]) + 1, 4, 2)
        ids = arena.ids(pos)
        blue, red = two_vs_one(arena.attack, ids)
        assert not (blue[:-1] | red[:-1]).any()
        assert bool(int(row["blue_success"])) == blue[-1]
        assert bool(int(row["red_success"])) == red[-1]
        expect = {
            (True, False): "blue",
            (False, True): "red",
            (True, True): "draw",
            (False, False): "timeout",
        }[(bool(blue[-1]), bool(red[-1]))]
        assert row["outcome"] == expect
        if expect == "timeout":
            assert int(row["steps"]) == 200


def test_rules7_summary_agrees_with_matches(focus_run):
    out, _ = focus_run
    rows = read_csv(out / "matches.csv")
    summary = read_csv(out / "summary.csv")
    assert [s["round"] for s in summary] == ["0", "1", "2", "all"]
    for s in summary:
        mine = rows if s["round"] == "all" else [r for r in rows if r["round"] == s["round"]]
        n = len(mine)
        blue = sum(int(r["blue_success"]) for r in mine)
        red = sum(int(r["red_success"]) for r in mine)
        assert int(s["matches"]) == n
        assert float(s["blue_success_rate"]) == pytest.approx(blue / n, abs=1e-6)
        assert float(s["red_success_rate"]) == pytest.approx(red / n, abs=1e-6)
        assert int(s["draws"]) == sum(r["outcome"] == "draw" for r in mine)
        assert int(s["timeouts"]) == sum(r["outcome"] == "timeout" for r in mine)
        lo, hi = wilson(blue, n)
        assert float(s["blue_ci_low"]) == pytest.approx(lo, abs=1e-6)
        assert float(s["blue_ci_high"]) == pytest.approx(hi, abs=1e-6)
        assert float(s["red_ci_low"]) <= float(s["red_success_rate"]) <= float(s["red_ci_high"])


def test_rules7_run_json_has_what_reproduces_the_run(focus_run):
    out, _ = focus_run
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "complete" and info["base_seed"] == 3
    assert info["settings"]["blue"] == "scripted:focus" and info["settings"]["red"] == "random"
    assert info["settings"]["max_steps"] == 200
    assert info["map"]["name"] == "icra2019" and len(info["map"]["sha256"]) == 64
    assert info["policies"]["blue"]["package"] == "arena-cli"
    assert info["arena_version"]


def test_rules6_same_command_same_results_for_any_workers(tmp_path, focus_run):
    out, _ = focus_run
    again = tmp_path / "w2"
    result = run(
        "--blue",
        "scripted:focus",
        "--red",
        "random",
        "--trace",
        "--rounds",
        "3",
        "--matches",
        "40",
        "--seed",
        "3",
        "--out",
        str(again),
        "--workers",
        "2",
        "--quiet",
    )
    assert result.exit_code == 0, result.output
    for name in FILES:
        assert (again / name).read_bytes() == (out / name).read_bytes()


def test_rules6_another_seed_gives_other_matches(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out, seed in ((a, "1"), (b, "2")):
        assert (
            run(
                "--blue",
                "random",
                "--red",
                "random",
                "--rounds",
                "1",
                "--matches",
                "20",
                "--seed",
                seed,
                "--out",
                str(out),
                "--quiet",
            ).exit_code
            == 0
        )
    assert (a / "matches.csv").read_bytes() != (b / "matches.csv").read_bytes()


@pytest.mark.slow
def test_resume_after_ctrl_c_ends_with_the_same_files(tmp_path, plugins):
    args = ["--red", "random", "--rounds", "2", "--matches", "150", "--seed", "5", "--trace"]
    full = tmp_path / "full"
    assert run("--blue", "stop", *args, "--out", str(full), "--quiet").exit_code == 0
    cut = tmp_path / "cut"
    # `interrupt` plays like `stop` but raises KeyboardInterrupt on its third batch; chunks are
    # round 0: 0-99, 100-149; round 1: 0-99 (interrupted), 100-149
    result = run("--blue", "interrupt", *args, "--out", str(cut), "--quiet")
    assert result.exit_code == 130
    assert "--resume" in result.output
    info = json.loads((cut / "run.json").read_text())
    assert info["status"] == "interrupted" and info["matches_done"] == 150
    assert len(read_csv(cut / "matches.csv")) == 150  # finished matches are kept
    # the resumed run makes a fresh policy, which meets only two batches: no interruption
    result = run("--resume", str(cut), "--quiet")
    assert result.exit_code == 0, result.output
    for name in FILES:
        assert (cut / name).read_bytes() == (full / name).read_bytes(), name
    assert json.loads((cut / "run.json").read_text())["status"] == "complete"


def test_resume_refuses_a_complete_run_and_extra_options(focus_run):
    out, _ = focus_run
    result = run("--resume", str(out))
    assert result.exit_code == 2 and "complete" in result.output
    result = run("--resume", str(out), "--seed", "4")
    assert result.exit_code == 2 and "--seed" in result.output


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--map", "atlantis"], "unknown map"),
        (["--matches", "0"], "--matches"),
        (["--rounds", "-1"], "--rounds"),
        (["--seed", "-3"], "--seed"),
        (["--max-steps", "0"], "--max-steps"),
        (["--workers", "0"], "--workers"),
        (["--red", "nope:1"], "unknown policy 'nope'"),
        (["--red", "scripted:dance"], "scripted"),
        (["--red", ":x"], "no name"),
        (["--map", "missing.yaml"], "not found"),
        (["--red", "dqn:model9.pt"], "checkpoint model9.pt not found (shipped checkpoints"),
        (["--red", "dqn"], "needs a checkpoint"),
    ],
)
def test_bad_options_give_one_line_and_exit_2(tmp_path, args, needle):
    base = {"--blue": "random", "--red": "random"}
    full = []
    for key, value in base.items():
        if key not in args:
            full += [key, value]
    result = run(
        *full,
        *args,
        "--out",
        str(tmp_path / "o"),
        "--rounds" if "--rounds" not in args else "--quiet",
        *(["1"] if "--rounds" not in args else []),
    )
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0], result.output
    assert "Traceback" not in result.output


def test_a_bad_map_file_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nlayout: |\n  ....\n  ..?.\n")
    result = run("--blue", "random", "--red", "random", "--map", str(bad))
    assert result.exit_code == 2
    assert f"{bad}:4:5" in result.output


def test_an_existing_output_folder_is_not_overwritten(focus_run):
    out, _ = focus_run
    before = (out / "matches.csv").read_bytes()
    result = run("--blue", "random", "--red", "random", "--out", str(out))
    assert result.exit_code == 2 and "--resume" in result.output
    assert (out / "matches.csv").read_bytes() == before


@pytest.mark.parametrize(
    "policy,needle",
    [
        ("crash", "raised RuntimeError: boom second line"),
        ("badrange", "returned action 7"),
        ("badshape", "shape"),
    ],
)
def test_a_failing_policy_stops_the_run_with_one_line(tmp_path, plugins, policy, needle):
    out = tmp_path / "o"
    result = run(
        "--blue",
        "stop",
        "--red",
        policy,
        "--rounds",
        "2",
        "--matches",
        "10",
        "--out",
        str(out),
        "--quiet",
    )
    assert result.exit_code == 1
    line = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(line) == 1 and needle in line[0] and f"policy {policy} (red)" in line[0]
    assert "round 0, match" in line[0] and "seed" in line[0]
    if policy == "badrange":
        assert f"match 3 (seed {match_seed(0, 0, 3)})" in line[0]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and (out / "matches.csv").is_file()


def test_fused_observability_runs(tmp_path):
    out = tmp_path / "f"
    result = run(
        "--blue",
        "scripted:chase",
        "--red",
        "scripted:focus",
        "--observability",
        "fused",
        "--rounds",
        "1",
        "--matches",
        "20",
        "--out",
        str(out),
        "--quiet",
    )
    assert result.exit_code == 0, result.output
    assert json.loads((out / "run.json").read_text())["settings"]["observability"] == "fused"


def test_start_up_imports_neither_torch_nor_matplotlib(tmp_path):
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from arena_cli.cli.app import app\n"
        "r = CliRunner()\n"
        "assert r.invoke(app, ['--help']).exit_code == 0\n"
        "assert r.invoke(app, ['maps']).exit_code == 0\n"
        f"res = r.invoke(app, ['run', '--blue', 'scripted:focus', '--red', 'random', "
        f"'--rounds', '1', '--matches', '5', '--out', {str(tmp_path / 'o')!r}])\n"
        "assert res.exit_code == 0, res.output\n"
        "print(sorted(m for m in ('torch', 'matplotlib') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_python_dash_m_runs(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "arena_cli", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0 and done.stdout.startswith("arena ")


@pytest.mark.slow
@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_a_real_process_stopped_midway_resumes_to_the_same_files(tmp_path, plugins, signal_name):
    import os
    import signal
    import time

    args = [
        "--blue",
        "slow",
        "--red",
        "random",
        "--rounds",
        "4",
        "--matches",
        "100",
        "--trace",
        "--quiet",
    ]
    full, cut = tmp_path / "full", tmp_path / "cut"
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "arena_cli", "run", *args]
    done = subprocess.run([*cmd, "--out", str(full)], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    proc = subprocess.Popen(
        [*cmd, "--out", str(cut)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not list((cut / ".chunks").glob("*.json")) and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(getattr(signal, signal_name))
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "--resume" in stderr and "Traceback" not in stderr
    info = json.loads((cut / "run.json").read_text())
    assert info["status"] == "interrupted" and 100 <= info["matches_done"] < 400
    resumed = subprocess.run(
        [*cmd[:4], "--resume", str(cut), "--quiet"], env=env, capture_output=True, text=True
    )
    assert resumed.returncode == 0, resumed.stderr
    for name in FILES:
        assert (cut / name).read_bytes() == (full / name).read_bytes(), name


@pytest.mark.slow
def test_rules6_the_main_job_is_identical_on_one_and_two_workers(tmp_path):
    outs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        args = ["--blue", "astar", "--red", "dqn:model1.pt", "--rounds", "2", "--matches", "60"]
        result = run(*args, "--trace", "--workers", workers, "--out", str(out), "--quiet")
        assert result.exit_code == 0, result.output
        outs.append(out)
    for name in FILES:
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    info = json.loads((outs[0] / "run.json").read_text())
    assert len(info["policies"]["red"]["sha256"]) == 64


@pytest.mark.parametrize(
    "args,needle",
    [
        (["run", "--blue", "a", "--red", "b", "--matches", "abc"], "--matches"),
        (["run", "--blue", "a", "--red", "b", "--observability", "partial"], "partial"),
        (["run", "--bogus"], "--bogus"),
        (["frobnicate"], "frobnicate"),
        (["map", "show"], "NAME|FILE"),
    ],
)
def test_usage_errors_are_one_line_with_exit_2(args, needle):
    done = subprocess.run(
        [sys.executable, "-m", "arena_cli", *args], capture_output=True, text=True
    )
    assert done.returncode == 2
    lines = [x for x in done.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and needle in lines[0] and "--help" in lines[0], done.stderr


def test_resume_refuses_a_map_that_changed(tmp_path, plugins):
    import shutil

    from arena_cli.world.mapfile import resolve_map

    mine = tmp_path / "mine.yaml"
    shutil.copy(resolve_map("open"), mine)
    out = tmp_path / "cut"
    result = run(
        "--blue",
        "interrupt:2",
        "--red",
        "random",
        "--map",
        str(mine),
        "--rounds",
        "3",
        "--matches",
        "20",
        "--out",
        str(out),
        "--quiet",
    )
    assert result.exit_code == 130
    mine.write_text(mine.read_text().replace("description:", "description: edited,"))
    result = run("--resume", str(out))
    assert result.exit_code == 2 and "changed since the run started" in result.output


@pytest.mark.slow
def test_tables_piped_to_a_file_keep_each_row_on_one_line(tmp_path):
    # not a terminal: tables are sized to their content instead of wrapping at 80 columns
    long = tmp_path / ("a-rather-long-folder-name-" * 4)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "arena_cli",
            "run",
            "--blue",
            "scripted:focus",
            "--red",
            "random",
            "--rounds",
            "1",
            "--matches",
            "5",
            "--out",
            str(long),
        ],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "COLUMNS": "40"},
    )
    assert done.returncode == 0, done.stderr
    rows = [line for line in done.stdout.splitlines() if line.strip().startswith(("0 ", "all "))]
    assert len(rows) == 2 and all("5" in r and "." in r for r in rows)
    assert f"wrote {long}" in done.stdout
    done = subprocess.run(
        [sys.executable, "-m", "arena_cli", "maps"],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "COLUMNS": "40"},
    )
    line = next(x for x in done.stdout.splitlines() if "icra2019-start" in x)
    assert "zones (blue" in line and "cells)" in line


@pytest.mark.parametrize("command", ["run", "tournament"])
def test_resume_names_the_flags_it_refuses_as_the_user_typed_them(tmp_path, command):
    result = CliRunner().invoke(
        app, [command, "--resume", str(tmp_path), "--map", "open", "--out", str(tmp_path / "y")]
    )
    assert result.exit_code == 2 and "drop --map, --out" in result.output, result.output


@pytest.mark.parametrize("workers", ["1", "2"])
def test_rules9_a_policys_prints_go_to_stderr_so_json_on_stdout_parses(tmp_path, plugins, workers):
    # print() in a policy went to stdout, before the table that --json writes there
    import os

    cmd = [sys.executable, "-m", "arena_cli", "run", "--blue", "chatty", "--red", "stop",
           "--rounds", "2", "--matches", "3", "--workers", workers,
           "--json", "--quiet", "--out", str(tmp_path / "r")]  # fmt: skip
    done = subprocess.run(cmd, env=dict(os.environ), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    assert [r["round"] for r in rows] == [0, 1, "all"]
    assert "chatty: step 1" in done.stderr


def test_rules9_a_policys_message_cannot_drive_the_terminal(tmp_path, plugins):
    # an escape sequence in a policy's exception reached the error line raw
    out = tmp_path / "r"
    result = run("--blue", "garble", "--red", "stop", "--rounds", "1", "--matches", "2",
                 "--out", str(out), "--quiet")  # fmt: skip
    assert result.exit_code == 1, result.output
    line = [x for x in result.output.splitlines() if x.startswith("error:")][0]
    assert "evil\\x1b[2J\\x1b[31m\\x07 red" in line and "\x1b" not in result.output
