"""`arena replay` and `arena report`: watch a match of a run; a run's or a tournament's page.

Everything in a run folder is read as untrusted: run.json's settings are validated as a
resume validates them, every matches.csv row is checked against the rules, and a trace line
must agree with its matches.csv row and follow the rules (legal moves, no 2 vs 1 before the
last step, the recorded outcome on it). A run without trace.jsonl is replayed from the seed
with fresh policies, and the replay must end as matches.csv says (outcome and steps), so a
policy that is not deterministic, or a checkpoint that changed, is caught instead of drawn.

Heavy modules (numpy, Pillow, matplotlib, the engine) are imported inside the functions, so
that `arena --help` stays fast.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from arena_cli.base.errors import ArenaError, RunDirError, UsageError
from arena_cli.cli.commands.options import OverwriteOption
from arena_cli.cli.outputs import check_outputs

if TYPE_CHECKING:
    from arena_cli.jobs.results import MatchRecord
    from arena_cli.jobs.settings import RunSettings
    from arena_cli.output.replay import ReplayMatch
    from arena_cli.world.arena import Arena

FIRST_LOSS, WORST = "first-loss", "worst"
FORMATS = (".gif", ".html")
GIF_MAX_FPS = 50  # browsers slow down GIF frames shorter than 20 ms (to 100 ms)
TABLE_LIMIT = 64 << 20  # summary.csv, standings.csv, pairings.csv: far above any real one
TRACE_LINE_LIMIT = 256 << 20  # one trace line: a 100,000-step match is about 4 MB


class ReplayMismatch(ArenaError):
    """A match replayed from its seed did not end as the run recorded it."""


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
            help="ROUND:MATCH (e.g. 0:3); first-loss: the first match blue failed (no 2 vs 1 "
            "for blue: red won or time ran out); worst: the match blue failed that lasted "
            "longest (the longest match if blue never failed) [default: first-loss if blue "
            "failed any match, else the first match, 0:0].",
            metavar="ROUND:MATCH|worst|first-loss",
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="The file to write: .gif (animated) or .html (a player) "
            "[default: RUN_DIR/replay-ROUND-MATCH.gif].",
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

    wanted = parse_match(match)
    if out is not None:
        check_out(out, FORMATS, "--out")
    if (out is None or out.suffix.lower() == ".gif") and fps > GIF_MAX_FPS:
        raise UsageError(
            f"--fps {fps}: a GIF shows at most {GIF_MAX_FPS} frames a second (browsers slow "
            f"faster ones down); give --fps {GIF_MAX_FPS} or less, or --out a .html player"
        )
    folder = RunFolder.open(run_dir)
    index = folder.scan(wanted if isinstance(wanted, tuple) else None)
    found, why = choose(index, wanted, folder)
    rec = found.record
    path = out if out is not None else folder.path / f"replay-{rec.round}-{rec.match}.gif"
    # the default name is this command's own file in the folder: replaying again replaces it
    own = [("--out", path)] if out is None else []
    check_outputs([("--out", path)], overwrite=overwrite, own=own)
    arena = folder.arena()
    replay, replayed = folder.load_match(found, arena)
    # said once the match is loaded: a command that fails prints its one error line only
    chosen = f", {why}" if why else ""
    say(
        f"round {rec.round} match {rec.match} (seed {rec.seed}){chosen}: "
        f"{outcome_words(rec.outcome)} after {rec.steps} steps"
    )
    if replayed:
        say(
            f"replayed from its seed: {folder.path} has no trace.jsonl (run with --trace to "
            "record positions); the replay ends as matches.csv says"
        )
    from arena_cli.output import replay as render

    try:
        if path.suffix.lower() == ".gif":
            info = render.write_gif(arena, replay, path, fps=fps)
            say(f"wrote {path} ({info.frames} frames at {fps} fps)")
        else:
            title = (
                f"{arena.spec.name}: {replay.blue} vs {replay.red}, round {rec.round} "
                f"match {rec.match}"
            )
            render.write_player_html(arena, [replay], path, title=title, fps=fps)
            say(f"wrote {path} ({replay.steps + 1} frames at {fps} fps)")
    except ValueError as exc:  # positions that do not fit the map: checked before, kept safe
        raise RunDirError(f"{folder.path}: {exc}") from None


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

    if out is not None:
        check_out(out, (".html",), "--out")
    folder = checked_folder(folder)
    path = out if out is not None else folder / "report.html"
    own = [("--out", path)] if out is None else []  # the folder's report, made again
    check_outputs([("--out", path)], overwrite=overwrite, own=own)
    if (folder / "run.json").is_file():
        from arena_cli.output.report import write_run_report

        report = run_report(RunFolder.open(folder))
        write_run_report(report, path)
        say(f"wrote {path} (run report, {len(report.replays)} replays)")
    elif (folder / "tournament.json").is_file():
        from arena_cli.output.report import write_tournament_report

        report = tournament_report(folder)
        write_tournament_report(report, path)
        say(f"wrote {path} (tournament report of {len(report.standings)} policies)")
    else:
        raise RunDirError(not_a_folder(folder, "run or tournament"))


# -- input checks -----------------------------------------------------------------------------


def parse_match(text: str | None) -> tuple[int, int] | str | None:
    """(round, match), "worst", "first-loss", or None (the default); UsageError if malformed."""
    if text is None:
        return None
    word = text.strip().lower()
    if word in (FIRST_LOSS, WORST):
        return word
    m = re.fullmatch(r"(\d{1,19}):(\d{1,19})", word)
    if m is None:
        shown = text if len(text) <= 40 else text[:40] + "…"
        raise UsageError(
            f"--match {shown!r}: give ROUND:MATCH (two numbers, e.g. 0:3), worst or first-loss"
        )
    return int(m.group(1)), int(m.group(2))


def check_out(out: Path, suffixes: tuple[str, ...], option: str) -> None:
    """An output file name with a known suffix that is not a folder."""
    if out.suffix.lower() not in suffixes:
        names = " or ".join(f"something{s}" for s in suffixes)
        raise UsageError(f"{option} {out}: the format comes from the name; name it {names}")
    if out.is_dir():
        raise UsageError(f"{option} {out} is a folder; give a file name")


def checked_folder(path: Path) -> Path:
    if not path.exists():
        raise UsageError(f"{path}: no such folder")
    if not path.is_dir():
        raise UsageError(f"{path} is not a folder")
    return path


def not_a_folder(path: Path, wanted: str) -> str:
    """Why `path` is not the kind of folder a command reads, naming what it is if known."""
    kinds = (("tournament.json", "tournament"), ("duel.json", "duel"), ("run.json", "run"))
    for name, kind in kinds:
        if (path / name).is_file():
            return f"{path} is a {kind} folder; this command reads a {wanted} folder"
    files = "run.json" if wanted == "run" else "run.json or tournament.json"
    return f"{path} is not a {wanted} folder (it holds no {files})"


def read_info(folder: Path, name: str) -> dict[str, Any]:
    from arena_cli.base.limits import MAX_FILE_BYTES
    from arena_cli.jobs.rundir import read_json

    data = read_json(folder / name, MAX_FILE_BYTES)
    if not isinstance(data, dict):
        raise RunDirError(f"{folder / name}: not a {name} that arena wrote")
    return data


def read_table(path: Path, columns: tuple[str, ...]) -> list[dict[str, str]]:
    """A small CSV that arena wrote, with a size limit; every listed column must be there."""
    if not path.is_file():
        raise RunDirError(f"{path} is missing: this folder's results were never written")
    try:
        with open(path, "rb") as handle:
            raw = handle.read(TABLE_LIMIT + 1)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > TABLE_LIMIT:
        raise RunDirError(f"{path}: over {TABLE_LIMIT:,} bytes, not a file arena wrote")
    try:
        # newline="": a quoted cell may hold a line break (str.splitlines would also split
        # at \x1c, \x85, \u2028 and the like)
        reader = csv.DictReader(io.StringIO(raw.decode("utf-8"), newline=""))
        rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise RunDirError(f"{path}: not a CSV file arena wrote ({type(exc).__name__})") from None
    missing = [c for c in columns if c not in (reader.fieldnames or [])]
    if missing:
        raise RunDirError(f"{path}: no column {missing[0]!r}; not a file arena wrote")
    for k, row in enumerate(rows, start=2):
        if None in row or any(v is None for v in row.values()):
            raise RunDirError(f"{path}, line {k}: not as many cells as columns")
    return rows


def outcome_words(outcome: str) -> str:
    return {"blue": "blue won", "red": "red won", "draw": "a draw", "timeout": "a timeout"}[outcome]


# -- a run folder -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Found:
    """A matches.csv row and its place among the data rows (0-based: its trace.jsonl line)."""

    index: int
    record: MatchRecord


@dataclass
class MatchIndex:
    """What one pass over matches.csv finds; every choice keeps the first in (round, match)
    order on a tie."""

    count: int = 0
    first: Found | None = None
    wanted: Found | None = None  # the --match ROUND:MATCH row
    first_blue_fail: Found | None = None
    first_red_fail: Found | None = None
    first_draw: Found | None = None
    worst: Found | None = None  # the match blue failed with the most steps
    longest: Found | None = None


@dataclass
class RunFolder:
    """A run folder's run.json, read and validated; matches.csv and trace.jsonl on demand."""

    path: Path
    info: dict[str, Any]
    settings: RunSettings
    _arena: Arena | None = field(default=None, repr=False)

    @classmethod
    def open(cls, path: Path) -> RunFolder:
        from arena_cli.jobs.settings import RunSettings

        checked_folder(path)
        if not (path / "run.json").is_file():
            raise RunDirError(not_a_folder(path, "run"))
        info = read_info(path, "run.json")
        where = str(path / "run.json")
        settings = RunSettings.from_json(info.get("settings"), where)
        if settings.max_steps is None:
            raise RunDirError(f"{where}: max_steps is not recorded; not a run.json arena wrote")
        return cls(path, info, settings)

    @property
    def cwd(self) -> Any:
        return self.info.get("cwd")

    @property
    def map_name(self) -> str:
        m = self.info.get("map")
        name = m.get("name") if isinstance(m, dict) else None
        return name if isinstance(name, str) and name else self.settings.map

    def arena(self) -> Arena:
        """The run's map, read again and checked against the sha256 that run.json records."""
        if self._arena is None:
            from arena_cli.engine.prepare import read_map_at
            from arena_cli.jobs.runner import working_directory

            where = self.path / "run.json"
            recorded = self.info.get("map")
            if not isinstance(recorded, dict) or not isinstance(recorded.get("sha256"), str):
                raise RunDirError(f"{where}: no record of the map it was played on")
            with working_directory(self.cwd):
                source = read_map_at(
                    str(recorded.get("source", "")), self.settings.map, self.settings.lidar
                )
            if source.sha256 != recorded["sha256"]:
                raise RunDirError(
                    f"map {source.source} changed since the run (its sha256 differs from "
                    f"{where}'s): the run's matches cannot be drawn on it"
                )
            self._arena = source.arena()
        return self._arena

    # -- matches.csv ----------------------------------------------------------------------------

    def records(self) -> Iterator[Found]:
        """Every matches.csv row, checked against the rules and the settings, in file order."""
        from arena_cli.jobs.results import MATCH_COLUMNS

        path = self.path / "matches.csv"
        if not path.is_file():
            raise RunDirError(f"{path} is missing: the run has written no results yet")
        s = self.settings
        assert s.max_steps is not None
        try:
            with open(path, encoding="utf-8", newline="") as handle:
                reader = csv.reader(handle)
                header = next(reader, None)
                if header is None or tuple(header) != MATCH_COLUMNS:
                    raise RunDirError(f"{path}: its header is not matches.csv's")
                last: tuple[int, int] | None = None
                for k, row in enumerate(reader):
                    line = f"{path}, line {k + 2}"
                    rec = _record(row, line, s.max_steps)
                    if rec.round >= s.rounds or rec.match >= s.matches:
                        raise RunDirError(
                            f"{line}: round {rec.round} match {rec.match} is not in this "
                            f"run of {s.rounds} x {s.matches} matches"
                        )
                    if last is not None and (rec.round, rec.match) <= last:
                        raise RunDirError(f"{line}: rows are not in (round, match) order")
                    last = (rec.round, rec.match)
                    yield Found(k, rec)
        except (UnicodeDecodeError, csv.Error) as exc:
            raise RunDirError(
                f"{path}: not a CSV file arena wrote ({type(exc).__name__})"
            ) from None
        except OSError as exc:
            raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None

    def scan(self, wanted: tuple[int, int] | None = None) -> MatchIndex:
        """One pass over matches.csv (constant memory, however long the run)."""
        index = MatchIndex()
        for found in self.records():
            rec = found.record
            index.count += 1
            index.first = index.first or found
            if (rec.round, rec.match) == wanted:
                index.wanted = found
            if not rec.blue_success:
                index.first_blue_fail = index.first_blue_fail or found
                if index.worst is None or rec.steps > index.worst.record.steps:
                    index.worst = found
            if not rec.red_success:
                index.first_red_fail = index.first_red_fail or found
            if rec.outcome == "draw":
                index.first_draw = index.first_draw or found
            if index.longest is None or rec.steps > index.longest.record.steps:
                index.longest = found
        return index

    # -- one match's positions --------------------------------------------------------------

    def load_match(self, found: Found, arena: Arena) -> tuple[ReplayMatch, bool]:
        """The match's positions: from trace.jsonl, or replayed from its seed (then True)."""
        from arena_cli.output.replay import ReplayMatch

        rec = found.record
        s = self.settings
        title = f"{self.map_name} · round {rec.round} · match {rec.match} · seed {rec.seed}"
        trace = self.path / "trace.jsonl"
        if trace.is_file():
            positions = self.traced(trace, found, arena)
            replayed = False
        else:
            positions = self.replay(found, arena)
            replayed = True
        return ReplayMatch(positions, rec.outcome, s.blue, s.red, title), replayed

    def traced(self, trace: Path, found: Found, arena: Arena) -> Any:
        """Positions from trace line `found.index` (the trace has a line per matches.csv row,
        in the same order), checked against the row and the rules."""
        import json

        from arena_cli.jobs.results import MatchRecord, RecordError

        rec = found.record
        line_no = found.index + 1
        where = f"{trace}, line {line_no}"
        raw = b""
        try:
            with open(trace, "rb") as handle:
                for _ in range(line_no):
                    raw = handle.readline(TRACE_LINE_LIMIT)
                    if raw and not raw.endswith(b"\n") and len(raw) >= TRACE_LINE_LIMIT:
                        raise RunDirError(f"{trace}: a line over {TRACE_LINE_LIMIT:,} bytes")
                    if not raw:
                        raise RunDirError(
                            f"{trace} ends before line {line_no}: it does not fit matches.csv"
                        )
        except OSError as exc:
            raise RunDirError(f"{trace}: cannot read ({exc.strerror})") from None
        try:
            entry = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise RunDirError(f"{where}: not valid JSON ({type(exc).__name__})") from None
        if not isinstance(entry, dict) or set(entry) != {
            "round",
            "match",
            "seed",
            "outcome",
            "positions",
        }:
            raise RunDirError(f"{where}: not a trace line arena wrote")
        if [entry["round"], entry["match"], entry["seed"], entry["outcome"]] != [
            rec.round,
            rec.match,
            rec.seed,
            rec.outcome,
        ]:
            raise RunDirError(
                f"{where} is not round {rec.round} match {rec.match} as matches.csv has it: "
                "the trace does not fit matches.csv"
            )
        data = {**rec.to_json(), "positions": entry["positions"]}
        try:
            checked = MatchRecord.from_json(data, rec.steps, arena.spec.walls)
        except RecordError as exc:
            raise RunDirError(f"{where}: {exc}") from None
        positions = _as_positions(checked.positions)
        problem = rules_problem(arena, positions, rec.outcome)
        if problem:
            raise RunDirError(f"{where}: these positions break the rules ({problem})")
        return positions

    def replay(self, found: Found, arena: Arena) -> Any:
        """Play the match again from its seed with fresh policies; it must end as recorded."""
        from arena_cli.base.codes import Outcome
        from arena_cli.base.errors import PolicyFailure
        from arena_cli.base.seeds import match_seed
        from arena_cli.engine.lockstep import PolicyCrash, play_batch
        from arena_cli.engine.registry import describe_policy, make_policy
        from arena_cli.jobs.runner import working_directory

        rec, s = found.record, self.settings
        if rec.seed != match_seed(s.seed, rec.round, rec.match):
            raise RunDirError(
                f"{self.path / 'matches.csv'}: the seed of round {rec.round} match "
                f"{rec.match} is not this run's (the file was edited): cannot replay it"
            )
        timeout = self.policy_timeout()
        with working_directory(self.cwd):  # a relative checkpoint path means what it meant
            policies = {team: make_policy(spec, timeout) for team, spec in self.specs()}
            for team, spec in self.specs():
                self.check_pinned(team, describe_policy(spec, policies[team], timeout))
            try:
                result = play_batch(
                    arena,
                    policies["blue"],
                    policies["red"],
                    [rec.seed],
                    observability=s.observability,
                    max_steps=s.max_steps,
                    trace=True,
                    timeout=timeout,
                )
            except PolicyCrash as crash:
                spec = s.blue if crash.team == "blue" else s.red
                raise PolicyFailure(
                    f"policy {spec} ({crash.team}) {crash.detail} while replaying round "
                    f"{rec.round} match {rec.match} from its seed"
                ) from None
        outcome, steps = Outcome(int(result.outcome[0])).label, int(result.steps[0])
        if (outcome, steps) != (rec.outcome, rec.steps):
            raise ReplayMismatch(
                f"round {rec.round} match {rec.match} replayed from its seed ends in "
                f"{outcome_words(outcome)} after {steps} steps, but matches.csv records "
                f"{outcome_words(rec.outcome)} after {rec.steps}: a policy is not "
                "deterministic or changed since the run (run with --trace to record positions)"
            )
        return result.positions(arena, 0)

    def specs(self) -> list[tuple[str, str]]:
        return [("blue", self.settings.blue), ("red", self.settings.red)]

    def policy_timeout(self) -> float:
        from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S, MAX_POLICY_TIMEOUT_S

        execution = self.info.get("execution")
        t = execution.get("policy_timeout") if isinstance(execution, dict) else None
        ok = isinstance(t, int | float) and not isinstance(t, bool)
        return float(t) if ok and 0 < t <= MAX_POLICY_TIMEOUT_S else DEFAULT_POLICY_TIMEOUT_S

    def check_pinned(self, team: str, now: dict[str, Any]) -> None:
        """A checkpoint whose sha256 differs from run.json's cannot replay the run's matches."""
        policies = self.info.get("policies")
        then = policies.get(team) if isinstance(policies, dict) else None
        before = then.get("sha256") if isinstance(then, dict) else None
        if isinstance(before, str) and now.get("sha256") != before:
            raise RunDirError(
                f"the {team} checkpoint {now.get('spec')} changed since the run (its sha256 "
                f"differs from {self.path / 'run.json'}'s): its matches cannot be replayed"
            )


def _record(row: list[str], line: str, max_steps: int) -> MatchRecord:
    """A matches.csv row as a MatchRecord, or RunDirError naming the line."""
    from arena_cli.jobs.results import MatchRecord, RecordError

    if len(row) != 7:
        raise RunDirError(f"{line}: {len(row)} cells, matches.csv has 7")
    numbers = {}
    for key, text in zip(("round", "match", "seed"), row[:3], strict=True):
        numbers[key] = _natural(text, line, key)
    flags = []
    for key, text in zip(("blue_success", "red_success"), row[5:], strict=True):
        if text not in ("0", "1"):
            raise RunDirError(f"{line}: {key} is not 0 or 1")
        flags.append(text == "1")
    data = {
        **numbers,
        "outcome": row[3],
        "steps": _natural(row[4], line, "steps"),
        "blue_success": flags[0],
        "red_success": flags[1],
    }
    try:
        return MatchRecord.from_json(data, max_steps)
    except RecordError as exc:
        raise RunDirError(f"{line}: {exc}") from None


def _natural(text: str, line: str, key: str) -> int:
    if not re.fullmatch(r"\d{1,19}", text):
        shown = text if len(text) <= 30 else text[:30] + "…"
        raise RunDirError(f"{line}: {key} {shown!r} is not a non-negative integer")
    return int(text)


def _as_positions(positions: Any) -> Any:
    import numpy as np

    return np.asarray(positions, dtype=np.int64)


def rules_problem(arena: Arena, positions: Any, outcome: str) -> str | None:
    """What is wrong with a traced match, or None: every move one cell or none, no 2 vs 1
    before the last step, and on the last step the recorded outcome."""
    import numpy as np

    from arena_cli.engine.lockstep import two_vs_one

    moves = np.abs(np.diff(positions, axis=0)).sum(axis=2)
    if (moves > 1).any():
        t, robot = (int(v) for v in np.argwhere(moves > 1)[0])
        return f"robot {robot + 1} jumps more than one cell at step {t + 1}"
    blue, red = two_vs_one(arena.attack, arena.ids(positions))
    early = np.flatnonzero((blue | red)[:-1])
    if len(early):  # a match ends at its first 2 vs 1
        return f"a 2 vs 1 at step {int(early[0])}, before the match ended"
    final = {(True, False): "blue", (False, True): "red", (True, True): "draw"}.get(
        (bool(blue[-1]), bool(red[-1])), "timeout"
    )
    if final != outcome:
        return f"the last step shows {outcome_words(final)}, not {outcome_words(outcome)}"
    return None


def choose(
    index: MatchIndex, wanted: tuple[int, int] | str | None, folder: RunFolder
) -> tuple[Found, str]:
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
        r, m = wanted
        if r >= s.rounds or m >= s.matches:
            plural = "s" if s.rounds > 1 else ""
            raise UsageError(
                f"--match {r}:{m}: no such match; the run has {s.rounds} round{plural} "
                f"(0-{s.rounds - 1}) of {s.matches} matches (0-{s.matches - 1})"
            )
        raise UsageError(
            f"--match {r}:{m}: that match is not in {folder.path / 'matches.csv'} (the run "
            f"finished {index.count} of {s.total} matches)"
        )
    return index.wanted, ""


# -- reports ------------------------------------------------------------------------------------


def run_report(folder: RunFolder) -> Any:
    """The RunReport of a run folder: its settings, summary.csv and replays of the first
    failure of each team (and the first draw); a replay that cannot be made is left out with
    a warning and a note on the page."""
    import warnings

    from arena_cli.base.errors import ArenaWarning
    from arena_cli.output.report import SUMMARY_HEADER, ReplayPick, RoundSummary, RunInfo, RunReport

    s = folder.settings
    # run.json's own numbers are untrusted: the report shows the validated settings
    info = RunInfo.from_run_json({**folder.info, "settings": s.to_json(), "base_seed": s.seed})
    summary_path = folder.path / "summary.csv"
    summary = []
    for k, row in enumerate(read_table(summary_path, SUMMARY_HEADER), start=2):
        summary.append(_summary_row(row, f"{summary_path}, line {k}", RoundSummary))
    # the same picks as report.pick_replays (the first failure of each team, then the first
    # draw; one player for one match under both headings), found in one pass over the rows
    index = folder.scan()
    wanted = {}
    for label, found in (
        ("first match blue failed", index.first_blue_fail),
        ("first match red failed", index.first_red_fail),
        ("first draw", index.first_draw),
    ):
        if found is not None:
            wanted.setdefault(found.index, (found, []))[1].append(label)
    notes: list[str] = []
    picks, arena, replayed = [], None, 0
    if wanted:
        try:
            arena = folder.arena()
        except ArenaError as exc:
            notes.append(f"No replays: {exc}.")
            warnings.warn(f"the report has no replays: {exc}", ArenaWarning, stacklevel=1)
    for k in wanted if arena is not None else []:  # in label order, as pick_replays
        found, labels = wanted[k]
        rec = found.record
        try:
            match, again = folder.load_match(found, arena)
        except ArenaError as exc:
            notes.append(f"Round {rec.round} match {rec.match} is not shown: {exc}.")
            warnings.warn(
                f"round {rec.round} match {rec.match} is left out of the report: {exc}",
                ArenaWarning,
                stacklevel=1,
            )
            continue
        label = "; ".join([labels[0], *(x.removeprefix("first ") for x in labels[1:])])
        picks.append(ReplayPick(label, match))
        replayed += again
    if replayed:
        notes.insert(
            0,
            "This run has no trace.jsonl: the matches below were played again from their seeds "
            "with the run's settings, and each ends as matches.csv records it.",
        )
    return RunReport(info, summary, picks, arena, replay_notes=notes)


def _summary_row(row: dict[str, str], where: str, kind: Any) -> Any:
    import math

    try:
        got = kind.from_row(row)
    except (KeyError, ValueError, TypeError):
        raise RunDirError(f"{where}: not a summary row arena wrote") from None
    rates = [
        got.blue_success_rate,
        got.red_success_rate,
        got.blue_ci_low,
        got.blue_ci_high,
        got.red_ci_low,
        got.red_ci_high,
    ]
    counts = [got.matches, got.draws, got.timeouts]
    if not all(math.isfinite(r) and 0 <= r <= 1 for r in rates) or min(counts) < 0:
        raise RunDirError(f"{where}: rates must be fractions 0-1 and counts not negative")
    if not math.isfinite(got.mean_steps) or got.mean_steps < 0:
        raise RunDirError(f"{where}: mean_steps must be a number of steps")
    return got


def tournament_report(folder: Path) -> Any:
    """The TournamentReport of a tournament folder: standings.csv and pairings.csv (whose
    scores are points; report.Pairing.from_row turns them into fractions)."""
    import math

    from arena_cli.jobs.tournament import TournamentSettings
    from arena_cli.output.report import (
        PAIRINGS_HEADER,
        STANDINGS_HEADER,
        Pairing,
        Standing,
        TournamentReport,
    )

    where = str(folder / "tournament.json")
    info = read_info(folder, "tournament.json")
    s = TournamentSettings.from_json(info.get("settings"), where)
    standings, pairings = [], []
    for name, header, kind, rows in (
        ("standings.csv", STANDINGS_HEADER, Standing, standings),
        ("pairings.csv", PAIRINGS_HEADER, Pairing, pairings),
    ):
        path = folder / name
        for k, row in enumerate(read_table(path, header), start=2):
            try:
                got = kind.from_row(row)
            except (KeyError, ValueError, TypeError):
                raise RunDirError(f"{path}, line {k}: not a row arena wrote") from None
            values = [v for v in vars(got).values() if isinstance(v, float)]
            if not all(math.isfinite(v) for v in values):
                raise RunDirError(f"{path}, line {k}: a number that is not finite")
            rows.append(got)
    known = set(s.specs)
    names = [x.policy for x in standings] + [p for q in pairings for p in (q.a, q.b)]
    stranger = next((n for n in names if n not in known), None)
    if stranger is not None:
        raise RunDirError(f"{folder}: policy {stranger!r} is not one of {where}'s specs")
    rows = [
        ("format", s.format.value),
        ("policies", ", ".join(s.specs)),
        ("maps", ", ".join(s.maps)),
        ("colour-swapped pairs per pairing and map", str(s.pairs)),
        ("base seed", str(s.seed)),
        ("max steps", "each map's" if s.max_steps is None else str(s.max_steps)),
        ("observability", s.observability.value),
        *([("lidar settings", s.lidar)] if s.lidar else []),
        ("bootstrap resamples", str(s.bootstrap)),
    ]
    for key in ("status", "matches_done", "arena_version", "started_utc", "finished_utc"):
        if info.get(key) not in (None, ""):
            rows.append((key.replace("_", " "), str(info[key])[:200]))
    title = f"arena tournament: {len(s.specs)} policies on {', '.join(s.maps)}"
    return TournamentReport(standings, pairings, settings=rows, title=title)
