"""Match records, round summaries, and the files a run writes (docs/rules.md "Files"):
matches.csv, summary.csv and trace.jsonl, with the readers of each beside its writer.

Output files are written by streaming: records arrive chunk by chunk, in plan order, and are
never all held in memory, however long the run. They are read back the same way (a row or a
trace line at a time), and as untrusted: every field is checked against the rules.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena_cli.base import atomic
from arena_cli.base.codes import FIRST_2V1_LABELS, OUTCOME_LABELS, ROBOTS
from arena_cli.base.errors import RunDirError
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.jobs.files import read_table
from arena_cli.stats.intervals import wilson

if TYPE_CHECKING:
    import numpy as np

MATCH_COLUMNS = ("round", "match", "seed", "outcome", "steps", "blue_success", "red_success")
SUITE_MATCH_COLUMNS = ("map", *MATCH_COLUMNS)  # a run over several maps: the map first
SUMMARY_COLUMNS = (
    "round",
    "matches",
    "blue_success_rate",
    "red_success_rate",
    "draws",
    "timeouts",
    "blue_ci_low",
    "blue_ci_high",
    "red_ci_low",
    "red_ci_high",
    "blue_successes",
    "red_successes",
    "blue_wins",
    "red_wins",
    "mean_steps",
)
RECORD_KEYS = ("round", "match", "seed", "outcome", "steps", "blue_success", "red_success")
# under combat rules a match also records each robot's health at the end and the first 2 vs 1
HEALTH_COLUMNS = tuple(f"{robot}_health" for robot in ROBOTS)
COMBAT_COLUMNS = (*HEALTH_COLUMNS, "first_2v1", "first_2v1_step")
COMBAT_KEYS = ("health", "first_2v1", "first_2v1_step")
TRACE_KEYS = ("round", "match", "seed", "outcome", "positions")  # a trace.jsonl line's


def match_columns(rules: Rules = STAG_HUNT) -> tuple[str, ...]:
    """matches.csv's columns under these rules (combat adds health and the first 2 vs 1)."""
    return (*MATCH_COLUMNS, *COMBAT_COLUMNS) if rules.combat else MATCH_COLUMNS


def trace_keys(rules: Rules = STAG_HUNT) -> tuple[str, ...]:
    """A trace.jsonl line's keys (combat adds each step's health)."""
    return (*TRACE_KEYS, "healths") if rules.combat else TRACE_KEYS


TRACE_LINE_LIMIT = 256 << 20  # one trace line: a 100,000-step match is about 4 MB
OUTCOME_WORDS = {"blue": "blue won", "red": "red won", "draw": "a draw", "timeout": "a timeout"}


def longest(rows: Iterable[tuple[str, str]]) -> dict[str, int]:
    """Each map's most steps among (map label, steps text) rows: a timeout lasts its map's
    max_steps, so where the map itself is not read, the longest match stands in for that
    (and every timeout must have lasted it); text that is not a count is left out here."""
    out: dict[str, int] = {}
    for label, text in rows:
        if text.isdigit():
            out[label] = max(out.get(label, 0), int(text))
    return out


def outcome_words(outcome: str) -> str:
    """An outcome as a sentence says it: "blue won", "a draw"."""
    return OUTCOME_WORDS[outcome]


class RecordError(ValueError):
    """A match record read back from a file that is not one arena could have written."""


@dataclass(frozen=True)
class MatchRecord:
    round: int
    match: int
    seed: int
    outcome: str  # blue | red | draw | timeout
    steps: int
    blue_success: bool  # stag-hunt: had 2 vs 1 at the end; combat: won
    red_success: bool
    positions: list | None = None  # [[[x, y] x 4] x (steps + 1)] when traced
    # combat rules: each robot's health at the end, which team made the first 2 vs 1
    # (FIRST_2V1_LABELS) and at which step (0: none), and with a trace each step's health
    health: list[int] | None = None
    first_2v1: str | None = None
    first_2v1_step: int | None = None
    healths: list | None = None  # [[h x 4] x (steps + 1)] when traced

    @property
    def combat(self) -> bool:
        return self.health is not None

    def row(self) -> list[Any]:
        row = [
            self.round,
            self.match,
            self.seed,
            self.outcome,
            self.steps,
            int(self.blue_success),
            int(self.red_success),
        ]
        return row + self.combat_cells()

    def combat_cells(self) -> list[Any]:
        """The cells of COMBAT_COLUMNS (none under stag-hunt)."""
        if not self.combat:
            return []
        return [*self.health, self.first_2v1, self.first_2v1_step]

    @classmethod
    def from_row(cls, row: Sequence[str], max_steps: int, rules: Rules = STAG_HUNT) -> MatchRecord:
        """A matches.csv row read back, checked as from_json checks it; RecordError if not."""
        columns = match_columns(rules)
        if len(row) != len(columns):
            raise RecordError(f"{len(row)} fields, matches.csv has {len(columns)}")
        numbers = {}
        for key, text in zip(("round", "match", "seed"), row[:3], strict=True):
            numbers[key] = _natural(text, key)
        flags = []
        for key, text in zip(("blue_success", "red_success"), row[5:7], strict=True):
            if text not in ("0", "1"):
                raise RecordError(f"{key} is not 0 or 1")
            flags.append(text == "1")
        data = {
            **numbers,
            "outcome": row[3],
            "steps": _natural(row[4], "steps"),
            "blue_success": flags[0],
            "red_success": flags[1],
        }
        if rules.combat:
            data.update(parse_combat_cells(dict(zip(COMBAT_COLUMNS, row[7:], strict=True))))
        return cls.from_json(data, max_steps, rules=rules)

    def to_json(self) -> dict[str, Any]:
        data = {k: getattr(self, k) for k in RECORD_KEYS}
        if self.combat:
            data.update({k: getattr(self, k) for k in COMBAT_KEYS})
        if self.positions is not None:
            data["positions"] = self.positions
        if self.healths is not None:
            data["healths"] = self.healths
        return data

    @classmethod
    def from_json(
        cls, data: Any, max_steps: int, walls: Any = None, rules: Rules = STAG_HUNT
    ) -> MatchRecord:
        """A record read back, checked field by field against the rules; RecordError if not.

        `walls` (H, W): positions are expected (a traced run) and must lie on free cells.
        """
        if not isinstance(data, dict):
            raise RecordError("a record is not a mapping")
        keys = {*RECORD_KEYS, *(COMBAT_KEYS if rules.combat else ())}
        extra = set(data) - keys - {"positions", "healths"}
        if (
            extra
            or any(k not in data for k in keys)
            or ("healths" in data) != (rules.combat and "positions" in data)
        ):
            raise RecordError("a record's keys are not those of a match")
        for key in ("round", "match", "seed", "steps"):
            if type(data[key]) is not int or data[key] < 0:
                raise RecordError(f"{key} is not a non-negative integer")
        for key in ("blue_success", "red_success"):
            if type(data[key]) is not bool:
                raise RecordError(f"{key} is not true or false")
        outcome, steps = data["outcome"], data["steps"]
        if outcome not in OUTCOME_LABELS:
            raise RecordError(f"unknown outcome {outcome!r}")
        if not 1 <= steps <= max_steps:
            raise RecordError(f"{steps} steps do not fit a match of at most {max_steps}")
        if rules.combat:
            check_combat(data, max_steps, rules)
            expect = (outcome == "blue", outcome == "red")
        else:
            if outcome == "timeout" and steps != max_steps:
                raise RecordError("a timeout ends at max_steps")
            expect = (outcome in ("blue", "draw"), outcome in ("red", "draw"))
        if (data["blue_success"], data["red_success"]) != expect:
            raise RecordError(f"the successes do not fit the outcome {outcome}")
        positions = data.get("positions")
        if (positions is None) != (walls is None):
            raise RecordError(
                "positions are missing" if walls is not None else "unexpected positions"
            )
        if positions is not None:
            _check_positions(positions, steps, walls)
            if rules.combat:
                _check_healths(data["healths"], data["health"], steps, rules)
        return cls(**data)


def check_combat(data: dict[str, Any], max_steps: int | None, rules: Rules) -> None:
    """A combat record's health and first 2 vs 1 fit each other, the outcome and the rules
    (`max_steps` None: a match's own is not known, and one decided on health is not checked
    to have lasted it)."""
    health, outcome, steps = data["health"], data["outcome"], data["steps"]
    if (
        not isinstance(health, list)
        or len(health) != len(ROBOTS)
        or not all(type(h) is int and 0 <= h <= rules.health for h in health)
    ):
        raise RecordError(f"health is not four numbers from 0 to {rules.health}")
    if any(h and (rules.health - h) % rules.damage for h in health):
        # a robot in has lost a whole number of hits (only the last one may overshoot 0)
        raise RecordError(
            f"health {health} is not {rules.health} less whole hits of {rules.damage}"
        )
    first, at = data["first_2v1"], data["first_2v1_step"]
    if first not in FIRST_2V1_LABELS:
        raise RecordError(
            f"first_2v1 {str(first)[:20]!r} is not one of {', '.join(FIRST_2V1_LABELS)}"
        )
    if type(at) is not int or not (at == 0 if first == "none" else 1 <= at <= steps):
        raise RecordError("first_2v1_step does not fit first_2v1 and the steps")
    if outcome == "timeout":
        raise RecordError("under combat rules a match is won, lost or drawn, never a timeout")
    out = health[0] == health[1] == 0 or health[2] == health[3] == 0
    if not out and max_steps is not None and steps != max_steps:
        raise RecordError("a combat match ends when a team is out or at max_steps")
    from arena_cli.engine.combat import verdict_of

    if outcome != verdict_of(health).label:
        raise RecordError(f"the outcome {outcome} does not fit the health {health}")


def _check_healths(healths: Any, health: list[int], steps: int, rules: Rules) -> None:
    """A traced combat match's health, step by step: full at the spawn, never rising, and
    the last row the record's health."""
    import numpy as np

    try:
        h = np.asarray(healths)
    except (ValueError, TypeError):
        raise RecordError("healths are not a table of numbers") from None
    if h.shape != (steps + 1, len(ROBOTS)) or h.dtype.kind not in "iu":
        raise RecordError("healths do not have steps + 1 rows of 4 numbers")
    if (h[0] != rules.health).any() or (np.diff(h, axis=0) > 0).any() or h.min() < 0:
        raise RecordError("healths must start full and never rise")
    if h[-1].tolist() != health:
        raise RecordError("the last healths are not the match's health")


def parse_combat_cells(cells: Mapping[str, str]) -> dict[str, Any]:
    """A row's COMBAT_COLUMNS as a record's fields (health, first_2v1, first_2v1_step);
    RecordError if a number is not one. (from_json checks they fit the rules.)"""
    return {
        "health": [_natural(cells[k], k) for k in HEALTH_COLUMNS],
        "first_2v1": cells["first_2v1"],
        "first_2v1_step": _natural(cells["first_2v1_step"], "first_2v1_step"),
    }


def _natural(text: str, key: str) -> int:
    if not re.fullmatch(r"\d{1,19}", text):
        shown = text if len(text) <= 30 else text[:30] + "…"
        raise RecordError(f"{key} {shown!r} is not a non-negative integer")
    return int(text)


def _check_positions(positions: Any, steps: int, walls: Any) -> None:
    import numpy as np

    try:
        pos = np.asarray(positions)
    except (ValueError, TypeError):
        raise RecordError("positions are not a grid of cells") from None
    if pos.shape != (steps + 1, len(ROBOTS), 2) or pos.dtype.kind not in "iu":
        raise RecordError("positions do not have steps + 1 rows of 4 cells")
    h, w = walls.shape
    if pos.size and (pos.min() < 0 or (pos[..., 0] >= w).any() or (pos[..., 1] >= h).any()):
        raise RecordError("positions leave the map")
    if walls[pos[..., 1], pos[..., 0]].any():
        raise RecordError("positions stand on a wall")


@dataclass
class SummaryRow:
    round: int | str  # a round index, or "all" for the pooled row
    matches: int = 0
    blue_successes: int = 0
    red_successes: int = 0
    blue_wins: int = 0
    red_wins: int = 0
    draws: int = 0
    timeouts: int = 0
    total_steps: int = field(default=0, repr=False)
    map: str | None = None  # a run over several maps: the row's map label, or "all"

    def add(self, r: MatchRecord) -> None:
        self.matches += 1
        self.blue_successes += r.blue_success
        self.red_successes += r.red_success
        self.blue_wins += r.outcome == "blue"
        self.red_wins += r.outcome == "red"
        self.draws += r.outcome == "draw"
        self.timeouts += r.outcome == "timeout"
        self.total_steps += r.steps

    @property
    def mean_steps(self) -> float:
        return self.total_steps / self.matches if self.matches else 0.0

    @property
    def blue_rate(self) -> float:
        return self.blue_successes / self.matches if self.matches else 0.0

    @property
    def red_rate(self) -> float:
        return self.red_successes / self.matches if self.matches else 0.0

    @property
    def blue_ci(self) -> tuple[float, float]:
        return wilson(self.blue_successes, self.matches)

    @property
    def red_ci(self) -> tuple[float, float]:
        return wilson(self.red_successes, self.matches)

    def record(self) -> dict[str, Any]:
        """summary.csv's row by column name, with numbers as numbers (for --format json)."""
        record = {
            k: (float(v) if isinstance(v, str) and k != "round" else v)
            for k, v in zip(SUMMARY_COLUMNS, self.row(), strict=True)
        }
        return record if self.map is None else {"map": self.map, **record}

    def row(self) -> list[Any]:
        f = _fmt
        return [
            self.round,
            self.matches,
            f(self.blue_rate),
            f(self.red_rate),
            self.draws,
            self.timeouts,
            f(self.blue_ci[0]),
            f(self.blue_ci[1]),
            f(self.red_ci[0]),
            f(self.red_ci[1]),
            self.blue_successes,
            self.red_successes,
            self.blue_wins,
            self.red_wins,
            f(self.mean_steps),
        ]


def _fmt(x: float) -> str:
    return f"{x:.6f}"


def write_outputs(
    out: Path, chunks: Iterable[Sequence[MatchRecord]], trace: bool, rules: Rules = STAG_HUNT
) -> list[SummaryRow]:
    """matches.csv, summary.csv and (with trace) trace.jsonl, streamed and written atomically.

    `chunks` must come in (round, match) order, as a run's plan orders them.
    """
    keys = trace_keys(rules)
    rounds: dict[int, SummaryRow] = {}
    pooled = SummaryRow("all")
    with (
        atomic.open_text(out / "matches.csv") as matches,
        atomic.open_text(out / "trace.jsonl") if trace else Nowhere() as traces,
    ):
        writer = csv.writer(matches, lineterminator="\n")
        writer.writerow(match_columns(rules))
        for records in chunks:
            for r in sorted(records, key=lambda r: (r.round, r.match)):
                writer.writerow(r.row())
                rounds.setdefault(r.round, SummaryRow(r.round)).add(r)
                pooled.add(r)
                if trace:
                    entry = {k: getattr(r, k) for k in keys}
                    traces.write(json.dumps(entry, separators=(",", ":")) + "\n")
    summary = [rounds[k] for k in sorted(rounds)] + [pooled]
    atomic.write_csv(out / "summary.csv", SUMMARY_COLUMNS, (s.row() for s in summary))
    return summary


class Nowhere:
    """A file that keeps nothing: what a run without --trace writes its trace to."""

    def __enter__(self) -> Nowhere:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def write(self, text: str) -> None:
        pass


# -- reading the files back ----------------------------------------------------------------------


def read_matches(
    path: Path,
    max_steps: int,
    rounds: int,
    matches: int,
    maps: Sequence[str] = (),
    rules: Rules = STAG_HUNT,
) -> Iterator[tuple[int, str, MatchRecord]]:
    """Every matches.csv row of a run of `rounds` x `matches` (on each of `maps`, the labels of
    a run over several maps in play order, whose rows have the map first), with its place among
    the data rows (0-based: its trace.jsonl line) and its map ("" on one map), in file order;
    each checked against the rules, and all in (round, match) order, or (map, round, match),
    as the writers write them. RunDirError names the line."""
    if not path.is_file():
        raise RunDirError(f"{path} is missing: the run has written no results yet")
    columns = ("map", *match_columns(rules)) if maps else match_columns(rules)
    place = {label: k for k, label in enumerate(maps)}
    try:
        with open(path, encoding="utf-8", newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None or tuple(header) != columns:
                what = "that of a run over several maps" if maps else "matches.csv's"
                if header and header[0].startswith("\ufeff"):
                    what += " (it starts with a byte-order mark, which arena never writes: was "
                    what += "the file saved again by another program?)"
                raise RunDirError(f"{path}: its header is not {what}")
            last: tuple[int, ...] | None = None
            for k, row in enumerate(reader):
                line = f"{path}, line {k + 2}"
                label = _row_map(row, place, line, len(columns)) if maps else ""
                try:
                    rec = MatchRecord.from_row(row[1:] if maps else row, max_steps, rules)
                except RecordError as exc:
                    raise RunDirError(f"{line}: {exc}") from None
                if rec.round >= rounds or rec.match >= matches:
                    raise RunDirError(
                        f"{line}: round {rec.round} match {rec.match} is not in this "
                        f"run of {rounds} x {matches} matches" + (" a map" if maps else "")
                    )
                at = (*([place[label]] if maps else []), rec.round, rec.match)
                if last is not None and at <= last:
                    order = "(map, round, match)" if maps else "(round, match)"
                    raise RunDirError(f"{line}: rows are not in {order} order")
                last = at
                yield k, label, rec
    except (UnicodeDecodeError, csv.Error) as exc:
        raise RunDirError(f"{path}: not a CSV file arena wrote ({type(exc).__name__})") from None
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None


def _row_map(row: list[str], place: Mapping[str, int], line: str, width: int) -> str:
    """A row's map, its first cell, checked: one of this run's, and the row of the right size
    (`width` cells)."""
    if not row:
        raise RunDirError(f"{line}: an empty row; arena writes none")
    if len(row) != width:
        hint = ": is its map, the first column, missing?" if len(row) == width - 1 else ""
        raise RunDirError(
            f"{line}: {len(row)} cells, not the {width} of a run over "
            f"several maps ({', '.join(SUITE_MATCH_COLUMNS[:3])}, ...){hint}"
        )
    if not row[0]:
        raise RunDirError(f"{line}: no map in the first column")
    if row[0] not in place:
        names = list(place)
        shown = ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")
        raise RunDirError(f"{line}: map {row[0][:40]!r} is not one of this run's ({shown})")
    return row[0]


def read_trace(
    path: Path,
    index: int,
    record: MatchRecord,
    walls: np.ndarray,
    map: str | None = None,
    rules: Rules = STAG_HUNT,
) -> MatchRecord:
    """`record` with its positions (and under combat its healths) from trace.jsonl's line
    `index + 1` (the trace has a line per matches.csv row, in the same order), which must be
    `record`'s match (on `map`, in a run over several maps) and stand on the free cells of a
    map with these `walls`. Reads up to that line only; RunDirError if not."""
    line_no = index + 1
    where = f"{path}, line {line_no}"
    entry = _trace_line(path, line_no)
    keys = {*trace_keys(rules), *(["map"] if map is not None else [])}
    if not isinstance(entry, dict) or set(entry) != keys:
        raise RunDirError(f"{where}: not a trace line arena wrote")
    if map is not None and entry["map"] != map:
        raise RunDirError(f"{where} is not a match on {map}: the trace does not fit matches.csv")
    if [entry["round"], entry["match"], entry["seed"], entry["outcome"]] != [
        record.round,
        record.match,
        record.seed,
        record.outcome,
    ]:
        raise RunDirError(
            f"{where} is not round {record.round} match {record.match} as matches.csv has it: "
            "the trace does not fit matches.csv"
        )
    data = {**record.to_json(), "positions": entry["positions"]}
    if rules.combat:
        data["healths"] = entry["healths"]
    try:
        # a timeout in the file ends at its own steps: record.steps is its max_steps here
        return MatchRecord.from_json(data, record.steps, walls, rules)
    except RecordError as exc:
        raise RunDirError(f"{where}: {exc}") from None


def _trace_line(path: Path, line_no: int) -> Any:
    """Line `line_no` (1-based) of trace.jsonl, parsed; every line before it is skipped."""
    raw = b""
    try:
        with open(path, "rb") as handle:
            for _ in range(line_no):
                raw = handle.readline(TRACE_LINE_LIMIT)
                if raw and not raw.endswith(b"\n") and len(raw) >= TRACE_LINE_LIMIT:
                    raise RunDirError(f"{path}: a line over {TRACE_LINE_LIMIT:,} bytes")
                if not raw:
                    raise RunDirError(
                        f"{path} ends before line {line_no}: it does not fit matches.csv"
                    )
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise RunDirError(
            f"{path}, line {line_no}: not valid JSON ({type(exc).__name__})"
        ) from None


# summary.csv's columns that a reader needs (the counts after the intervals came later)
SUMMARY_READ_COLUMNS = (*SUMMARY_COLUMNS[:10], "mean_steps")
SUMMARY_READ_COLUMNS = (
    "round",
    "matches",
    "blue_success_rate",
    "red_success_rate",
    "draws",
    "timeouts",
    "blue_ci_low",
    "blue_ci_high",
    "red_ci_low",
    "red_ci_high",
    "mean_steps",
)


@dataclass(frozen=True)
class RoundSummary:
    """One row of summary.csv read back: a round, or the pooled row `all`. Rates are
    fractions 0-1."""

    round: int | str
    matches: int
    blue_success_rate: float
    red_success_rate: float
    draws: int
    timeouts: int
    blue_ci_low: float
    blue_ci_high: float
    red_ci_low: float
    red_ci_high: float
    mean_steps: float
    blue_wins: int | None = None  # outcome "blue" (None: derived from the rates and draws)
    red_wins: int | None = None

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> RoundSummary:
        """From a summary.csv row as csv.DictReader gives it (strings), or from numbers."""
        r = row["round"]
        label: int | str = int(r) if str(r).strip().lstrip("-").isdigit() else str(r)
        opt = {
            k: int(float(row[k])) for k in ("blue_wins", "red_wins") if row.get(k) not in (None, "")
        }
        floats = (
            "blue_success_rate",
            "red_success_rate",
            "blue_ci_low",
            "blue_ci_high",
            "red_ci_low",
            "red_ci_high",
            "mean_steps",
        )
        return cls(
            round=label,
            matches=int(float(row["matches"])),
            draws=int(float(row["draws"])),
            timeouts=int(float(row["timeouts"])),
            **{k: float(row[k]) for k in floats},
            **opt,
        )

    @property
    def pooled(self) -> bool:
        return not isinstance(self.round, int)

    def outcome_counts(self) -> dict[str, int]:
        """Matches that ended blue, red, draw, timeout (a success is a win or a draw)."""
        blue = self.blue_wins
        if blue is None:
            blue = round(self.blue_success_rate * self.matches) - self.draws
        red = self.red_wins
        if red is None:
            red = round(self.red_success_rate * self.matches) - self.draws
        return {"blue": blue, "red": red, "draw": self.draws, "timeout": self.timeouts}


def read_summary(path: Path) -> list[RoundSummary]:
    """summary.csv's rows, each checked (rates are fractions, counts not negative)."""
    return [
        _checked_summary(row, f"{path}, line {k}")
        for k, row in enumerate(read_table(path, SUMMARY_READ_COLUMNS), start=2)
    ]


def _checked_summary(row: dict[str, str], where: str) -> RoundSummary:
    try:
        got = RoundSummary.from_row(row)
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
