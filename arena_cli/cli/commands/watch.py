"""`arena replay` and `arena report`: watch a match of a run; a run's or a tournament's page.

The commands read their folders through jobs/ (RunFolder validates a run folder: run.json,
matches.csv, trace.jsonl, a replay from the seed) and draw through output/. Heavy modules
(numpy, Pillow, matplotlib, the engine) are imported inside the functions, so that
`arena --help` stays fast.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from arena_cli.base.errors import RunDirError, UsageError
from arena_cli.cli.commands.options import OverwriteOption
from arena_cli.cli.outputs import check_outputs

if TYPE_CHECKING:
    from arena_cli.jobs.runfolder import Found, MatchIndex, RunFolder
    from arena_cli.output.replay_facts import ReplayMatch
    from arena_cli.world.arena import Arena

FIRST_LOSS, WORST = "first-loss", "worst"
FORMATS = (".gif", ".html")
GIF_MAX_FPS = 50  # browsers slow down GIF frames shorter than 20 ms (to 100 ms)


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("replay", short_help="Replay one match as a GIF or an HTML player.")(
        handled(replay_command)
    )
    app.command("report", short_help="Write an HTML report of a run or tournament.")(
        handled(report_command)
    )


def replay_command(
    run_dir: Annotated[
        Path, typer.Argument(help="A run folder (from arena run).", metavar="RUN_DIR")
    ],
    match: Annotated[
        str | None,
        typer.Option(
            "--match",
            help="ROUND:MATCH (e.g. 0:3), or MAP:ROUND:MATCH in a run over several maps (e.g. "
            "gen-4:0:3); first-loss: the first match blue failed (no 2 vs 1 for blue: red won "
            "or time ran out; under combat rules: not won); worst: the match blue failed that "
            "lasted longest (the longest match if blue never failed) [default: first-loss if "
            "blue failed any match, else the first match, 0:0].",
            metavar="[MAP:]ROUND:MATCH|worst|first-loss",
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="The file to write: .gif (animated) or .html (a player) "
            "[default: RUN_DIR/replay-[MAP-]ROUND-MATCH.gif].",
        ),
    ] = None,
    fps: Annotated[
        int, typer.Option(help="Frames (steps) a second; a GIF shows at most 50.", min=1, max=60)
    ] = 8,
    overwrite: OverwriteOption = False,
) -> None:
    """Replay one match of a run as an animated GIF or a self-contained HTML player.

    Positions come from trace.jsonl when the run has one; otherwise the match is played again
    from its seed with the run's settings, and must end as matches.csv says.
    """
    from arena_cli.base.console import say
    from arena_cli.jobs.results import outcome_words
    from arena_cli.jobs.runfolder import RunFolder
    from arena_cli.output.replay_facts import load_replay

    wanted = parse_match(match)
    if out is not None:
        check_out(out, FORMATS, "--out")
    if (out is None or out.suffix.lower() == ".gif") and fps > GIF_MAX_FPS:
        raise UsageError(
            f"--fps {fps}: a GIF shows at most {GIF_MAX_FPS} frames a second (browsers slow "
            f"faster ones down); give --fps {GIF_MAX_FPS} or less, or --out a .html player"
        )
    folder = RunFolder.open(run_dir)
    check_match_form(wanted, folder)
    index = folder.scan(wanted if isinstance(wanted, tuple) else None)
    found, why = choose(index, wanted, folder)
    rec = found.record
    on = f"{found.map}-" if found.map else ""
    default = folder.path / f"replay-{on}{rec.round}-{rec.match}.gif"
    path = out if out is not None else default
    # the default name is this command's own file in the folder: replaying again replaces it
    own = [("--out", path)] if out is None else []
    check_outputs([("--out", path)], overwrite=overwrite, own=own)
    arena = folder.arena(found.map)
    replay, replayed = load_replay(folder, found, arena)
    # said once the match is loaded: a command that fails prints its one error line only
    chosen = f", {why}" if why else ""
    where = f"{found.map} " if found.map else ""
    say(
        f"{where}round {rec.round} match {rec.match} (seed {rec.seed}){chosen}: "
        f"{outcome_words(rec.outcome)} after {rec.steps} steps"
    )
    if replayed:
        say(
            f"replayed from its seed: {folder.path} has no trace.jsonl (run with --trace to "
            "record positions); the replay ends as matches.csv says"
        )
    try:
        which = f"{where}round {rec.round} match {rec.match}"
        frames = write_replay(arena, replay, path, fps, which)
    except ValueError as exc:  # positions that do not fit the map: checked before, kept safe
        raise RunDirError(f"{folder.path}: {exc}") from None
    say(f"wrote {path} ({frames} frames at {fps} fps)")


def write_replay(arena: Arena, replay: ReplayMatch, path: Path, fps: int, which: str) -> int:
    """The GIF or the HTML player that `path` names; its number of frames."""
    if path.suffix.lower() == ".gif":
        from arena_cli.output.replay_gif import write_gif

        return write_gif(arena, replay, path, fps=fps).frames
    from arena_cli.output.replay_player import write_player_html

    title = f"{arena.spec.name}: {replay.blue} vs {replay.red}, {which}"
    write_player_html(arena, [replay], path, title=title, fps=fps)
    return replay.steps + 1


def report_command(
    folder: Annotated[
        Path,
        typer.Argument(help="A run folder or a tournament folder.", metavar="DIR"),
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="The page to write (.html) [default: DIR/report.html]."),
    ] = None,
    overwrite: OverwriteOption = False,
) -> None:
    """Write a self-contained HTML report of a run (tables, figures, replays) or a tournament
    (standings, crosstable heat map, pairings)."""
    from arena_cli.base.console import say
    from arena_cli.jobs.rundir import checked_folder, not_a_folder

    if out is not None:
        check_out(out, (".html",), "--out")
    folder = checked_folder(folder)
    path = out if out is not None else folder / "report.html"
    own = [("--out", path)] if out is None else []  # the folder's report, made again
    check_outputs([("--out", path)], overwrite=overwrite, own=own)
    if (folder / "run.json").is_file():
        from arena_cli.jobs.runfolder import RunFolder
        from arena_cli.output.report_models import run_report
        from arena_cli.output.report_pages import write_run_report

        run = RunFolder.open(folder)
        if run.several:
            raise UsageError(
                f"{folder} is a run over {len(run.settings.maps)} maps, and arena report draws "
                "a run on one map: its summary.csv has each map's rows and the pooled ones; "
                f"watch a match with arena replay {folder} --match MAP:ROUND:MATCH"
            )
        report = run_report(run)
        write_run_report(report, path)
        say(f"wrote {path} (run report, {len(report.replays)} replays)")
    elif (folder / "tournament.json").is_file():
        from arena_cli.output.report_models import tournament_report
        from arena_cli.output.report_pages import write_tournament_report

        report = tournament_report(folder)
        write_tournament_report(report, path)
        say(f"wrote {path} (tournament report of {len(report.standings)} policies)")
    else:
        raise RunDirError(not_a_folder(folder, "run or tournament"))


# -- the options -----------------------------------------------------------------------------


def parse_match(text: str | None) -> tuple[int, int] | tuple[str, int, int] | str | None:
    """(round, match), (map, round, match), "worst", "first-loss", or None (the default);
    UsageError if malformed."""
    if text is None:
        return None
    word = text.strip().lower()
    if word in (FIRST_LOSS, WORST):
        return word
    m = re.fullmatch(r"(?:([a-z0-9_@-]{1,80}):)?(\d{1,19}):(\d{1,19})", word)
    if m is None:
        shown = text if len(text) <= 40 else text[:40] + "…"
        raise UsageError(
            f"--match {shown!r}: give ROUND:MATCH (two numbers, e.g. 0:3), MAP:ROUND:MATCH in "
            "a run over several maps, worst or first-loss"
        )
    numbers = int(m.group(2)), int(m.group(3))
    return numbers if m.group(1) is None else (m.group(1), *numbers)


def check_match_form(wanted: tuple | str | None, folder: RunFolder) -> None:
    """A match named with its map in a run over several maps, without one on one map."""
    if not isinstance(wanted, tuple):
        return
    if folder.several and len(wanted) == 2:
        r, m = wanted
        raise UsageError(
            f"--match {r}:{m}: {folder.path} is a run over {len(folder.labels)} maps; name the "
            f"map too, MAP:ROUND:MATCH (e.g. {folder.labels[0]}:{r}:{m})"
        )
    if not folder.several and len(wanted) == 3:
        raise UsageError(
            f"--match {':'.join(map(str, wanted))}: {folder.path} is a run on one map; "
            "give ROUND:MATCH"
        )
    if folder.several and wanted[0] not in folder.labels:
        shown = ", ".join(folder.labels[:5]) + (", ..." if len(folder.labels) > 5 else "")
        raise UsageError(f"--match: {wanted[0]} is not a map of this run ({shown})")


def check_out(out: Path, suffixes: tuple[str, ...], option: str) -> None:
    """An output file name with a known suffix that is not a folder."""
    if out.suffix.lower() not in suffixes:
        names = " or ".join(f"something{s}" for s in suffixes)
        raise UsageError(f"{option} {out}: the format comes from the name; name it {names}")
    if out.is_dir():
        raise UsageError(f"{option} {out} is a folder; give a file name")


def choose(index: MatchIndex, wanted: tuple | str | None, folder: RunFolder) -> tuple[Found, str]:
    """(the row, why it was chosen: "" when named) for --match, or UsageError."""
    s = folder.settings
    if index.count == 0:
        raise RunDirError(f"{folder.path / 'matches.csv'} holds no finished match")
    if wanted is None:  # the default: the first loss if there is one, else the first match
        if index.first_blue_fail is not None:
            return index.first_blue_fail, "the first match blue failed"
        assert index.first is not None
        return index.first, "the first match (blue failed none)"
    if wanted == FIRST_LOSS:
        if index.first_blue_fail is None:
            raise UsageError(
                f"--match first-loss: blue failed none of the {index.count} matches in "
                f"{folder.path}; give --match ROUND:MATCH"
            )
        return index.first_blue_fail, "the first match blue failed"
    if wanted == WORST:
        if index.worst is not None:
            return index.worst, "the longest match blue failed"
        assert index.longest is not None
        return index.longest, "the longest match (blue failed none)"
    assert isinstance(wanted, tuple)
    if index.wanted is None:
        r, m = wanted[-2:]
        named = ":".join(map(str, wanted))
        if r >= s.rounds or m >= s.matches:
            plural = "s" if s.rounds > 1 else ""
            a_map = " a map" if folder.several else ""
            raise UsageError(
                f"--match {named}: no such match; the run has {s.rounds} round{plural} "
                f"(0-{s.rounds - 1}) of {s.matches} matches (0-{s.matches - 1}){a_map}"
            )
        raise UsageError(
            f"--match {named}: that match is not in {folder.path / 'matches.csv'} (the run "
            f"finished {index.count} of {s.total} matches)"
        )
    return index.wanted, ""
