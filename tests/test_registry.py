"""docs/rules.md section 4: policy specs and the entry-point registry."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from arena_cli.base.errors import SpecError, UnknownPolicyError
from arena_cli.cli.app import app
from arena_cli.engine import registry
from arena_cli.engine.registry import make_policy, parse_spec

runner = CliRunner()


def test_rules4_name_and_arg_split_once_on_the_first_colon():
    assert parse_spec("astar") == ("astar", None)
    assert parse_spec("astar:safe=7") == ("astar", "safe=7")
    assert parse_spec("dqn:./runs/a:b.pt") == ("dqn", "./runs/a:b.pt")


def test_rules4_a_whole_spec_that_is_a_file_is_not_split(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a:b.pt").write_bytes(b"")
    assert parse_spec("a:b.pt") == ("dqn", "a:b.pt")


def test_rules4_bad_specs():
    for bad in ("", ":x"):
        with pytest.raises(SpecError):
            parse_spec(bad)


def test_rules4_unknown_name_lists_the_known_ones():
    with pytest.raises(UnknownPolicyError) as info:
        make_policy("alphazero")
    assert "astar" in str(info.value) and "random" in str(info.value)


def test_builtins_come_from_the_entry_point_group():
    found = registry.entries(refresh=True)
    assert {"random", "stop", "scripted", "astar", "dqn"} <= set(found)
    assert all(found[n].package == "arena-cli" for n in ("random", "stop", "scripted"))


def test_scripted_needs_a_mode():
    with pytest.raises(SpecError, match="chase"):
        make_policy("scripted")
    with pytest.raises(SpecError):
        make_policy("random:7")


def test_policies_json_lists_origin_and_help():
    result = runner.invoke(app, ["policies", "--json"])
    assert result.exit_code == 0, result.output
    rows = {r["name"]: r for r in json.loads(result.output)}
    assert rows["stop"]["package"] == "arena-cli" and rows["stop"]["status"] == "ok"
    assert rows["random"]["help"]


def test_a_plugin_package_is_found_and_a_broken_one_is_reported_alone(plugins):
    result = runner.invoke(app, ["policies", "--json"])
    assert result.exit_code == 0, result.output
    rows = {r["name"]: r for r in json.loads(result.output)}
    assert rows["crash"]["package"] == "arena-test-plugins"
    assert rows["crash"]["version"] == "1.2.3"
    assert rows["broken"]["status"] == "error" and "failed to import" in rows["broken"]["help"]
    assert rows["astar"]["status"] == "ok"
    table = runner.invoke(app, ["policies"])
    assert table.exit_code == 0 and "broken" in table.output


def test_env_var_pins_which_plugins_load(plugins, monkeypatch):
    monkeypatch.setenv("ARENA_PLUGINS", "")
    assert "crash" not in registry.entries(refresh=True)
    assert "astar" in registry.entries()
    monkeypatch.delenv("ARENA_PLUGINS")
    assert "crash" in registry.entries(refresh=True)


def test_a_plugin_that_fails_to_import_names_itself(plugins):
    with pytest.raises(SpecError, match="broken .*failed to import"):
        make_policy("broken")
