"""The README's first lines and its tour stay true: every tour command parses as written,
names files under results/, and the help lists every command whole."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import typer

from arena_cli.cli.app import app

ROOT = Path(__file__).resolve().parents[1]


def tour_lines() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    block = readme.split("## A short tour", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    return [line for line in block.replace("\\\n", " ").splitlines() if line.strip()]


def test_the_set_up_commands_are_the_readmes_first_lines():
    readme = (ROOT / "README.md").read_text().splitlines()
    block = readme[readme.index("```bash") + 1 : readme.index("```")]
    assert len(block) == 2
    first = 'pip install torch==2.13.0 && pip install -e ".[dev]" && arena run'
    assert block[0].startswith(first)
    assert block[1] == "python -m pytest"


def test_every_tour_command_parses_as_written_and_writes_under_results():
    group = typer.main.get_command(app)
    commands = [line for line in tour_lines() if line.startswith("arena ")]
    assert len(commands) >= 15
    for line in commands:
        args = shlex.split(line, comments=True)[1:]
        cmd, rest = group, list(args)
        while hasattr(cmd, "commands"):  # a group: `arena map show`
            cmd, rest = cmd.commands[rest[0]], rest[1:]
        cmd.make_context(cmd.name, rest)  # raises on an unknown option or a bad value
        for flag in ("--out",):
            if flag in args:
                assert args[args.index(flag) + 1].startswith("results/"), line
    for line in tour_lines():
        if line.startswith("pip install -e "):
            assert (ROOT / line.split()[3]).is_dir(), line


def test_help_lists_every_command_with_its_whole_summary_in_80_columns():
    env = {**os.environ, "COLUMNS": "80"}
    done = subprocess.run(
        [sys.executable, "-m", "arena_cli", "--help"], capture_output=True, text=True, env=env
    )
    assert done.returncode == 0, done.stderr
    listing = done.stdout.split("Commands:", 1)[1]
    assert "..." not in listing and "…" not in listing
    assert len(re.findall(r"^  \S", listing, re.M)) >= 15


def test_the_readmes_bench_table_is_made_from_the_committed_bench_file():
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("bench_table", ROOT / "scripts/bench_table.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    made = script.table(json.loads(script.BENCH.read_text()))
    readme = (ROOT / "README.md").read_text()
    assert script.readme_with(readme, made) == readme, "run python scripts/bench_table.py --write"
