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


def test_a_plugin_importing_an_old_module_path_is_told_the_new_one(tmp_path, monkeypatch):
    """arena 0.1's flat modules became layers: a plugin written against the old paths gets
    one line that names the module's new place (arena_cli.engine.moved)."""
    from tests.conftest import install_plugin

    source = "from arena_cli.policy import BasePolicy\n\nclass Old(BasePolicy):\n    pass\n"
    root = install_plugin(
        tmp_path / "site", "arena-old", "arena_old", source, {"old": "arena_old:Old"}
    )
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("ARENA_PLUGINS", "arena-old")
    registry.entries(refresh=True)
    try:
        with pytest.raises(SpecError, match=r"arena_cli.policy is now arena_cli.engine.policy"):
            make_policy("old")
    finally:
        monkeypatch.undo()
        registry.entries(refresh=True)


def test_every_moved_module_names_a_module_that_imports():
    import importlib

    from arena_cli.engine.moved import MOVED

    for old, new in MOVED.items():
        importlib.import_module(new.split(",")[0].split(" ")[0])
        assert old.startswith("arena_cli.") and old != new


def test_a_plugin_name_that_shadows_a_policy_or_no_spec_can_give_is_left_out_with_a_warning(
    tmp_path, monkeypatch
):
    # both were dropped without a word: the user saw arena's astar, or a name no spec reaches
    from arena_cli.base.errors import ArenaWarning
    from tests.conftest import install_plugin

    source = "from arena_cli.engine.policy import BasePolicy\n\nclass P(BasePolicy):\n    pass\n"
    targets = {"astar": "arena_shadow:P", "x:y": "arena_shadow:P", "fine": "arena_shadow:P"}
    root = install_plugin(tmp_path / "site", "arena-shadow", "arena_shadow", source, targets)
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("ARENA_PLUGINS", "arena-shadow")
    try:
        with pytest.warns(ArenaWarning) as said:
            found = registry.entries(refresh=True)
        assert found["astar"].package == "arena-cli" and "fine" in found and "x:y" not in found
        lines = sorted(str(w.message) for w in said)
        assert lines[0].startswith("policy 'astar' of arena-shadow 1.2.3 is left out: the name")
        assert "no name a spec can give" in lines[1]
    finally:
        monkeypatch.undo()
        registry.entries(refresh=True)
