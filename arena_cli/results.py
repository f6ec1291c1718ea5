"""Match records, round summaries, and the files a run writes (SPEC section 6)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arena_cli import atomic
from arena_cli.stats import wilson

MATCH_COLUMNS = ("round", "match", "seed", "outcome", "steps", "blue_success", "red_success")
SUMMARY_COLUMNS = (
    "round", "matches", "blue_success_rate", "red_success_rate", "draws", "timeouts",
    "blue_ci_low", "blue_ci_high", "red_ci_low", "red_ci_high",
    "blue_successes", "red_successes", "blue_wins", "red_wins", "mean_steps",
)  # fmt: skip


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
        return [self.round, self.match, self.seed, self.outcome, self.steps,
                int(self.blue_success), int(self.red_success)]  # fmt: skip

    def to_json(self) -> dict[str, Any]:
        data = {"round": self.round, "match": self.match, "seed": self.seed,
                "outcome": self.outcome, "steps": self.steps,
                "blue_success": self.blue_success, "red_success": self.red_success}  # fmt: skip
        if self.positions is not None:
            data["positions"] = self.positions
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> MatchRecord:
        return cls(**data)


@dataclass(frozen=True)
class SummaryRow:
    round: int | str  # a round index, or "all" for the pooled row
    matches: int
    blue_successes: int
    red_successes: int
    blue_wins: int
    red_wins: int
    draws: int
    timeouts: int
    mean_steps: float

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

    def row(self) -> list[Any]:
        f = _fmt
        return [self.round, self.matches, f(self.blue_rate), f(self.red_rate), self.draws,
                self.timeouts, f(self.blue_ci[0]), f(self.blue_ci[1]), f(self.red_ci[0]),
                f(self.red_ci[1]), self.blue_successes, self.red_successes, self.blue_wins,
                self.red_wins, f(self.mean_steps)]  # fmt: skip


def _fmt(x: float) -> str:
    return f"{x:.6f}"


def summarize(records: Sequence[MatchRecord]) -> list[SummaryRow]:
    """One row per round (in round order), then the pooled row `all`."""
    rounds = sorted({r.round for r in records})
    rows = [_summary(r, [m for m in records if m.round == r]) for r in rounds]
    rows.append(_summary("all", list(records)))
    return rows


def _summary(label: int | str, records: Sequence[MatchRecord]) -> SummaryRow:
    n = len(records)
    return SummaryRow(
        round=label,
        matches=n,
        blue_successes=sum(r.blue_success for r in records),
        red_successes=sum(r.red_success for r in records),
        blue_wins=sum(r.outcome == "blue" for r in records),
        red_wins=sum(r.outcome == "red" for r in records),
        draws=sum(r.outcome == "draw" for r in records),
        timeouts=sum(r.outcome == "timeout" for r in records),
        mean_steps=sum(r.steps for r in records) / n if n else 0.0,
    )


def write_outputs(out: Path, records: Sequence[MatchRecord], trace: bool) -> list[SummaryRow]:
    """matches.csv, summary.csv and (with trace) trace.jsonl, each written atomically."""
    records = sorted(records, key=lambda r: (r.round, r.match))
    atomic.write_csv(out / "matches.csv", MATCH_COLUMNS, (r.row() for r in records))
    summary = summarize(records)
    atomic.write_csv(out / "summary.csv", SUMMARY_COLUMNS, (s.row() for s in summary))
    if trace:
        lines = []
        for r in records:
            entry = {"round": r.round, "match": r.match, "seed": r.seed, "outcome": r.outcome,
                     "positions": r.positions}  # fmt: skip
            lines.append(json.dumps(entry, separators=(",", ":")))
        atomic.write_text(out / "trace.jsonl", "".join(line + "\n" for line in lines))
    return summary
