"""`arena duel`: two policies in colour-swapped spawn pairs, with SPRT early stopping.

The duel plays pair range after pair range (`batch` pairs, each on every map, both colours).
With `--sprt ELO0,ELO1` it looks at the pentanomial pair scores after every complete range
(never in the middle of one, so the decision and the files are the same for any workers) and
stops as soon as the generalized SPRT (`arena_cli.stats.sprt`) accepts H1 (A at least ELO1 Elo
stronger) or H0 (at most ELO0); at `max_pairs` without a decision the verdict is
"inconclusive". Without `--sprt` it plays `pairs` pairs and reports the Elo difference.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arena_cli.base import atomic
from arena_cli.jobs.chunks import Chunk
from arena_cli.jobs.results import MatchRecord
from arena_cli.jobs.runner import POOLED, chunk_fingerprint
from arena_cli.jobs.settings import DuelSettings, Execution
from arena_cli.jobs.standings import OUTCOME_COLUMNS, PairingTally
from arena_cli.jobs.tournament import Tournament, tournament_columns

EXIT_CODES = {"H1": 0, "H0": 1, "inconclusive": 3, None: 0}


@dataclass
class Look:
    """The duel after a complete pair range: what the live line and duel.json show."""

    pairs: int
    score: float  # A's points
    matches: int
    pentanomial: list[int]
    elo: float
    elo_ci: tuple[float, float]
    llr: float | None
    lower: float | None
    upper: float | None
    verdict: str | None  # H1, H0, inconclusive, or None (still playing / no SPRT)


DUEL_BY_MAP = "by-map.csv"  # a duel over several maps: each map's row, then the pooled one


class Duel(Tournament):
    info_name = "duel.json"
    command = "arena duel"
    own_files = ("matches.csv", DUEL_BY_MAP)
    settings_type = DuelSettings
    decides = True

    def __init__(
        self,
        settings: DuelSettings,
        execution: Execution,
        out: Path,
        sources: list,
        info: dict[str, Any],
    ) -> None:
        self.duel = settings
        super().__init__(settings.as_tournament(), execution, out, sources, info)
        self.fingerprint = chunk_fingerprint(settings.fingerprint(), self.job)
        self.on_look: Callable[[Look], None] | None = None
        self._tally = [PairingTally(label, 0, 1) for label in self.labels]
        self.last: Look | None = None

    def plan(self) -> Iterator[Chunk]:
        """Pair range by pair range, each on every map, A blue then B blue."""
        s = self.settings
        for start in range(0, s.pairs, s.batch):
            for m in range(len(self.sources)):
                for swap in (0, 1):
                    yield Chunk(2 * m + swap, 0, start, min(start + s.batch, s.pairs), s.seed)

    def decide(self, chunk: Chunk, records: list[MatchRecord]) -> bool:
        m, swap = divmod(chunk.matchup, 2)
        for r in records:
            self._tally[m].add(swap, r)
        if not (m == len(self.sources) - 1 and swap == 1):
            return False  # the range is not complete on every map yet
        self.last = self.look(chunk.stop >= self.settings.pairs)
        if self.on_look is not None:
            self.on_look(self.last)
        return self.last.verdict in ("H1", "H0")

    def look(self, at_end: bool) -> Look:
        from arena_cli.stats.sprt import elo_estimate, sprt

        pent = [sum(t.pentanomial()[k] for t in self._tally) for k in range(5)]
        estimate = elo_estimate(pent)
        llr = lower = upper = verdict = None
        if self.duel.sprt is not None:
            result = sprt(pent, *self.duel.sprt, alpha=self.duel.alpha, beta=self.duel.beta)
            llr, lower, upper, verdict = result.llr, result.lower, result.upper, result.verdict
            if verdict is None and at_end:
                verdict = "inconclusive"
        return Look(
            sum(pent),
            sum(t.a_points for t in self._tally),
            sum(t.matches for t in self._tally),
            pent,
            estimate.elo,
            (estimate.low, estimate.high),
            llr,
            lower,
            upper,
            verdict,
        )

    def write_outputs(self, finished: Iterable[tuple[Chunk, list[MatchRecord]]]) -> Look | None:
        with atomic.open_text(self.dir.path / "matches.csv") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(tournament_columns(self.settings.rule_set))
            self._tally = self.tallies(finished, writer)
        look = self.look(at_end=False)
        if len(self.sources) > 1:
            write_by_map(self.dir.path / DUEL_BY_MAP, self._tally, look)
        # only a look at a complete range decides: none while stopped or failed in between
        decided = self.last is not None and look.pairs == self.last.pairs
        look.verdict = self.last.verdict if decided else None  # type: ignore[union-attr]
        self.info.update(
            verdict=look.verdict,
            llr=look.llr,
            lower=look.lower,
            upper=look.upper,
            pairs=look.pairs,
            elo=_finite(look.elo),
            elo_ci=[_finite(x) for x in look.elo_ci],
            pentanomial=look.pentanomial,
            score=look.score,
            matches=look.matches,
        )
        return look


DUEL_BY_MAP_COLUMNS = ("map", "pairs", "matches", "a_score", "b_score", *OUTCOME_COLUMNS)
DUEL_BY_MAP_COLUMNS += ("elo", "elo_low", "elo_high")


def write_by_map(path: Path, tallies: list[PairingTally], pooled: Look) -> None:
    """by-map.csv: A's and B's points, the pentanomial and the Elo estimate of A over B (with
    its 95% interval) on each map, then over all of them (map `all`: the numbers duel.json
    has). The SPRT decides on the pooled pairs only."""
    from arena_cli.stats.sprt import elo_estimate

    rows = []
    for t in tallies:
        pent = t.pentanomial()
        e = elo_estimate(pent)
        rows.append(
            _row(t.map, pent, t.a_points, t.matches, t.draws, t.timeouts, (e.elo, e.low, e.high))
        )
    draws, timeouts = sum(t.draws for t in tallies), sum(t.timeouts for t in tallies)
    elo = (pooled.elo, *pooled.elo_ci)
    rows.append(
        _row(POOLED, pooled.pentanomial, pooled.score, pooled.matches, draws, timeouts, elo)
    )
    atomic.write_csv(path, DUEL_BY_MAP_COLUMNS, rows)


def _row(
    label: str,
    pent: list[int],
    score: float,
    matches: int,
    draws: int,
    timeouts: int,
    elo: tuple[float, ...],
) -> list[Any]:
    points = (f"{score:g}", f"{matches - score:g}")
    return [label, sum(pent), matches, *points, draws, timeouts, *pent, *(_elo(x) for x in elo)]


def _elo(x: float) -> str:
    """An Elo as by-map.csv writes it: 6 significant digits, and an even map's rounding error
    (8.88178e-14) as the 0 it is."""
    return f"{0.0 if abs(x) < 1e-9 else x:.6g}"


def _finite(x: float) -> float | str:
    """JSON has no infinity: an unbounded Elo is written "inf" or "-inf"."""
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")
