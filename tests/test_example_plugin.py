"""The example plugin package (docs/policies.md) works through the real entry-point path."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.engine import registry
from tests.conftest import install_plugin

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "arena-plugin-example"
runner = CliRunner()


def test_example_plugin_plays(tmp_path, monkeypatch):
    root = install_plugin(
        tmp_path / "site",
        "arena-plugin-example",
        "arena_greedy",
        (EXAMPLE / "arena_greedy.py").read_text(),
        {"greedy": "arena_greedy:GreedyPolicy"},
    )
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("ARENA_PLUGINS", "arena-plugin-example")
    registry.entries(refresh=True)
    try:
        listed = runner.invoke(app, ["policies", "--json"])
        rows = {r["name"]: r for r in json.loads(listed.output)}
        assert rows["greedy"]["package"] == "arena-plugin-example"
        out = tmp_path / "run"
        args = ["run", "--blue", "greedy:2", "--red", "stop", "--rounds", "1", "--matches", "30"]
        result = runner.invoke(app, [*args, "--out", str(out), "--quiet"])
        assert result.exit_code == 0, result.output
        info = json.loads((out / "run.json").read_text())
        assert info["policies"]["blue"]["package"] == "arena-plugin-example"
        # a bad argument is one line when the policy is made (it was an IndexError at step 0)
        bad = runner.invoke(app, ["check-policy", "greedy:3"])
        assert bad.exit_code == 2, bad.output
        said = "policy greedy: its argument is the enemy, 1 or 2, got '3'"
        assert [x for x in bad.output.splitlines() if x.startswith("error:")] == [f"error: {said}"]
    finally:
        monkeypatch.setenv("ARENA_PLUGINS", "")
        registry.entries(refresh=True)
