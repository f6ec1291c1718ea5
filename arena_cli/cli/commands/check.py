"""`arena check`: replay recorded matchups; exit 1 when a success rate got significantly worse."""

from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.cli.commands.options import (
    BackendOption,
    CsvOption,
    JsonOption,
    OverwriteOption,
    PolicyTimeoutOption,
    SchedulerOption,
    WorkersOption,
    default,
)
from arena_cli.jobs.settings import Execution


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("check")(handled(check_command))


def check_command(
    baseline: Annotated[
        Path, typer.Argument(help="Baseline file (YAML).", metavar="BASELINE.yaml")
    ],
    do_update: Annotated[
        bool,
        typer.Option(
            "--update",
            help="Record a new reference run into the file (explicitly, never silently).",
        ),
    ] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="Exit 1 on any change, not only a significant drop.")
    ] = False,
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    report: Annotated[Path | None, typer.Option(help="Also write the verdicts as JSON.")] = None,
    rules: Annotated[
        str | None,
        typer.Option(
            metavar="stag-hunt|combat[:...]",
            help="Play every matchup under these rules [default: each matchup's own]; with "
            "--update, record them under these (the file then says so).",
        ),
    ] = None,
    overwrite: OverwriteOption = False,
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """Replay recorded matchups; exit 1 when a team's success rate got significantly worse."""
    from arena_cli.cli.commands.options import table_format

    output_format = table_format(as_json, as_csv)
    from arena_cli.base import atomic
    from arena_cli.base.console import tell
    from arena_cli.cli.commands.common import fail
    from arena_cli.cli.commands.options import execution
    from arena_cli.cli.outputs import check_outputs, map_files, spec_files
    from arena_cli.cli.tables import after, emit
    from arena_cli.jobs.backends import check_backend
    from arena_cli.jobs.check import compare, load_baseline, under_rules, update

    done = execution(workers, policy_timeout, backend, scheduler)
    check_backend(done)
    base = load_baseline(baseline)
    if rules is not None:
        under_rules(base, rules, do_update)
    if report is not None:
        runs = [m.settings for m in base.matchups]
        inputs = [
            *base.files(),
            *map_files(name for r in runs for name in r.map_names),
            *spec_files(spec for r in runs for spec in (r.blue, r.red)),
        ]
        check_outputs([("--report", report)], inputs, overwrite=overwrite)

    def told(name: str) -> None:
        tell(f"played {name}", "dim")

    if do_update:
        update(base, done, told)
        after(f"recorded {len(base.matchups)} reference runs into {baseline}", output_format, False)
        return
    verdicts = compare(base, done, told)
    title = (
        f"arena check {baseline}: level {base.level:g}, Holm over {len(verdicts)} tests, "
        f"min effect {base.min_effect:g}"
    )
    emit(verdict_table(title, verdicts), output_format)
    if report is not None:
        atomic.write_json(
            report,
            {
                "baseline": str(baseline),
                "level": base.level,
                "min_effect": base.min_effect,
                "strict": strict,
                "verdicts": [v.to_json() for v in verdicts],
            },
        )
    worse = [v for v in verdicts if v.verdict == "worse"]
    if worse:
        raise fail("worse: " + ", ".join(f"{v.shown} ({v.team})" for v in worse), 1)
    changed = [v for v in verdicts if v.verdict != "same"]
    if strict and changed:
        names = ", ".join(f"{v.shown} ({v.team}: {v.verdict})" for v in changed)
        raise fail(f"--strict: not the same: {names}", 1)
    after("nothing got worse" if not strict else "every match is the same", output_format, False)


COLOURS = {"worse": "bold red", "better": "green", "same": "dim", "changed": "yellow"}


def verdict_table(title: str, verdicts: list[Any]) -> Any:
    from arena_cli.cli.tables import Column, Table

    def diff(r: dict[str, Any]) -> str:
        lo, hi = r["difference_ci95"]
        return f"{100 * r['difference']:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}]"

    columns = [
        Column("matchup", lambda r: r["matchup"], right=False),
        *(
            [Column("map", lambda r: r.get("map", ""), right=False)]
            if any(v.map for v in verdicts)
            else []
        ),
        Column("team", lambda r: r["team"], right=False),
        Column("base %", lambda r: f"{100 * r['baseline_rate']:.1f}"),
        Column("now %", lambda r: f"{100 * r['current_rate']:.1f}"),
        Column("diff [95% CI]", diff),
        Column("p", lambda r: f"{r['p_value']:.3g}"),
        Column("verdict", lambda r: r["verdict"], style=lambda r: COLOURS[r["verdict"]]),
    ]
    return Table(title, columns, [v.to_json() for v in verdicts])
