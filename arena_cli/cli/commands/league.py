"""`arena league`: a persistent league in a database (a SQLite file, or a PostgreSQL URL):
make one, add and retire entrants, play what the schedule chooses, show the ratings, export
the matches, import a tournament's."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.base.codes import Observability
from arena_cli.cli.commands import short_help
from arena_cli.cli.commands.options import (
    BackendOption,
    CsvOption,
    JsonOption,
    LidarOption,
    OverwriteOption,
    PolicyTimeoutOption,
    RulesOption,
    SchedulerOption,
    WorkersOption,
    default,
    table_format,
)
from arena_cli.jobs.settings import DEFAULT_MAP, Execution
from arena_cli.league.play import OnCrash
from arena_cli.league.settings import PAIRS

league_app = typer.Typer(help=short_help("league"), no_args_is_help=True, rich_markup_mode=None)

LeagueArgument = Annotated[
    str,
    typer.Argument(
        metavar="LEAGUE",
        help="The league's database: a file (SQLite) or a postgresql://USER:PASSWORD@HOST/DB URL.",
    ),
]


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    for name, func, text in (
        ("create", league_create, "Make a league: its maps and rules."),
        ("add", league_add, "Add an entrant by its policy spec."),
        ("retire", league_retire, "Stop scheduling an entrant (its matches stay)."),
        ("play", league_play, "Play what the schedule chooses; store each block."),
        ("show", league_show, "The ratings from every stored match."),
        ("export", league_export, "Write every stored match as CSV."),
        ("import", league_import, "Store a finished tournament's matches."),
        ("report", league_report, "Write an HTML report with the rating history."),
    ):
        league_app.command(name, short_help=text)(handled(func))
    app.add_typer(league_app, name="league")


def league_create(
    league: LeagueArgument,
    maps: Annotated[
        list[str] | None,
        typer.Option(
            "--map",
            help="A shipped map's name, a map file, gen:N or a suite (gen:A..B, a folder, a "
            f"glob); repeat for several [default: {DEFAULT_MAP}].",
        ),
    ] = None,
    pairs: Annotated[
        int,
        typer.Option(
            help="Colour-swapped spawn pairs a block: what one scheduling step plays of one "
            "pairing on one map (intervals need 10 in every pairing on a map)."
        ),
    ] = PAIRS,
    seed: Annotated[int, typer.Option(help="Base seed of the spawns.")] = 0,
    max_steps: Annotated[
        int | None, typer.Option(help="Steps before a timeout [default: each map's].")
    ] = None,
    observability: Annotated[
        Observability, typer.Option(help="What each team knows of the enemies.")
    ] = Observability.FULL,
    lidar: LidarOption = "",
    bootstrap: Annotated[
        int, typer.Option(help="Bootstrap resamples for the rating intervals.")
    ] = 1000,
    rules: RulesOption = "stag-hunt",
) -> None:
    """Make a league in a new database: its map suite, block size and rules, fixed for good."""
    from arena_cli.base.console import say
    from arena_cli.cli.commands.tournament import suites
    from arena_cli.engine.prepare import read_map
    from arena_cli.jobs.runner import check_distinct_maps
    from arena_cli.league.settings import LeagueSettings
    from arena_cli.league.store import Store

    names = suites(maps)
    sources = [read_map(n, lidar) for n in names]
    check_distinct_maps(sources, names)
    settings = LeagueSettings(
        names,
        tuple(s.sha256 for s in sources),
        pairs,
        seed,
        max_steps,
        Observability(observability),
        lidar,
        bootstrap,
        rules,
    )
    settings.check()
    with Store(league, create=True) as store:
        store.create(settings.to_json())
    say(f"made league {store.shown}: {len(names)} map(s), {pairs} pairs a block, seed {seed}")


def _open(league: str) -> tuple[Any, Any]:
    from arena_cli.league.settings import LeagueSettings
    from arena_cli.league.store import Store

    store = Store(league)
    try:
        settings = LeagueSettings.from_json(store.open(), f"league {store.shown}")
    except BaseException:
        store.close()
        raise
    return store, settings


def league_add(
    league: LeagueArgument,
    spec: Annotated[str, typer.Argument(metavar="SPEC", help="The entrant's policy spec.")],
    name: Annotated[
        str | None, typer.Option(help="Its name in tables [default: the spec].")
    ] = None,
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
) -> None:
    """Add an entrant: its spec and the fingerprint of what it plays (a checkpoint's sha256,
    its plugin's version, arena's version). A changed checkpoint is a new entrant."""
    from arena_cli.base.console import say
    from arena_cli.engine.registry import describe_policy, make_policy
    from arena_cli.league.settings import fingerprint, free_name

    store, _ = _open(league)
    with store:
        described = describe_policy(spec, make_policy(spec, policy_timeout), policy_timeout)
        known = store.entrants()
        shown = name or free_name(spec, [e.name for e in known])
        entrant = store.add_entrant(shown, spec, fingerprint(described), described)
    say(f"added {entrant.name} ({spec}), fingerprint {entrant.fingerprint[:12]}")


def league_retire(
    league: LeagueArgument,
    name: Annotated[str, typer.Argument(metavar="NAME", help="The entrant's name.")],
) -> None:
    """Retire an entrant: no more matches are scheduled for it; its matches stay rated."""
    from arena_cli.base.console import say

    store, _ = _open(league)
    with store:
        store.retire(name)
    say(f"retired {name}")


def league_play(
    league: LeagueArgument,
    matches: Annotated[
        int | None,
        typer.Option(help="Matches to play (in whole blocks: the last may pass it)."),
    ] = None,
    until: Annotated[
        float | None,
        typer.Option(
            help="Play until every active entrant's 95% rating interval is at most this many "
            "Elo wide (the fit's normal approximation)."
        ),
    ] = None,
    on_crash: Annotated[
        OnCrash,
        typer.Option(
            help="A policy that fails loses its unfinished matches (with the reason); then the "
            "league goes on (continue) or stops (stop)."
        ),
    ] = OnCrash.CONTINUE,
    workers: WorkersOption = default(Execution, "workers"),
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    backend: BackendOption = default(Execution, "backend"),
    scheduler: SchedulerOption = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress.")] = False,
) -> None:
    """Play blocks of colour-swapped spawn pairs: new entrants' pairings first, then those
    whose result would most narrow the ratings. Each finished block is stored at once."""
    from arena_cli.base.console import say, tell
    from arena_cli.base.errors import UsageError
    from arena_cli.base.limits import MAX_TOTAL_MATCHES
    from arena_cli.cli.commands.options import execution
    from arena_cli.cli.commands.progress import progress_bar
    from arena_cli.league.play import Played, play

    if matches is None and until is None:
        raise UsageError("say how much to play: --matches N or --until ELO")
    if matches is not None and not 1 <= matches <= MAX_TOTAL_MATCHES:
        raise UsageError(f"--matches must be from 1 to {MAX_TOTAL_MATCHES:,}, got {matches}")
    if until is not None and not until > 0:
        raise UsageError(f"--until must be a positive width in Elo, got {until}")
    done = execution(workers, policy_timeout, backend, scheduler)
    store, settings = _open(league)
    count = [0]

    def advance(k: int) -> None:
        count[0] += k
        update(count[0], max(matches or 0, count[0]))

    played = Played()
    with store, progress_bar("league", matches or 0, quiet) as update:
        try:
            play(
                store,
                settings,
                done,
                matches=matches,
                until=until,
                on_crash=OnCrash(on_crash),
                progress=advance,
                done=played,
            )
        except KeyboardInterrupt:
            from arena_cli.cli.commands.common import fail

            raise fail(
                f"interrupted: {played.matches:,} matches stored in {played.blocks} block(s); "
                "the blocks not finished were given back",
                130,
            ) from None
    for line in [*played.skipped, *played.crashes]:
        tell(f"warning: {line}")
    if played.lost:
        tell(f"note: {played.lost} block(s) were taken over by another process; not stored")
    say(f"stored {played.matches:,} matches in {played.blocks} block(s) in {store.shown}")
    if played.stopped:
        from arena_cli.cli.commands.common import fail

        raise fail(f"stopped (--on-crash stop): {played.stopped}", 1)


def league_show(
    league: LeagueArgument,
    per_map: Annotated[
        bool, typer.Option("--per-map", help="Each map's standings instead (several maps).")
    ] = False,
    as_json: JsonOption = False,
    as_csv: CsvOption = False,
) -> None:
    """The standings: Bradley-Terry ratings of every stored match, as arena tournament fits
    them (the same bootstrap over spawn pairs), with the entrants' state; or, with
    --per-map, each map's."""
    from arena_cli.cli.tables import after, emit
    from arena_cli.jobs.map_standings import spread_line
    from arena_cli.league.tables import check_matches, league_table

    store, settings = _open(league)
    with store:
        entrants = store.entrants()
        played = store.matches()
    check_matches(settings, entrants, played, store.shown)
    table = league_table(settings, entrants, played)
    fmt = table_format(as_json, as_csv)
    if per_map and table.by_map:
        emit(_per_map_table(store.shown, table), fmt)
        return
    emit(_entrants_table(store.shown, settings, entrants, table), fmt)
    if table.intervals is not None:
        after(f"95% CI and LOS {table.intervals}", fmt)
    spread = spread_line(table.by_map, where="arena league show --per-map")
    if spread is not None:
        after(spread, fmt)


def _per_map_table(shown: str, table: Any) -> Any:
    """Each map's standings in one table, a map column first."""
    from arena_cli.cli.commands.tournament import rating_table, standing_record
    from arena_cli.cli.tables import Column

    out = rating_table(f"league {shown}, map by map", [], "entrant")
    out.rows = [{"map": r.map, **standing_record(r.standing)} for r in table.by_map]
    out.columns.insert(0, Column("map", lambda r: r["map"], right=False))
    return out


def _entrants_table(shown: str, settings: Any, entrants: list[Any], table: Any) -> Any:
    from arena_cli.cli.commands.tournament import rating_table
    from arena_cli.cli.tables import Column

    title = (
        f"league {shown}: {len(entrants)} entrants, {table.matches:,} matches on "
        f"{len(settings.maps)} map(s), seed {settings.seed}"
        + (f", {settings.rules} rules" if settings.rule_set.combat else "")
    )
    out = rating_table(title, table.standings, "entrant", settings.rule_set.combat)
    by_name = {e.name: e for e in entrants}
    for row in out.rows:
        e = by_name[row["policy"]]
        row["spec"] = e.spec
        row["state"] = "active" if e.active else "retired"
    out.columns.append(Column("state", lambda r: r["state"], right=False))
    return out


def _export_columns(rules: Any) -> tuple[str, ...]:
    """A tournament's matches.csv columns, entrants a and b for its pairing, then why a
    policy failed."""
    from arena_cli.jobs.tournament import tournament_columns

    return ("map", "a", "b", *tournament_columns(rules)[2:], "failure")


def _league_file(league: str) -> list[Path]:
    """The league's own file, if it has one: an input that no --out may replace."""
    from arena_cli.league.store import local_file

    found = local_file(league)
    return [] if found is None else [found]


def league_export(
    league: LeagueArgument,
    out: Annotated[Path, typer.Option("--out", help="The CSV file to write.")],
    overwrite: OverwriteOption = False,
) -> None:
    """Write every stored match as CSV, in the order they were stored (a tournament's
    matches.csv columns, entrants by name, and a failure's reason)."""
    from arena_cli.base import atomic
    from arena_cli.base.console import say
    from arena_cli.cli.outputs import check_outputs
    from arena_cli.league.tables import check_matches, map_labels

    check_outputs([("--out", out)], _league_file(league), overwrite=overwrite)
    store, settings = _open(league)
    with store:
        entrants = store.entrants()
        played = store.matches()
    check_matches(settings, entrants, played, store.shown)
    from arena_cli.jobs.tournament import pair_cells

    names = {e.id: e.name for e in entrants}
    labels = map_labels(settings)
    columns = _export_columns(settings.rule_set)
    rows = []
    for r in played:
        a, b = names[r.a], names[r.b]
        blue, red = (b, a) if r.swap else (a, b)
        row = [labels[r.map], a, b, *pair_cells(r.record(), r.swap, blue, red)]
        # a crash's loss has no health: its combat cells are empty
        rows.append([*row, *[""] * (len(columns) - 1 - len(row)), r.failure or ""])
    atomic.write_csv(out, columns, rows)
    say(f"wrote {len(rows):,} matches to {out}")


def league_import(
    league: LeagueArgument,
    folder: Annotated[
        Path, typer.Argument(metavar="TOURNAMENT", help="A finished tournament's folder.")
    ],
) -> None:
    """Store a finished tournament's matches: its policies become entrants (matched by spec
    and fingerprint), each pairing's pairs on each map one block. The tournament must have
    been played on the league's maps with its seed and rules."""
    from arena_cli.base.console import say
    from arena_cli.league.imports import import_tournament

    store, settings = _open(league)
    with store:
        stored, skipped = import_tournament(store, settings, folder)
    say(
        f"imported {stored:,} matches from {folder}"
        + (f"; {skipped} block(s) already stored were left" if skipped else "")
    )


def _settings_rows(settings: Any) -> list[tuple[str, str]]:
    """A league's settings as a report lists them."""
    return [
        ("maps", ", ".join(settings.maps)),
        ("pairs a block", str(settings.pairs)),
        ("seed", str(settings.seed)),
        ("max steps", "each map's" if settings.max_steps is None else str(settings.max_steps)),
        ("observability", str(settings.observability)),
        *([("lidar", settings.lidar)] if settings.lidar else []),
        ("rules", settings.rules),
        ("bootstrap resamples", str(settings.bootstrap)),
    ]


def league_report(
    league: LeagueArgument,
    out: Annotated[Path, typer.Option("--out", help="The HTML file to write.")],
    overwrite: OverwriteOption = False,
) -> None:
    """Write one HTML page: the standings, each map's, the entrants with their fingerprints,
    and the rating history as entrants arrived (a PNG inside the page)."""
    from arena_cli.base import atomic
    from arena_cli.base.console import say
    from arena_cli.cli.outputs import check_outputs
    from arena_cli.league.tables import check_matches, history, league_table
    from arena_cli.output.report_pages import league_report_html

    check_outputs([("--out", out)], _league_file(league), overwrite=overwrite)
    store, settings = _open(league)
    with store:
        entrants = store.entrants()
        played = store.matches()
        finished = store.finished_times()
    check_matches(settings, entrants, played, store.shown)
    table = league_table(settings, entrants, played)
    points = history(settings, entrants, played, finished)
    by_map: dict[str, list[Any]] = {}
    for row in table.by_map:
        by_map.setdefault(row.map, []).append(row.standing)
    page = league_report_html(
        f"league {store.shown}",
        _settings_rows(settings),
        [
            (e.name, e.spec, e.fingerprint[:16], "active" if e.active else "retired")
            for e in entrants
        ],
        table.standings,
        list(by_map.items()),
        [(p.after or "now", p.matches, p.ratings) for p in points],
    )
    atomic.write_text(out, page)
    say(f"wrote {out}")
