"""`arena run`: rounds of matches between two policies, with success-rate tables."""

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.base.codes import Observability
from arena_cli.cli.commands.options import (
    BackendOption,
    CsvOption,
    JsonOption,
    LidarOption,
    ObservabilityOption,
    PolicyTimeoutOption,
    RulesOption,
    SchedulerOption,
    WorkersOption,
    default,
    refuse_settings_on_resume,
    run_option,
)
from arena_cli.cli.tables import Format
from arena_cli.jobs.settings import Execution, RunSettings


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import given_once, handled

    app.command("run", cls=given_once("map_name"))(handled(run))


def run(
    ctx: typer.Context,
    blue: Annotated[str | None, run_option("blue")] = None,
    red: Annotated[str | None, run_option("red")] = None,
    map_name: Annotated[str, run_option("map", "--map")] = default(RunSettings, "map"),
    rounds: Annotated[int, run_option("rounds")] = default(RunSettings, "rounds"),
    matches: Annotated[int, run_option("matches")] = default(RunSettings, "matches"),
    seed: Annotated[int, run_option("seed")] = default(RunSettings, "seed"),
    max_steps: Annotated[int | None, run_option("max_steps")] = None,
    observability: ObservabilityOption = default(RunSettings, "observability"),
    lidar: LidarOption = default(RunSettings, "lidar"),
    rules: RulesOption = default(RunSettings, "rules"),
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    out_dir: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder [default: results/<UTC time>-<blue>-vs-<red>]."),
    ] = None,
    trace: Annotated[bool, run_option("trace", "--trace")] = False,
    resume: Annotated[
        Path | None, typer.Option(help="Continue the interrupted run in this folder.")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar and no table.")] = False,
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """Play rounds of matches between two policies and write success-rate tables."""
    from arena_cli.cli.commands.options import table_format

    output_format = table_format(as_json, as_csv)
    from arena_cli.cli.commands.common import fail
    from arena_cli.cli.commands.options import execution as checked
    from arena_cli.jobs.run import Run, failure_error

    execution = checked(workers, policy_timeout, backend, scheduler)
    if resume is not None:
        refuse_settings_on_resume(ctx, resume, Run.info_name)
        job = Run.resume(resume, execution)
    else:
        missing = [k for k, v in (("--blue", blue), ("--red", red)) if v is None]
        if missing:
            raise fail(f"arena run needs {' and '.join(missing)} (a policy spec such as astar)", 2)
        from arena_cli.world.generate import expand_suites

        names = expand_suites([map_name])
        settings = RunSettings(
            blue=blue,  # type: ignore[arg-type]
            red=red,  # type: ignore[arg-type]
            # a suite: as given, and written out in `maps`; one map (a suite of one too): its name
            map=map_name if len(names) > 1 else names[0],
            maps=names if len(names) > 1 else (),
            rounds=rounds,
            matches=matches,
            seed=seed,
            max_steps=max_steps,
            observability=Observability(observability),
            lidar=lidar,
            rules=rules,
            trace=trace,
        )
        job = Run.start(settings, execution, out_dir, ["arena", *sys.argv[1:]])
    from arena_cli.cli.commands.progress import progress_bar

    s = job.settings
    with progress_bar(f"{s.blue} vs {s.red}", s.total, quiet) as update:
        outcome = job.play(update)
    from arena_cli.cli.tables import after, emit

    if outcome.summary is not None and (not quiet or output_format is not Format.TABLE):
        emit(summary_table(job, outcome.summary, output_format), output_format)
    after(f"wrote {outcome.out}", output_format, dim=not quiet)
    if outcome.status == "failed":
        raise failure_error(job, outcome)
    if outcome.status == "interrupted":
        raise fail(
            f"interrupted: {outcome.matches_done} finished matches kept in {outcome.out}; "
            f"continue with arena run --resume {outcome.out}",
            130,
        )


def summary_table(job: Any, summary: list[Any], fmt: Format = Format.TABLE) -> Any:
    """The run's summary.csv rows; over several maps, a person's table shows each map's pooled
    row and the pool (--json and --csv print every row, as summary.csv has them)."""
    from arena_cli.cli.tables import Column, Table

    s = job.settings
    where = f"{len(job.sources)} maps ({s.map})" if job.several else job.map.name
    title = (
        f"{s.blue} (blue) vs {s.red} (red) on {where}, seed {s.seed}, "
        f"{s.observability} observability"
    )
    combat = s.rule_set.combat
    if combat:
        title += f", {s.rules} rules"
    if job.several and fmt is Format.TABLE:
        # a row a map (its pooled row) and the pooled row of all: summary.csv has the rounds
        summary = [row for row in summary if row.round == "all"]

    def pct(key: str) -> Column:
        return Column(key.split("_")[0] + " %", lambda r: f"{100 * r[key]:.1f}")

    def ci(team: str) -> Column:
        low, high = f"{team}_ci_low", f"{team}_ci_high"
        shown = lambda r: f"{100 * r[low]:.1f}-{100 * r[high]:.1f}"  # noqa: E731
        return Column("95% CI", shown, long=f"{team} 95% CI")

    first = Column("map", lambda r: r["map"], right=False) if job.several else None
    columns = [
        first or Column("round", lambda r: str(r["round"])),
        Column("matches", lambda r: str(r["matches"])),
        pct("blue_success_rate"),
        ci("blue"),
        pct("red_success_rate"),
        ci("red"),
        Column("draws", lambda r: str(r["draws"])),
        *([] if combat else [Column("timeouts", lambda r: str(r["timeouts"]))]),
        Column("steps", lambda r: f"{r['mean_steps']:.1f}"),
    ]
    success = (
        "success: a win (the other team out, or more health at max_steps)"
        if combat
        else "success: 2 vs 1 at the final step"
    )
    return Table(
        title,
        columns,
        [row.record() for row in summary],
        notes=[
            f"{success}, with 95% Wilson intervals"
            + ("; each map's rounds are in summary.csv" if job.several else "")
        ],
        bold=lambda r: r.get("map", "all") == "all" and r["round"] == "all",
        pooled_last=True,
        compact=True,
    )
