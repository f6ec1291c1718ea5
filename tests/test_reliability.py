"""Hostile input and faults (docs/rules.md "Limits" and "Failures"): every one gives one clear
line and a non-zero exit, never a traceback, and nothing already written is lost."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from arena_cli.cli.app import app

runner = CliRunner()
ARENA = [sys.executable, "-m", "arena_cli"]


def invoke(*args: str):
    return runner.invoke(app, list(args))


def one_error_line(result) -> str:
    assert "Traceback" not in result.output, result.output
    lines = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(lines) == 1, result.output
    return lines[0]


def small_run(out: Path, blue: str, red: str, *extra: str):
    return invoke(
        "run",
        "--blue",
        blue,
        "--red",
        red,
        "--rounds",
        "2",
        "--matches",
        "10",
        "--out",
        str(out),
        "--quiet",
        *extra,
    )


def status(out: Path) -> str:
    return json.loads((out / "run.json").read_text())["status"]


# 1. every call into a policy is guarded, in every command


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


# 2. a policy's SystemExit, KeyboardInterrupt and GeneratorExit are its crash, not arena's exit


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


# 3. the arena's tables and the observations are read-only


def test_rules2_a_policy_cannot_change_the_rules_for_its_opponent(tmp_path, plugins):
    # the clean run first: a vandal that could write would leave its tables to the next run
    stop, vandal = tmp_path / "stop", tmp_path / "vandal"
    assert small_run(stop, "astar", "stop").exit_code == 0
    assert small_run(vandal, "astar", "vandal").exit_code == 0
    assert (vandal / "matches.csv").read_bytes() == (stop / "matches.csv").read_bytes()
    assert b",1,0\n" in (stop / "matches.csv").read_bytes()  # astar does win some


def test_rules4_every_table_and_observation_array_is_read_only():
    from arena_cli.engine.lockstep import Lockstep
    from arena_cli.engine.prepare import read_map

    arena = read_map("icra2019").arena()
    for name in (
        "cell_id",
        "cells",
        "move",
        "dist",
        "sight",
        "attack",
        "vision",
        "path",
        "goal_path",
        "unit_cells",
    ):
        table = getattr(arena, name)
        with pytest.raises(ValueError):
            table.flags.writeable = True
        with pytest.raises(ValueError):
            table.reshape(-1)[0] = 0
    with pytest.raises(AttributeError):
        arena.attack = np.zeros_like(arena.attack)
    with pytest.raises(ValueError):
        arena.spec.walls[0, 0] = True
    batch = Lockstep(arena, np.array([[0, 1, 2, 3]]), max_steps=5)
    obs = batch.observe("blue")
    for array in (obs.own_cells, obs.enemy_cells, obs.active):
        with pytest.raises(ValueError):
            array[...] = 0


# 4. results do not depend on --workers, whatever a plugin keeps between resets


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


# 5. a time limit on every call; stopping a run whatever its workers do


def test_rules9_a_policy_that_hangs_times_out_as_a_crash(tmp_path, plugins):
    out = tmp_path / "o"
    start = time.monotonic()
    result = small_run(out, "stop", "hang", "--policy-timeout", "0.5")
    assert time.monotonic() - start < 20
    assert result.exit_code == 1
    assert "policy hang (red) at step 0 took longer than 0.5 s" in one_error_line(result)
    assert status(out) == "failed"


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


# 6-8. hostile files and values


BOMB = """name: bomb
a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
description: [*g,*g,*g,*g,*g,*g,*g,*g,*g]
layout: |
  ....
  ....
"""


@pytest.mark.parametrize(
    "text,needle",
    [
        (BOMB, "aliases (*name) are not allowed"),
        (BOMB.replace("description:", "name2:").replace("name: bomb", "name: *g"), "aliases"),
        (
            "name: deep\nlayout: |\n  ....\ndescription: " + "[" * 100_000 + "]" * 100_000,
            "nested deeper than 32",
        ),
        (
            "name: big\nmax_steps: 100000000000000000000\nlayout: |\n  ....\n  ....\n",
            "max_steps must be a positive integer no larger than 100,000",
        ),
        ("name: big\nmax_steps: 1.0e+300\nlayout: |\n  ....\n  ....\n", "max_steps"),
        ("name: big\nattack_range: .inf\nlayout: |\n  ....\n  ....\n", "attack_range"),
        ("name: d\ndescription: {a: 1}\nlayout: |\n  ....\n  ....\n", "description must be text"),
    ],
)
def test_rules1_a_hostile_map_file_is_refused_quickly_with_one_line(tmp_path, text, needle):
    path = tmp_path / "m.yaml"
    path.write_text(text)
    start = time.monotonic()
    for command in (
        ["map", "show", str(path)],
        [
            "run",
            "--blue",
            "stop",
            "--red",
            "stop",
            "--map",
            str(path),
            "--out",
            str(tmp_path / "o"),
        ],
    ):
        result = invoke(*command)
        assert result.exit_code in (1, 2), result.output
        assert needle in one_error_line(result)
    assert time.monotonic() - start < 5
    assert not (tmp_path / "o").exists()


def _square_map(path: Path, side: int) -> None:
    row = "." * side
    path.write_text("name: huge\nlayout: |\n" + "".join(f"  {row}\n" for _ in range(side)))


@pytest.mark.parametrize(
    "side,needle",
    [(200, "the arena's tables would need about"), (5000, "too large for a map file")],
)
def test_rules8_a_map_too_large_for_its_tables_is_refused_before_anything_is_built(
    tmp_path, side, needle
):
    path = tmp_path / "huge.yaml"
    _square_map(path, side)
    start = time.monotonic()
    result = invoke(
        "run", "--blue", "stop", "--red", "stop", "--map", str(path), "--out", str(tmp_path / "o")
    )
    assert time.monotonic() - start < 5
    assert result.exit_code == 2 and needle in one_error_line(result)


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--max-steps", str(10**20)], "--max-steps"),
        (["--matches", str(10**12)], "--matches"),
        (["--rounds", str(10**9)], "--rounds"),
        (["--rounds", "1000", "--matches", "10000000"], "at most 1,000,000,000"),
        (["--seed", str(2**64)], "--seed"),
        (["--workers", "0"], "--workers"),
        (["--policy-timeout", "0"], "--policy-timeout"),
    ],
)
def test_rules8_out_of_range_values_are_refused_before_anything_is_written(tmp_path, args, needle):
    out = tmp_path / "o"
    result = invoke("run", "--blue", "stop", "--red", "stop", "--out", str(out), *args)
    assert result.exit_code == 2 and needle in one_error_line(result)
    assert not out.exists()
    fixed = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        "stop",
        "--out",
        str(out),
        "--rounds",
        "1",
        "--matches",
        "3",
        "--quiet",
    )
    assert fixed.exit_code == 0, fixed.output  # the corrected command is not "already exists"


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--hidden", "65536,65536,65536"], "over the 8.0 GiB limit"),
        (["--hidden", "100000000"], "1 to 65,536 units"),
        (["--buffer-size", "1000000000"], "GiB"),
        (["--envs", "10000000"], "--envs"),
        (["--steps", str(10**20)], "--steps"),
    ],
)
def test_rules8_train_refuses_sizes_it_cannot_hold(tmp_path, args, needle):
    result = invoke("train", *args, "--out", str(tmp_path / "m.pt"), "--quiet")
    assert result.exit_code == 2 and needle in one_error_line(result)


def test_plot_paths_refuses_a_huge_step_count(tmp_path):
    result = invoke(
        "plot-paths", "--blue", "stop", "--steps", str(10**20), "--out", str(tmp_path / "p.png")
    )
    assert result.exit_code == 2 and "--steps" in one_error_line(result)


# 11. rich markup in user text is printed as written


@pytest.mark.parametrize("name", ["x[/]y", "[bold red]r"])
def test_markup_in_an_output_path_is_printed_as_written(tmp_path, name):
    out = tmp_path / name
    result = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        "stop",
        "--rounds",
        "1",
        "--matches",
        "3",
        "--out",
        str(out),
    )
    assert result.exit_code == 0, result.output
    assert f"wrote {out}" in result.output and (out / "matches.csv").is_file()


@pytest.mark.parametrize(
    "args,needle",
    [(["--red", "[/]nope"], "'[/]nope'"), (["--map", "maps/[bold]x.yaml"], "maps/[bold]x.yaml")],
)
def test_markup_in_a_spec_or_a_path_is_printed_as_written(tmp_path, args, needle):
    base = ["run", "--blue", "stop", "--out", str(tmp_path / "o")]
    result = invoke(*base, *(["--red", "stop"] if "--red" not in args else []), *args)
    assert result.exit_code == 2 and needle in one_error_line(result)


# 12-13. resume does not trust what it reads back

#: Red, size and seed of the runs the resume tests cut and compare: 3 rounds of 2 chunks.
THREE_ROUNDS = ("--red", "random", "--rounds", "3", "--matches", "150", "--seed", "5")


def _interrupted(tmp_path: Path, name: str = "cut") -> Path:
    """A run of 3 rounds x 2 chunks, stopped (a real Ctrl-C) after its first three chunks."""
    out = tmp_path / name
    result = invoke("run", "--blue", "interrupt:4", *THREE_ROUNDS, "--out", str(out), "--quiet")
    assert result.exit_code == 130, result.output
    return out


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


# 14. arena check does not trust its baseline


def _baseline(tmp_path: Path, **matchup) -> Path:
    path = tmp_path / "base.yaml"
    item = {
        "name": "stop vs random",
        "blue": "scripted:focus",
        "red": "random",
        "rounds": 1,
        "matches": 20,
        **matchup,
    }
    path.write_text(yaml.safe_dump({"matchups": [item]}))
    return path


@pytest.mark.parametrize(
    "matchup,needle",
    [
        ({"max_steps": 1.5}, "--max-steps must be an integer"),
        ({"max_steps": True}, "--max-steps must be an integer"),
        ({"rounds": "2"}, "--rounds must be an integer"),
        ({"matches": 0}, "--matches must be from 1"),
    ],
)
def test_check_refuses_values_of_the_wrong_type(tmp_path, matchup, needle):
    result = invoke("check", str(_baseline(tmp_path, **matchup)), "--update")
    assert result.exit_code == 2 and needle in one_error_line(result)


def test_check_refuses_a_reference_resaved_with_true_and_false(tmp_path):
    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    csv_file = tmp_path / "base.stop-vs-random.csv"
    text = csv_file.read_text().replace(",1,", ",TRUE,").replace(",0,", ",FALSE,")
    csv_file.write_text(text)
    data = yaml.safe_load(path.read_text())
    del data["matchups"][0]["reference"]["outcomes_sha256"]  # as if recorded before the sha256
    path.write_text(yaml.safe_dump(data))
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "not an outcomes CSV" in one_error_line(result)


@pytest.mark.parametrize(
    "first,second",
    [
        ("astar vs stop", "astar-vs-stop"),
        ("Stop vs Random", "stop vs random!"),
        ("a" * 60 + " one", "a" * 60 + " two"),
    ],
)
def test_check_refuses_two_matchups_that_would_share_one_outcomes_file(tmp_path, first, second):
    path = tmp_path / "base.yaml"
    item = {"blue": "stop", "red": "random", "matches": 5, "rounds": 1}
    path.write_text(
        yaml.safe_dump({"matchups": [{**item, "name": first}, {**item, "name": second}]})
    )
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 2 and "would share the outcomes file" in one_error_line(result)
    assert not list(tmp_path.glob("*.csv"))


def test_check_refuses_an_empty_baseline(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text("matchups: []\n")
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "lists no matchups" in one_error_line(result)


def test_check_refuses_a_reference_edited_after_it_was_recorded(tmp_path):
    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    csv_file = tmp_path / "base.stop-vs-random.csv"
    lines = csv_file.read_text().splitlines()
    lines[1] = lines[1][:-1] + ("x" if not lines[1].endswith("x") else "y")
    csv_file.write_text("\n".join(lines) + "\n")
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "sha256 differs" in one_error_line(result)


def test_check_refuses_an_outcomes_name_that_leaves_the_folder(tmp_path):
    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    data = yaml.safe_load(path.read_text())
    data["matchups"][0]["reference"]["outcomes"] = "../../etc/passwd"
    path.write_text(yaml.safe_dump(data))
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "must be a file name" in one_error_line(result)


def test_an_update_that_fails_midway_changes_nothing(tmp_path, plugins, monkeypatch):
    path = tmp_path / "base.yaml"
    good = {"name": "lazy vs random", "blue": "lazy", "red": "random", "rounds": 1, "matches": 40}
    path.write_text(yaml.safe_dump({"matchups": [good]}))
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "0")
    assert invoke("check", str(path), "--update").exit_code == 0
    data = yaml.safe_load(path.read_text())
    data["matchups"].append(
        {"name": "crash vs random", "blue": "crash", "red": "random", "rounds": 1, "matches": 5}
    )
    path.write_text(yaml.safe_dump(data))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    # the first matchup now plays differently; the second fails: nothing may change
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "2")
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 1 and "policy crash (blue)" in one_error_line(result)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_a_hostile_baseline_file_is_refused_with_one_line(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text(
        BOMB.replace("name: bomb", "level: 0.01").replace(
            "layout: |\n  ....\n  ....\n", "matchups: [*a]\n"
        )
    )
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "aliases" in one_error_line(result)


# 15. plot-training on files that are not logs


@pytest.mark.parametrize(
    "content,needle",
    [
        (b"\x89PNG\r\n\x1a\n\x00\xff\xfe", "not a text CSV"),
        (b"steps,mean_episode_reward,mean_loss,mean_td_error\n1,2\n", "row 2 has 2 cells"),
    ],
)
def test_plot_training_refuses_a_file_that_is_not_a_log(tmp_path, content, needle):
    bad = tmp_path / "x.csv"
    bad.write_bytes(content)
    result = invoke("plot-training", str(bad), "--out", str(tmp_path / "c.png"))
    assert result.exit_code == 2 and needle in one_error_line(result)


# the smaller items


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


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_junk_is_not_a_checkpoint_and_code_is_refused_for_safety(tmp_path):
    import pickle

    from arena_cli.base.errors import CheckpointError
    from arena_cli.learn.dqn import checkpoint

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    cases = {
        "junk.pt": np.random.default_rng(0).bytes(500),
        "text.pt": b"hello",
        "empty.pt": b"",
        "evil.pt": pickle.dumps(Evil()),
        "plain.pt": pickle.dumps({"a": 1}),
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(CheckpointError) as info:
            checkpoint.load(tmp_path / name)
        safety = "refused for safety" in str(info.value)
        assert safety == (name == "evil.pt"), (name, str(info.value))
        if not safety:
            assert "not a checkpoint" in str(info.value)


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


def test_markup_in_a_matchup_name_is_printed_as_written(tmp_path):
    path = _baseline(tmp_path, name="[bold red]x[/] vs y")
    assert invoke("check", str(path), "--update").exit_code == 0
    result = invoke("check", str(path))
    assert result.exit_code == 0, result.output
    assert "[bold red]x[/] vs y" in result.output


# 16. found in a hostile review of the core


@pytest.mark.parametrize(
    "where,text",
    [
        ("map", "name: big\nmax_steps: " + "9" * 5000 + "\nlayout: |\n  ....\n  ....\n"),
        ("baseline", "matchups:\n- {name: a, blue: stop, red: stop, rounds: " + "9" * 5000 + "}\n"),
    ],
    ids=["map", "baseline"],
)
def test_a_number_thousands_of_digits_long_is_one_line(tmp_path, where, text):
    path = tmp_path / "f.yaml"
    path.write_text(text)
    command = ["map", "show", str(path)] if where == "map" else ["check", str(path)]
    result = invoke(*command)
    assert result.exit_code in (1, 2), result.output
    assert "a number of more than 40 characters" in one_error_line(result)


def test_an_integer_too_large_to_print_is_described_not_printed():
    from arena_cli.base.errors import UsageError
    from arena_cli.jobs.settings import check_int

    with pytest.raises(UsageError, match="got a number of about 5,001 digits"):
        check_int("--rounds", 10**5000, 1, 100)  # str() of it would raise ValueError


def test_a_warning_shown_with_its_source_line_is_printed_not_a_crash(capsys):
    from arena_cli.base.errors import ArenaWarning
    from arena_cli.cli.commands.common import _show_warning

    _show_warning(ArenaWarning("careful"), ArenaWarning, "f.py", 3, None, "x = 1")
    _show_warning(UserWarning("a library's"), UserWarning, "f.py", 3, None, "x = 1")
    err = capsys.readouterr().err
    assert "careful" in err and "f.py:3: UserWarning: a library's" in err and "x = 1" in err


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--sprt", "-5000,5000"], "within +-1000"),
        (["--alpha", "0.7", "--pairs", "10"], "--alpha must be a number between 0 and 0.5"),
    ],
)
def test_duel_refuses_bounds_it_cannot_compute(tmp_path, args, needle):
    out = tmp_path / "d"
    result = invoke("duel", "stop", "random", *args, "--out", str(out))
    assert result.exit_code == 2 and needle in one_error_line(result)
    assert not out.exists()


@pytest.mark.parametrize("command", ["run", "tournament", "check"])
def test_a_dask_scheduler_that_does_not_answer_is_refused_before_anything_is_written(
    tmp_path, command, monkeypatch
):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr("arena_cli.jobs.backends.SCHEDULER_TIMEOUT_S", 0.5)  # the test's patience
    out = tmp_path / "o"
    dask = ["--backend", "dask", "--scheduler", "tcp://127.0.0.1:9"]
    if command == "run":
        args = ["run", "--blue", "stop", "--red", "stop", "--out", str(out), *dask]
    elif command == "tournament":
        args = ["tournament", "stop", "random", "--out", str(out), *dask]
    else:
        path = tmp_path / "base.yaml"
        path.write_text("matchups:\n- {name: a, blue: stop, red: stop, rounds: 1, matches: 5}\n")
        args = ["check", str(path), "--update", *dask]
    result = invoke(*args)
    assert result.exit_code == 2 and "cannot reach the Dask scheduler" in one_error_line(result)
    assert not out.exists() and not (tmp_path / "base.a.csv").exists()


def test_a_checkpoint_replaced_while_a_job_plays_fails_its_next_chunk(tmp_path):
    from arena_cli.engine.prepare import describe_specs, read_map
    from arena_cli.jobs import chunks
    from arena_cli.jobs.chunks import Chunk, Job, Matchup
    from arena_cli.jobs.runner import pinned

    checkpoints = Path(__file__).parents[1] / "policies" / "checkpoints"
    model = tmp_path / "m.pt"
    shutil.copy(checkpoints / "model1.pt", model)
    source = read_map("icra2019")
    spec = f"dqn:{model}"
    described = describe_specs([spec, "stop"], [source], None)
    matchup = Matchup(spec, "stop", source.sha256, 50)
    job = Job({source.sha256: source}, (matchup,), None, pinned(described))
    assert chunks.play_chunk(job, Chunk(0, 0, 0, 4, 1)).failure is None
    shutil.copy(checkpoints / "model2.pt", model)  # a new training run saved over it
    failure = chunks.play_chunk(job, Chunk(0, 0, 4, 8, 1)).failure
    assert failure is not None and "its file changed while the job was played" in failure


def test_an_outcomes_file_named_for_another_matchup_is_refused(tmp_path):
    path = tmp_path / "base.yaml"
    two = [
        {"name": n, "blue": "stop", "red": "random", "rounds": 1, "matches": 10}
        for n in ("first", "second")
    ]
    path.write_text(yaml.safe_dump({"matchups": two}))
    assert invoke("check", str(path), "--update").exit_code == 0
    data = yaml.safe_load(path.read_text())
    first = data["matchups"][0]["reference"]["outcomes"]
    data["matchups"][1]["reference"]["outcomes"] = first
    path.write_text(yaml.safe_dump(data))
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "(another matchup's?)" in one_error_line(result)


def test_a_baseline_update_that_fails_halfway_changes_no_file(tmp_path, monkeypatch):
    from arena_cli.base import atomic

    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    data = yaml.safe_load(path.read_text())
    data["matchups"][0]["matches"] = 30
    path.write_text(yaml.safe_dump(data))
    before["base.yaml"] = path.read_bytes()
    real = atomic._Stage.__call__
    calls = []

    def full_disk_on_the_second(self, target, payload):
        calls.append(target)
        if len(calls) == 2:
            raise OSError(28, "cannot write (No space left on device)", str(target))
        return real(self, target, payload)

    monkeypatch.setattr(atomic._Stage, "__call__", full_disk_on_the_second)
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 1 and "No space left" in one_error_line(result)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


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


def test_a_spawn_no_draw_finds_is_a_chunk_failure_not_a_crash(monkeypatch):
    from arena_cli.engine import lockstep as engine
    from arena_cli.engine.prepare import read_map
    from arena_cli.jobs import chunks
    from arena_cli.jobs.chunks import Chunk, Job, Matchup

    source = read_map("icra2019")
    job = Job({source.sha256: source}, (Matchup("stop", "stop", source.sha256, 50),), None)
    monkeypatch.setattr(engine, "MAX_SPAWN_TRIES", 0)  # as on a map where draws rarely fit
    failure = chunks.play_chunk(job, Chunk(0, 0, 0, 4, 1)).failure
    assert failure is not None and "no spawn without a 2 vs 1 found" in failure
    assert "round 0, match 0" in failure


def test_an_sb3_zip_that_unpacks_to_gigabytes_is_refused_unread(tmp_path):
    pytest.importorskip("stable_baselines3")
    path = tmp_path / "bomb.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("data", b"{" + b" " * (20 * 2**20) + b"}")  # 20 MiB of blanks, 20 KiB zipped
        z.writestr("policy.pth", b"")
    assert path.stat().st_size < 2**20
    result = invoke("run", "--blue", f"sb3:{path}", "--red", "stop", "--out", str(tmp_path / "o"))
    assert result.exit_code == 2 and "its data unpacks to over" in one_error_line(result)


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
