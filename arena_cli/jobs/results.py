"""Match records, round summaries, and the files a run writes (docs/rules.md "Files").

Output files are written by streaming: records arrive chunk by chunk, in plan order, and are
never all held in memory, however long the run.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arena_cli.base import atomic
from arena_cli.base.codes import OUTCOME_LABELS
from arena_cli.stats.intervals import wilson

MATCH_COLUMNS = ("round", "match", "seed", "outcome", "steps", "blue_success", "red_success")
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


class RecordError(ValueError):
    """A match record read back from a file that is not one arena could have written."""


@dataclass(frozen=True)
class MatchRecord:
    round: int
    match: int
    seed: int
    outcome: str  # blue | red | draw | timeout
    steps: int
    blue_success: bool
    red_success: bool
    positions: list | None = None  # [[[x, y] x 4] x (steps + 1)] when traced

    def row(self) -> list[Any]:
        return [
            self.round,
            self.match,
            self.seed,
            self.outcome,
            self.steps,
            int(self.blue_success),
            int(self.red_success),
        ]

    def to_json(self) -> dict[str, Any]:
        data = {k: getattr(self, k) for k in RECORD_KEYS}
        if self.positions is not None:
            data["positions"] = self.positions
        return data

    @classmethod
    def from_json(cls, data: Any, max_steps: int, walls: Any = None) -> MatchRecord:
        """A record read back, checked field by field against the rules; RecordError if not.

        `walls` (H, W): positions are expected (a traced run) and must lie on free cells.
        """
        if not isinstance(data, dict):
            raise RecordError("a record is not a mapping")
        extra = set(data) - set(RECORD_KEYS) - {"positions"}
        if extra or any(k not in data for k in RECORD_KEYS):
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
        return cls(**data)


def _check_positions(positions: Any, steps: int, walls: Any) -> None:
    import numpy as np

    try:
        pos = np.asarray(positions)
    except (ValueError, TypeError):
        raise RecordError("positions are not a grid of cells") from None
    if pos.shape != (steps + 1, 4, 2) or pos.dtype.kind not in "iu":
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
        return {
            k: (float(v) if isinstance(v, str) and k != "round" else v)
            for k, v in zip(SUMMARY_COLUMNS, self.row(), strict=True)
        }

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
    out: Path, chunks: Iterable[Sequence[MatchRecord]], trace: bool
) -> list[SummaryRow]:
    """matches.csv, summary.csv and (with trace) trace.jsonl, streamed and written atomically.

    `chunks` must come in (round, match) order, as a run's plan orders them.
    """
    rounds: dict[int, SummaryRow] = {}
    pooled = SummaryRow("all")
    with (
        atomic.open_text(out / "matches.csv") as matches,
        atomic.open_text(out / "trace.jsonl") if trace else _Nowhere() as traces,
    ):
        writer = csv.writer(matches, lineterminator="\n")
        writer.writerow(MATCH_COLUMNS)
        for records in chunks:
            for r in sorted(records, key=lambda r: (r.round, r.match)):
                writer.writerow(r.row())
                rounds.setdefault(r.round, SummaryRow(r.round)).add(r)
                pooled.add(r)
                if trace:
                    entry = {
                        "round": r.round,
                        "match": r.match,
                        "seed": r.seed,
                        "outcome": r.outcome,
                        "positions": r.positions,
                    }
                    traces.write(json.dumps(entry, separators=(",", ":")) + "\n")
    summary = [rounds[k] for k in sorted(rounds)] + [pooled]
    atomic.write_csv(out / "summary.csv", SUMMARY_COLUMNS, (s.row() for s in summary))
    return summary


class _Nowhere:
    def __enter__(self) -> _Nowhere:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def write(self, text: str) -> None:
        pass
