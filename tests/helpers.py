"""Helpers the CLI tests share: a CLI call in this process, its one error line, a small run
and its status, a run stopped by a real Ctrl-C, a YAML bomb, a one-matchup baseline."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml
from typer.testing import CliRunner

from arena_cli.cli.app import app

runner = CliRunner()
ARENA = [sys.executable, "-m", "arena_cli"]


def ctrl_c_once_it_logs(cmd: list[str], out: Path, log: Path) -> str:
    """Start a training of 1e8 steps (`cmd`, writing `out` and `log`), press Ctrl-C once
    its first log row is written; it must exit 130 naming --resume, with no traceback."""
    proc = subprocess.Popen(
        [*cmd, "--steps", "100000000", "--out", str(out), "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    deadline = time.monotonic() + 60
    while not log.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "--resume" in stderr and "Traceback" not in stderr
    return stderr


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


def combat_tournament(out: Path, *specs: str, pairs: int = 10):
    """A quiet tournament under the combat rules on icra2019; fails the test if it fails."""
    made = invoke(
        "tournament", *specs, "--pairs", str(pairs), "--rules", "combat", "--out", str(out),
        "--quiet",
    )  # fmt: skip
    assert made.exit_code == 0, made.output
    return made


def status(out: Path) -> str:
    return json.loads((out / "run.json").read_text())["status"]


#: Red, size and seed of the runs the resume tests cut and compare: 3 rounds of 2 chunks.
THREE_ROUNDS = ("--red", "random", "--rounds", "3", "--matches", "150", "--seed", "5")


def _interrupted(tmp_path: Path, name: str = "cut") -> Path:
    """A run of 3 rounds x 2 chunks, stopped (a real Ctrl-C) after its first three chunks."""
    out = tmp_path / name
    result = invoke("run", "--blue", "interrupt:4", *THREE_ROUNDS, "--out", str(out), "--quiet")
    assert result.exit_code == 130, result.output
    return out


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
