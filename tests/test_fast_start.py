"""A fast start: the commands that need no learned policy, no plot and no cluster import none
of torch, scipy, matplotlib, dask, distributed or PIL (each costs a quarter of a second to
seconds), and `arena --help` not even numpy or yaml. Each command runs through the real entry
point (`arena = arena_cli.cli.app:main`) in a fresh interpreter, all at once."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

HEAVY = {"torch", "scipy", "matplotlib", "dask", "distributed", "PIL"}

# Runs the entry point as the `arena` script does, then writes the top-level names of every
# module imported, from an atexit hook (typer ends the command with SystemExit).
PROBE = """
import atexit, json, os, sys
def report():
    with open(os.environ["ARENA_IMPORTED"], "w") as handle:
        json.dump(sorted({name.split(".")[0] for name in sys.modules}), handle)
atexit.register(report)
sys.argv = ["arena", *sys.argv[1:]]
from arena_cli.cli.app import main
main()
"""

RUN = ["run", "--rounds", "1", "--matches", "5", "--quiet"]
COMMANDS = {
    "--help": ["--help"],
    "maps": ["maps"],
    "policies": ["policies"],
    "astar vs focus": [*RUN, "--blue", "astar", "--red", "scripted:focus"],
    "random vs random": [*RUN, "--blue", "random", "--red", "random"],
    "stop vs chase": [*RUN, "--blue", "stop", "--red", "scripted:chase"],
    "lidar": [*RUN, "--blue", "astar", "--red", "scripted:focus", "--observability", "lidar"],
    "camera": [*RUN, "--blue", "astar", "--red", "scripted:focus", "--observability", "camera"],
}


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> dict[str, tuple[subprocess.CompletedProcess, set[str]]]:
    """Each command's finished process and the modules it imported."""
    root = tmp_path_factory.mktemp("fast-start")
    started = {}
    for i, (name, args) in enumerate(COMMANDS.items()):
        report = root / f"{i}.json"
        if args[0] == "run":
            args = [*args, "--out", str(root / f"out{i}")]
        proc = subprocess.Popen(
            [sys.executable, "-c", PROBE, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, "ARENA_IMPORTED": str(report)},
        )
        started[name] = (proc, report)
    done = {}
    for name, (proc, report) in started.items():
        output, _ = proc.communicate(timeout=120)
        assert proc.returncode == 0, f"arena {name}: exit {proc.returncode}\n{output}"
        done[name] = (output, set(json.loads(report.read_text())))
    return done


@pytest.mark.parametrize("name", COMMANDS)
def test_a_torch_free_command_imports_nothing_heavy(imported, name):
    output, modules = imported[name]
    assert not modules & HEAVY, f"arena {name} imported {sorted(modules & HEAVY)}"
    assert "arena_cli" in modules  # the probe saw the command run


def test_arena_help_imports_neither_numpy_nor_yaml(imported):
    output, modules = imported["--help"]
    assert "Usage" in output
    assert not modules & {"numpy", "yaml"}, sorted(modules & {"numpy", "yaml"})
