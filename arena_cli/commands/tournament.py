"""`arena tournament` and `arena duel`: many policies with ratings; two with SPRT."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.codes import Observability
from arena_cli.commands.options import (
    BackendOption,
    LidarOption,
    ObservabilityOption,
    PolicyTimeoutOption,
    SchedulerOption,
    WorkersOption,
    default,
    given_on_command_line,
)
from arena_cli.duel import DuelSettings
from arena_cli.limits import MAX_MATCHES, MAX_SEED, MAX_STEPS
from arena_cli.mapfile import DEFAULT_MAP
from arena_cli.settings import Execution
from arena_cli.tournament import Format, TournamentSettings

MapsOption = Annotated[
    list[str] | None,
    typer.Option(
        "--map",
        help=f"A shipped map's name or a map file; repeat for several [default: {DEFAULT_MAP}].",
    ),
]
SeedOption = Annotated[int, typer.Option(help="Base seed of the spawns.", min=0, max=MAX_SEED)]
MaxStepsOption = Annotated[
    int | None,
    typer.Option(help="Steps before a timeout [default: each map's].", min=1, max=MAX_STEPS),
]
OutOption = Annotated[
    Path | None, typer.Option("--out", help="Output folder [default: results/<UTC time>-...].")
]
ResumeOption = Annotated[Path | None, typer.Option(help="Continue the one in this folder.")]
QuietOption = Annotated[bool, typer.Option("--quiet", help="No progress and no table.")]


def register(app: typer.Typer) -> None:
    from arena_cli.commands.common import handled

    app.command("tournament")(handled(tournament_command))
    app.command("duel")(handled(duel_command))


def tournament_command(
    ctx: typer.Context,
    specs: Annotated[
        list[str] | None, typer.Argument(help="Two or more policy specs.", metavar="SPEC...")
    ] = None,
    format: Annotated[  # noqa: A002 - the option's name
        Format,
        typer.Option(
            help="round-robin: every pair of specs; gauntlet: the first spec "
            "against each of the others."
        ),
    ] = default(TournamentSettings, "format"),
    maps: MapsOption = None,
    pairs: Annotated[
        int,
        typer.Option(
            help="Colour-swapped spawn pairs per pairing and map.", min=1, max=MAX_MATCHES
        ),
    ] = default(TournamentSettings, "pairs"),
    seed: SeedOption = default(TournamentSettings, "seed"),
    max_steps: MaxStepsOption = None,
    observability: ObservabilityOption = Observability.FULL,
    lidar: LidarOption = "",
    bootstrap: Annotated[
        int, typer.Option(help="Bootstrap resamples for the rating intervals.", min=1, max=100_000)
    ] = default(TournamentSettings, "bootstrap"),
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    out_dir: OutOption = None,
    resume: ResumeOption = None,
    quiet: QuietOption = False,
) -> None:
    """Play every pairing of several policies in colour-swapped spawn pairs; rate them."""
    from arena_cli.commands.options import execution
    from arena_cli.commands.progress import progress_bar
    from arena_cli.console import say
    from arena_cli.errors import UsageError
    from arena_cli.tournament import Tournament, TournamentSettings

    done = execution(workers, policy_timeout, backend, scheduler)
    if resume is not None:
        given = given_on_command_line(
            ctx,
            [
                "format",
                "maps",
                "pairs",
                "seed",
                "max_steps",
                "observability",
                "lidar",
                "bootstrap",
                "out_dir",
            ],
        )
        if given or specs:
            raise UsageError(
                f"--resume takes every setting from {resume}/tournament.json; drop "
                f"{', '.join(given + (['SPEC...'] if specs else []))}"
            )
        job = Tournament.resume(resume, done)
    else:
        settings = TournamentSettings(
            tuple(specs or ()),
            format,
            tuple(maps or (DEFAULT_MAP,)),
            pairs,
            seed,
            max_steps,
            Observability(observability),
            lidar=lidar,
            bootstrap=bootstrap,
        )
        job = Tournament.start(settings, done, out_dir, ["arena", *sys.argv[1:]])
    s = job.settings
    with progress_bar(f"tournament of {len(s.specs)}", job.total(), quiet) as update:
        outcome = job.play(update)
    if not quiet and outcome.summary:
        print_standings(job, outcome.summary)
    say(f"wrote {outcome.out}", None if quiet else "dim")
    _end(job, outcome)


def _end(job: Any, outcome: Any, failure_code: int = 1) -> None:
    from arena_cli.commands.common import fail

    if outcome.status == "failed":
        raise fail(job.failure_message(outcome), failure_code)
    if outcome.status == "interrupted":
        raise fail(
            f"interrupted: {outcome.matches_done} finished matches kept in "
            f"{outcome.out}; continue with {job.command} --resume {outcome.out}",
            130,
        )


def print_standings(job: Any, standings: list[Any]) -> None:
    from rich import box
    from rich.table import Table

    from arena_cli.console import plain, streams

    s = job.settings
    maps = ", ".join(src.name for src in job.sources)
    title = (
        f"{s.format} of {len(s.specs)} policies on {maps}: {s.pairs} colour-swapped pairs "
        f"per pairing, seed {s.seed}"
    )
    table = Table(title=plain(title), box=box.SIMPLE_HEAD, pad_edge=False)
    for name in ("rank", "policy", "rating", "95% CI", "score", "matches", "2v1 %", "LOS next"):
        table.add_column(name, justify="left" if name == "policy" else "right", no_wrap=True)
    for row in standings:
        rating = "" if row.rating is None else f"{row.rating:+.0f}" + ("" if row.bounded else "*")
        ci = "" if row.ci_low is None else f"{row.ci_low:+.0f} to {row.ci_high:+.0f}"
        los = "" if row.los_next is None else f"{100 * row.los_next:.1f}%"
        table.add_row(
            str(row.rank),
            plain(row.policy),
            rating,
            ci,
            f"{row.score:g}",
            str(row.matches),
            f"{100 * row.rate_2v1:.1f}",
            los,
        )
    streams.out.print(table)
    note = (
        "rating: Bradley-Terry Elo, mean 0, 95% bootstrap interval over spawn pairs; LOS "
        "next: likelihood of superiority over the next row"
    )
    if not all(row.bounded for row in standings):
        note += "; *: won or lost every match, so the rating is only a bound"
    streams.out.print(plain(note, "dim"))


def duel_command(
    ctx: typer.Context,
    a: Annotated[str | None, typer.Argument(help="Policy spec A.", metavar="A")] = None,
    b: Annotated[str | None, typer.Argument(help="Policy spec B.", metavar="B")] = None,
    maps: MapsOption = None,
    sprt: Annotated[
        str | None,
        typer.Option(
            help="ELO0,ELO1: stop when A is at least ELO1 stronger (H1) or at most ELO0 (H0).",
            metavar="ELO0,ELO1",
        ),
    ] = None,
    alpha: Annotated[float, typer.Option(help="SPRT false positive rate.")] = default(
        DuelSettings, "alpha"
    ),
    beta: Annotated[float, typer.Option(help="SPRT false negative rate.")] = default(
        DuelSettings, "beta"
    ),
    max_pairs: Annotated[
        int,
        typer.Option(
            help="With --sprt: stop here without a decision (exit 3).", min=1, max=MAX_MATCHES
        ),
    ] = default(DuelSettings, "max_pairs"),
    pairs: Annotated[
        int, typer.Option(help="Without --sprt: pairs to play.", min=1, max=MAX_MATCHES)
    ] = default(DuelSettings, "pairs"),
    seed: SeedOption = default(DuelSettings, "seed"),
    max_steps: MaxStepsOption = None,
    observability: ObservabilityOption = Observability.FULL,
    lidar: LidarOption = "",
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
    from arena_cli.commands.options import execution
    from arena_cli.console import say
    from arena_cli.duel import EXIT_CODES, Duel, DuelSettings
    from arena_cli.errors import UsageError

    done = execution(workers, policy_timeout, backend, scheduler)
    if resume is not None:
        given = given_on_command_line(
            ctx,
            [
                "maps",
                "sprt",
                "alpha",
                "beta",
                "max_pairs",
                "pairs",
                "seed",
                "max_steps",
                "observability",
                "lidar",
                "out_dir",
            ],
        )
        if given or a or b:
            raise UsageError(
                f"--resume takes every setting from {resume}/duel.json; drop "
                f"{', '.join(given + (['A B'] if a or b else []))}"
            )
        job = Duel.resume(resume, done)
    else:
        if not (a and b):
            raise UsageError("arena duel needs two policy specs, A and B")
        settings = DuelSettings(
            a,
            b,
            tuple(maps or (DEFAULT_MAP,)),
            _elo_pair(sprt),
            alpha,
            beta,
            max_pairs,
            pairs,
            seed,
            max_steps,
            Observability(observability),
            lidar,
        )
        job = Duel.start(settings, done, out_dir, ["arena", *sys.argv[1:]])
    with _live(quiet) as show:
        job.on_look = show
        outcome = job.play()
    look = outcome.summary
    if look is not None:
        say(_line(look, final=True))
    say(f"wrote {outcome.out}", None if quiet else "dim")
    _end(job, outcome, failure_code=4)
    if look is not None and look.verdict in EXIT_CODES:
        raise typer.Exit(EXIT_CODES[look.verdict])


def _elo_pair(text: str | None) -> tuple[float, float] | None:
    from arena_cli.errors import UsageError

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


class _live:  # noqa: N801 - a context manager, like open()
    """The duel's one live line on stderr, rewritten after every look."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet

    def __enter__(self) -> Any:
        from rich.live import Live

        from arena_cli.console import plain, streams

        self.plain = plain
        self.live = Live(plain("starting"), console=streams.err, transient=True, auto_refresh=False)
        if not self.quiet:
            self.live.__enter__()
        return self.show

    def show(self, look: Any) -> None:
        if not self.quiet:
            self.live.update(self.plain(_line(look)), refresh=True)

    def __exit__(self, *exc: object) -> None:
        if not self.quiet:
            self.live.__exit__(*exc)  # type: ignore[arg-type]
