"""Golden files: one small torch-free run's files and table, committed under tests/golden/.

Any change to the rules or to what a run writes shows as a diff here. After a deliberate
change, rewrite them with `python -m pytest tests/test_golden.py --update-golden` and review
the diff before committing it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app

GOLDEN = Path(__file__).parent / "golden" / "focus-vs-random"
FILES = ("matches.csv", "summary.csv", "trace.jsonl")
ARGS = [
    "run",
    "--blue",
    "scripted:focus",
    "--red",
    "random",
    "--rounds",
    "2",
    "--matches",
    "12",
    "--seed",
    "7",
    "--trace",
    "--max-steps",
    "60",
]


@pytest.fixture(scope="module")
def golden_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden") / "run"
    result = CliRunner().invoke(app, [*ARGS, "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = "".join(
        line + "\n" for line in result.stdout.splitlines() if not line.startswith("wrote ")
    )
    return out, table


@pytest.mark.parametrize("name", [*FILES, "table.txt"])
def test_rules7_a_small_run_writes_exactly_the_golden_files(golden_run, name, request):
    out, table = golden_run
    got = table.encode() if name == "table.txt" else (out / name).read_bytes()
    path = GOLDEN / name
    if request.config.getoption("--update-golden"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(got)
    assert path.is_file(), f"{path} is missing: run pytest with --update-golden once"
    assert got == path.read_bytes(), (
        f"{name} differs from {path}; if the change is deliberate, rewrite the golden files "
        "with --update-golden and review the diff"
    )
