"""The one table of commands (arena_cli.cli.commands.COMMANDS): `arena --help` lists it without
importing a command's module, and each entry builds the command its module registers."""

from __future__ import annotations

import pkgutil

import typer

import arena_cli.cli.commands as commands
from arena_cli.cli.app import app, new_app
from arena_cli.cli.commands import COMMANDS, build


def test_every_entry_builds_its_command_with_the_tables_short_help():
    for name, (_, short) in COMMANDS.items():
        command = build(name, new_app)
        assert command.name == name and command.short_help == short


def test_every_registered_command_is_in_the_table():
    registered = set()
    for info in pkgutil.iter_modules(commands.__path__):
        module = __import__(f"arena_cli.cli.commands.{info.name}", fromlist=["register"])
        if hasattr(module, "register"):
            owner = new_app()
            module.register(owner)
            found = typer.main.get_group(owner).commands
            assert all(COMMANDS[n][0] == info.name for n in found), info.name
            registered |= set(found)
    assert registered == set(COMMANDS)


def test_the_app_lists_the_table_in_order_and_builds_a_command_when_asked():
    group = typer.main.get_command(app)
    assert group.list_commands(None) == list(COMMANDS)
    assert group.get_command(None, "run").params  # built: its options are there
    assert group.get_command(None, "no-such-command") is None


def test_a_mistyped_command_is_told_the_near_ones_though_none_is_built_yet():
    from tests.helpers import invoke, one_error_line

    result = invoke("rn")
    assert result.exit_code == 2
    assert "No such command 'rn'. Did you mean 'run'?" in one_error_line(result)
    assert "Did you mean 'map', 'maps'?" in one_error_line(invoke("mapz"))
    assert one_error_line(invoke("xyzzy")).startswith("error: No such command 'xyzzy'. (")
