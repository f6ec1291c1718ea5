"""`arena policies` and `arena check-policy`: the registry, and a plugin author's checks."""

from typing import Annotated

import typer

from arena_cli.cli.commands.options import (
    CsvOption,
    JsonOption,
    MapOption,
    RulesOption,
    table_format,
)
from arena_cli.jobs.settings import DEFAULT_MAP


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("policies")(handled(policies_command))
    app.command("check-policy")(handled(check_policy_command))


def policies_command(
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """List the registered policies: built-in and installed plugins."""
    from arena_cli.base.errors import SpecError
    from arena_cli.cli.tables import Column, Table, emit
    from arena_cli.engine.registry import entries

    rows = []
    for name, entry in sorted(entries().items()):
        row = {
            "name": name,
            "package": entry.package,
            "version": entry.version,
            "target": entry.target,
            "builtin": entry.builtin,
        }
        try:
            row["help"], row["status"] = entry.help(), "ok"
        except SpecError as exc:
            row["help"], row["status"] = str(exc), "error"
        rows.append(row)
    columns = [
        Column("name", lambda r: r["name"], right=False),
        Column("origin", lambda r: f"{r['package']} {r['version']}", right=False),
        Column(
            "help",
            lambda r: r["help"],
            right=False,
            wrap=True,
            style=lambda r: None if r["status"] == "ok" else "red",
        ),
    ]
    title = "policies (entry-point group arena.policies)"
    emit(Table(title, columns, rows), table_format(as_json, as_csv))


def check_policy_command(
    spec: Annotated[str, typer.Argument(help="The policy spec to check, e.g. greedy:2.")],
    map_name: MapOption = DEFAULT_MAP,
    opponent: Annotated[str, typer.Option(help="The red policy it plays.")] = "random",
    rules: RulesOption = "stag-hunt",
) -> None:
    """Check a policy for plugin authors: it plays, is deterministic, and batch-independent."""
    from arena_cli.base.console import say, tell
    from arena_cli.base.errors import UsageError
    from arena_cli.base.rules import parse_rules
    from arena_cli.cli.commands.common import fail
    from arena_cli.jobs.conformance import check_policy

    try:
        played = parse_rules(rules)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    report = check_policy(spec, map_name, opponent=opponent, rules=played)
    for problem in report.problems:
        tell(f"problem: {problem}", "red")
    if not report.ok:
        raise fail(f"{spec}: {len(report.problems)} problem(s)", 1)
    say(
        f"{spec}: ok: plays, deterministic, independent of batch, history and process; "
        f"{report.ms_per_step:.2f} ms a step"
    )
