"""`arena tournament` and `arena duel`: many policies with ratings; two with SPRT."""

import math
import sys
from typing import Annotated, Any

import typer

from arena_cli.base.codes import Observability
from arena_cli.cli.commands.options import (
    BackendOption,
    CsvOption,
    JsonOption,
    LidarOption,
    ObservabilityOption,
    OutOption,
    PolicyTimeoutOption,
    ResumeOption,
    RulesOption,
    SchedulerOption,
    WorkersOption,
    default,
    given_on_command_line,
    refuse_settings_on_resume,
    setting_argument,
    setting_option,
)
from arena_cli.jobs.settings import DEFAULT_MAP, DuelSettings, Execution, Format, TournamentSettings

T, D = TournamentSettings, DuelSettings
MapsOption = Annotated[list[str] | None, setting_option(T, "maps", "--map")]
QuietOption = Annotated[bool, typer.Option("--quiet", help="No progress and no table.")]


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("tournament")(handled(tournament_command))
    app.command("duel")(handled(duel_command))


def tournament_command(
    ctx: typer.Context,
    specs: Annotated[list[str] | None, setting_argument(T, "specs", metavar="SPEC...")] = None,
    format: Annotated[Format, setting_option(T, "format")] = default(T, "format"),
    maps: MapsOption = None,
    pairs: Annotated[int, setting_option(T, "pairs")] = default(T, "pairs"),
    seed: Annotated[int, setting_option(T, "seed")] = default(T, "seed"),
    max_steps: Annotated[int | None, setting_option(T, "max_steps")] = None,
    observability: ObservabilityOption = default(T, "observability"),
    lidar: LidarOption = default(T, "lidar"),
    rules: RulesOption = default(T, "rules"),
    bootstrap: Annotated[int, setting_option(T, "bootstrap")] = default(T, "bootstrap"),
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    out_dir: OutOption = None,
    resume: ResumeOption = None,
    crosstable_per_map: Annotated[
        bool,
        typer.Option(
            "--crosstable-per-map",
            help="With several maps: also draw each map's crosstable, crosstables/MAP.png "
            "(standings-by-map.csv has each map's standings either way).",
        ),
    ] = False,
    quiet: QuietOption = False,
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """Play every pairing of several policies in colour-swapped spawn pairs; rate them."""
    from arena_cli.cli.commands.options import table_format

    output_format = table_format(as_json, as_csv)
    from arena_cli.cli.commands.options import execution
    from arena_cli.cli.commands.progress import progress_bar
    from arena_cli.jobs.tournament import Tournament

    done = execution(workers, policy_timeout, backend, scheduler)
    if resume is not None:
        refuse_settings_on_resume(ctx, resume, Tournament.info_name)
        job = Tournament.resume(resume, done)
        _check_per_map(crosstable_per_map, job.settings.maps)
    else:
        _check_per_map(crosstable_per_map, suites(maps))
        settings = TournamentSettings(
            tuple(specs or ()),
            format,
            suites(maps),
            pairs,
            seed,
            max_steps,
            Observability(observability),
            lidar=lidar,
            rules=rules,
            bootstrap=bootstrap,
        )
        job = Tournament.start(settings, done, out_dir, ["arena", *sys.argv[1:]])
    from arena_cli.output.report_figures import heat_map

    job.heat_map = heat_map
    job.per_map_heat_maps = crosstable_per_map
    s = job.settings
    with progress_bar(f"tournament of {len(s.specs)}", job.total(), quiet) as update:
        outcome = job.play(update)
    from arena_cli.cli.tables import Format as TableFormat
    from arena_cli.cli.tables import after, emit

    if outcome.summary and (not quiet or output_format is not TableFormat.TABLE):
        emit(standings_table(job, outcome.summary), output_format)
    if outcome.summary and not quiet and "intervals" in outcome.info:
        after(f"95% CI and LOS {outcome.info['intervals']}", output_format)
    if outcome.summary and not quiet:
        from arena_cli.jobs.map_standings import spread_line

        spread = spread_line(job.by_map)
        if spread is not None:
            after(spread, output_format)
    after(f"wrote {outcome.out}", output_format, dim=not quiet)
    _end(job, outcome)


def _check_per_map(wanted: bool, maps: tuple[str, ...]) -> None:
    """--crosstable-per-map draws one picture a map: with one map, crosstable.png is it."""
    from arena_cli.base.errors import UsageError

    if wanted and len(maps) < 2:
        raise UsageError(
            "--crosstable-per-map draws each map's crosstable, and this tournament has one "
            "map (its crosstable.png is that map's): drop it, or give several maps"
        )


def suites(maps: list[str] | None) -> tuple[str, ...]:
    """The --map values with each gen:A..B range written out, one map a name."""
    from arena_cli.world.generate import expand_suites

    return expand_suites(maps or [DEFAULT_MAP])


def _end(job: Any, outcome: Any, failure_code: int = 1) -> None:
    from arena_cli.cli.commands.common import fail

    if outcome.status == "failed":
        raise fail(job.failure_message(outcome), failure_code)
    if outcome.status == "interrupted":
        raise fail(
            f"interrupted: {outcome.matches_done} finished matches kept in "
            f"{outcome.out}; continue with {job.command} --resume {outcome.out}",
            130,
        )


def standings_table(job: Any, standings: list[Any]) -> Any:
    s = job.settings
    maps = ", ".join(src.name for src in job.sources)
    title = (
        f"{s.format} of {len(s.specs)} policies on {maps}: {s.pairs} colour-swapped pairs "
        f"per pairing, seed {s.seed}"
    )
    if s.rule_set.combat:
        title += f", {s.rules} rules"
    return rating_table(title, standings, combat=s.rule_set.combat)


def rating_table(
    title: str, standings: list[Any], name: str = "policy", combat: bool = False
) -> Any:
    """Standings as a table: a tournament's, or a league's (its entrants by `name`)."""
    from arena_cli.cli.tables import Column, Table

    def rating(r: dict[str, Any]) -> str:
        if r["rating"] is None:
            return ""
        return f"{r['rating']:+.0f}" + ("*" if r["bound"] else "")

    def interval(r: dict[str, Any]) -> str:
        return "" if r["ci_low"] is None else f"{r['ci_low']:+.0f} to {r['ci_high']:+.0f}"

    columns = [
        Column("#", lambda r: str(r["rank"]), long="rank"),
        Column(name, lambda r: r["policy"], right=False),
        Column("Elo", rating, long="rating (Elo)"),
        Column("95% CI", interval, long="rating 95% CI"),
        Column("score", lambda r: f"{r['score']:g}"),
        Column("games", lambda r: str(r["matches"]), long="matches"),
        Column("2v1 %", lambda r: f"{100 * r['2v1_rate']:.1f}"),
        Column(
            "LOS",
            lambda r: "" if r["los_next"] is None else f"{100 * r['los_next']:.1f}%",
            long="LOS over next",
        ),
    ]
    note = (
        "Elo: Bradley-Terry rating, mean 0, 95% bootstrap interval over spawn pairs; LOS: "
        "likelihood of superiority over the next row"
    )
    if combat:
        note += "; 2v1 %: matches in which it had the first 2 vs 1 (combat plays on after it)"
    if any(row.bound for row in standings):
        note += "; *: won or lost every match, so the rating is only a bound"
    return Table(title, columns, [standing_record(row) for row in standings], notes=[note])


def standing_record(row: Any) -> dict[str, Any]:
    """A standing under standings.csv's column names (for --json and --csv)."""
    from arena_cli.jobs.standings import STANDING_COLUMNS

    values = (
        row.rank,
        row.policy,
        row.rating,
        row.ci_low,
        row.ci_high,
        row.score,
        row.matches,
        row.rate_2v1,
        row.los_next,
        row.bound,
    )
    return dict(zip(STANDING_COLUMNS, values, strict=True))


def duel_command(
    ctx: typer.Context,
    a: Annotated[str | None, setting_argument(D, "a", metavar="A")] = None,
    b: Annotated[str | None, setting_argument(D, "b", metavar="B")] = None,
    maps: MapsOption = None,
    sprt: Annotated[str | None, setting_option(D, "sprt", metavar="ELO0,ELO1")] = None,
    alpha: Annotated[float, setting_option(D, "alpha")] = default(D, "alpha"),
    beta: Annotated[float, setting_option(D, "beta")] = default(D, "beta"),
    max_pairs: Annotated[int, setting_option(D, "max_pairs")] = default(D, "max_pairs"),
    pairs: Annotated[int, setting_option(D, "pairs")] = default(D, "pairs"),
    seed: Annotated[int, setting_option(D, "seed")] = default(D, "seed"),
    max_steps: Annotated[int | None, setting_option(D, "max_steps")] = None,
    observability: ObservabilityOption = default(D, "observability"),
    lidar: LidarOption = default(D, "lidar"),
    rules: RulesOption = default(D, "rules"),
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    out_dir: OutOption = None,
    resume: ResumeOption = None,
    quiet: QuietOption = False,
) -> None:
    """Play A against B in colour-swapped spawn pairs; with --sprt, stop at a decision.

    Exit 0: H1 accepted (or no --sprt); 1: H0 accepted; 3: --max-pairs reached without a
    decision; 2: bad input; 4: a policy failed; 130: stopped.
    """
    from arena_cli.base.console import say
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.commands.options import execution
    from arena_cli.jobs.duel import EXIT_CODES, Duel

    done = execution(workers, policy_timeout, backend, scheduler)
    if resume is not None:
        refuse_settings_on_resume(ctx, resume, Duel.info_name)
        job = Duel.resume(resume, done)
    else:
        if not (a and b):
            raise UsageError("arena duel needs two policy specs, A and B")
        settings = DuelSettings(
            a,
            b,
            suites(maps),
            _elo_pair(sprt),
            alpha,
            beta,
            max_pairs,
            pairs,
            seed,
            max_steps,
            Observability(observability),
            lidar,
            rules,
        )
        settings.check()  # a bad value first, then a combination that would be ignored
        _check_sprt_options(ctx, sprt)
        job = Duel.start(settings, done, out_dir, ["arena", *sys.argv[1:]])
    live = _live(quiet)
    with live as show:
        job.on_look = show
        outcome = job.play(live.progress)
    look = outcome.summary
    if look is not None:
        say(_line(look, final=True))
    say(f"wrote {outcome.out}", None if quiet else "dim")
    _end(job, outcome, failure_code=4)
    if look is not None and look.verdict in EXIT_CODES:
        raise typer.Exit(EXIT_CODES[look.verdict])


def _check_sprt_options(ctx: typer.Context, sprt: str | None) -> None:
    """Refuse an option the duel would ignore: the SPRT's own without --sprt, --pairs with it."""
    from arena_cli.base.errors import UsageError

    if sprt is None:
        idle = given_on_command_line(ctx, ["alpha", "beta", "max_pairs"])
        if idle:
            raise UsageError(
                f"{', '.join(idle)} only {'applies' if len(idle) == 1 else 'apply'} with --sprt "
                "ELO0,ELO1: give --sprt, or drop "
                f"{'it' if len(idle) == 1 else 'them'}"
            )
    elif given_on_command_line(ctx, ["pairs"]):
        raise UsageError(
            "--pairs is for a duel without --sprt: with --sprt the test decides when to stop, "
            "at --max-pairs at most"
        )


def _elo_pair(text: str | None) -> tuple[float, float] | None:
    from arena_cli.base.errors import UsageError

    if text is None:
        return None
    try:
        elo0, elo1 = (float(x) for x in text.split(","))
    except ValueError:
        raise UsageError(f"--sprt {text!r}: give ELO0,ELO1 such as 0,20") from None
    return elo0, elo1


def _line(look: Any, final: bool = False) -> str:
    def elo(x: float) -> str:
        return f"{x:+.1f}" if math.isfinite(x) else ("+inf" if x > 0 else "-inf")

    text = (
        f"{look.pairs} pairs, score {look.score:g}/{look.matches}, Elo {elo(look.elo)} "
        f"[{elo(look.elo_ci[0])}, {elo(look.elo_ci[1])}]"
    )
    if look.llr is not None:
        text += f", LLR {look.llr:.2f} [{look.lower:.2f}, {look.upper:.2f}]"
    if final:
        verdict = {
            "H1": "H1 accepted: A is stronger",
            "H0": "H0 accepted: A is not stronger",
            "inconclusive": "inconclusive: --max-pairs reached",
        }.get(look.verdict or "")
        text += f": {verdict}" if verdict else ""
    return text


class _live:  # a context manager, like open()
    """The duel's one live line on stderr, rewritten after every look."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.progress: Any = None

    def __enter__(self) -> Any:
        from rich.live import Live

        from arena_cli.base.console import plain, streams
        from arena_cli.cli.commands.progress import PlainLines, stderr_is_terminal

        self.plain = plain
        # a log gets a plain line at the first look and then every LINE_EVERY_S at most
        self.lines = not self.quiet and not stderr_is_terminal()
        self.last: float | None = None
        # a log also gets the matches' progress, as runs and tournaments give it
        self.progress = PlainLines("duel", "matches").update if self.lines else None
        self.live = Live(plain("starting"), console=streams.err, transient=True, auto_refresh=False)
        if not self.quiet and not self.lines:
            self.live.__enter__()
        return self.show

    def show(self, look: Any) -> None:
        import time

        from arena_cli.base.console import tell
        from arena_cli.cli.commands.progress import LINE_EVERY_S

        if self.lines:
            now = time.monotonic()
            if self.last is None or now - self.last >= LINE_EVERY_S:
                self.last = now
                tell(f"duel: {_line(look)}")
        elif not self.quiet:
            self.live.update(self.plain(_line(look)), refresh=True)

    def __exit__(self, *exc: object) -> None:
        if not self.quiet and not self.lines:
            self.live.__exit__(*exc)  # type: ignore[arg-type]
