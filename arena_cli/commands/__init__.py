"""The `arena` commands, one module per command or group; `register` adds them to the app."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    from arena_cli.commands import (
        bench,
        check,
        maps,
        paths,
        policies,
        replay,
        run,
        sense,
        tournament,
        train,
    )

    for module in (run, tournament, maps, policies, paths, replay, sense, check, bench, train):
        module.register(app)
