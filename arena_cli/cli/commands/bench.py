"""`arena bench`: speed, as medians over repeats measured in one run."""

import os
import platform
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.cli.commands.options import CsvOption, JsonOption, OverwriteOption
from arena_cli.cli.tables import Column


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("bench")(handled(bench_command))


def bench_command(
    quick: Annotated[bool, typer.Option("--quick", help="Fewer repeats (about a minute).")] = False,
    out_json: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Where to write the JSON results [default: results/bench-<UTC time>.json].",
        ),
    ] = None,
    overwrite: OverwriteOption = False,
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """Measure engine, A*, DQN and training speed (medians over repeats in one run)."""
    from arena_cli.cli.commands.options import table_format

    output_format = table_format(as_json, as_csv)
    from datetime import UTC, datetime

    from arena_cli.cli.outputs import check_outputs

    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    out_json = out_json or Path("results") / f"bench-{stamp}.json"
    check_outputs([("--out", out_json)], overwrite=overwrite)
    from arena_cli import __version__
    from arena_cli.base import atomic
    from arena_cli.base.console import tell
    from arena_cli.bench import run_all
    from arena_cli.cli.tables import Table, after, emit

    def told(m: Any) -> None:
        tell(f"{m.name}: {m.value:,.4g} {m.unit}", "dim")

    measures = run_all(quick, told)

    title = f"arena bench{' --quick' if quick else ''}: medians over repeats"
    emit(Table(title, COLUMNS, [m.to_json() for m in measures]), output_format)
    atomic.write_json(
        out_json,
        {
            "arena_version": __version__,
            "quick": quick,
            "python": platform.python_version(),
            "machine": platform.machine(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "measures": [m.to_json() for m in measures],
        },
    )
    after(f"wrote {out_json}", output_format, dim=False)


def _num(x: float | None) -> str:
    if x is None:
        return ""
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:.3g}"


def _target(m: dict[str, Any]) -> str:
    if m["met"] is None:
        return m["target"]
    return f"{m['target']} {'ok' if m['met'] else 'missed'}"


COLUMNS = [
    Column("measure", lambda m: m["name"], right=False, wrap=True),
    Column("median", lambda m: _num(m["value"])),
    Column("p95", lambda m: _num(m["p95"])),
    Column("unit", lambda m: m["unit"], right=False),
    Column("n", lambda m: str(m["repeats"])),
    Column(
        "target",
        _target,
        style=lambda m: None if m["met"] is None else ("green" if m["met"] else "red"),
    ),
]
