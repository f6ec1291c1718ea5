"""The `arena` commands, one module per command or group; `register` adds them to the app."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands import (
        bench,
        check,
        maps,
        plot_paths,
        policies,
        run,
        sense,
        tournament,
        train,
        watch,
    )

    for module in (run, tournament, maps, policies, plot_paths, watch, sense, check, bench, train):
        module.register(app)
