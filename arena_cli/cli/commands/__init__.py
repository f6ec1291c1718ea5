"""The `arena` commands, one module per command or group.

`COMMANDS` is the one list of them: each name, the module that defines it, and the short help
that `arena --help` shows. The app imports a command's module only when that command runs or
shows its own help (`arena_cli.cli.app.OneLineErrors`), so `arena --help` imports none of them.
"""

from __future__ import annotations

from typing import Any

COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("run", "Play rounds of matches and write success rates."),
    "tournament": ("tournament", "Rate several policies against each other."),
    "duel": ("tournament", "Play two policies until an SPRT decides."),
    "maps": ("maps", "List the shipped maps."),
    "policies": ("policies", "List the registered policies."),
    "check-policy": ("policies", "Check a policy, as a plugin author would."),
    "plot-paths": ("plot_paths", "Draw the paths policies take from one spawn."),
    "replay": ("watch", "Replay one match as a GIF or an HTML player."),
    "report": ("watch", "Write an HTML report of a run or tournament."),
    "sense": ("sense", "Draw a lidar scan, or measure the detector."),
    "check": ("check", "Replay recorded matchups; fail on a regression."),
    "bench": ("bench", "Measure arena's speed: medians over repeats."),
    "train": ("train", "Train a DQN (the paper's Models 1-3) or a PPO learner."),
    "plot-training": ("train", "Plot training curves from CSV logs."),
    "map": ("maps", "Show, validate or generate maps."),
    "league": ("league", "A persistent league: entrants and matches in a database."),
}


def short_help(name: str) -> str:
    return COMMANDS[name][1]


def build(name: str, new_app: Any) -> Any:
    """The click command (or group) named `name`, from its module's `register`."""
    import importlib

    import typer

    module = importlib.import_module(f"arena_cli.cli.commands.{COMMANDS[name][0]}")
    owner = new_app()
    module.register(owner)
    command = typer.main.get_group(owner).commands[name]
    command.short_help = short_help(name)
    return command
