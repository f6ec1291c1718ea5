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
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from arena_cli.base import atomic
from arena_cli.base.codes import Observability
from arena_cli.base.errors import UsageError
from arena_cli.base.limits import MAX_MATCHES, MAX_SEED, MAX_STEPS
from arena_cli.engine.prepare import describe_specs, read_map
from arena_cli.jobs.backends import check_backend
from arena_cli.jobs.chunks import Chunk
from arena_cli.jobs.results import MatchRecord
from arena_cli.jobs.rundir import RunDir
from arena_cli.jobs.runner import (
    check_new_folder,
    check_resumable,
    chunk_fingerprint,
    new_info,
    recorded_maps,
    recorded_policies,
    reopened,
    start_folder,
    working_directory,
)
from arena_cli.jobs.settings import (
    BATCH,
    MAX_BATCH,
    Execution,
    canonical_lidar,
    check_int,
    check_lidar,
    fingerprint_of,
    without_unset_lidar,
)
from arena_cli.jobs.tournament import (
    MATCH_COLUMNS,
    Format,
    PairingTally,
    Tournament,
    TournamentSettings,
    check_distinct_maps,
)
from arena_cli.world.mapfile import DEFAULT_MAP

EXIT_CODES = {"H1": 0, "H0": 1, "inconclusive": 3, None: 0}
MAX_ELO = 1000.0  # SPRT bounds: beyond, expected scores round to 0 or 1


@dataclass(frozen=True)
class DuelSettings:
    """Everything that decides a duel's results."""

    a: str
    b: str
    maps: tuple[str, ...] = (DEFAULT_MAP,)
    sprt: tuple[float, float] | None = None  # (elo0, elo1)
    alpha: float = 0.05
    beta: float = 0.05
    max_pairs: int = 20_000
    pairs: int = 100  # without --sprt
    seed: int = 0
    max_steps: int | None = None
    observability: Observability = Observability.FULL
    lidar: str = ""  # `--lidar`: settings over each map's (lidar observability)
    batch: int = BATCH

    def __post_init__(self) -> None:
        object.__setattr__(self, "lidar", canonical_lidar(self.lidar))
        if isinstance(self.maps, list):
            object.__setattr__(self, "maps", tuple(self.maps))
        if isinstance(self.sprt, list):
            object.__setattr__(self, "sprt", tuple(self.sprt))
        if not isinstance(self.observability, Observability):
            try:
                object.__setattr__(self, "observability", Observability(self.observability))
            except ValueError:
                raise UsageError(f"--observability: unknown {self.observability!r}") from None

    def check(self) -> None:
        for name in ("a", "b"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise UsageError(f"policy {name.upper()} must be a spec such as astar")
        if self.a == self.b:
            # its verdict is known without a match (H0 for any ELO0 >= 0): a typo, not a test
            raise UsageError(f"a duel of {self.a} against itself: give two different specs")
        if (
            not isinstance(self.maps, tuple)
            or not self.maps
            or not all(isinstance(m, str) and m for m in self.maps)
        ):
            raise UsageError("a duel needs at least one --map")
        if len(set(self.maps)) < len(self.maps):
            raise UsageError("a --map is given twice; give each once")
        check_int("--batch", self.batch, 1, MAX_BATCH)
        for name in ("alpha", "beta"):
            value = getattr(self, name)
            if not _number(value) or not 0 < value < 0.5:
                raise UsageError(f"--{name} must be a number between 0 and 0.5, got {value!r}")
        if self.sprt is not None:
            if any(_number(x) and abs(x) > MAX_ELO for x in self.sprt):
                raise UsageError(f"--sprt bounds must lie within +-{MAX_ELO} Elo, got {self.sprt}")
            if (
                len(self.sprt) != 2
                or not all(_number(x) for x in self.sprt)
                or not self.sprt[0] < self.sprt[1]
            ):
                raise UsageError(f"--sprt needs ELO0,ELO1 with ELO0 < ELO1, got {self.sprt!r}")
        check_int("--max-pairs", self.max_pairs, 1, MAX_MATCHES)
        check_int("--pairs", self.pairs, 1, MAX_MATCHES)
        check_int("--seed", self.seed, 0, MAX_SEED)
        if self.max_steps is not None:
            check_int("--max-steps", self.max_steps, 1, MAX_STEPS)
        check_lidar(self.lidar, self.observability)

    @property
    def planned_pairs(self) -> int:
        return self.max_pairs if self.sprt is not None else self.pairs

    def as_tournament(self) -> TournamentSettings:
        """The same matches as a one-pairing tournament (its matchups, tallies and files)."""
        return TournamentSettings(
            (self.a, self.b),
            Format.ROUND_ROBIN,
            self.maps,
            pairs=self.planned_pairs,
            seed=self.seed,
            max_steps=self.max_steps,
            observability=self.observability,
            lidar=self.lidar,
            batch=self.batch,
            bootstrap=1,
        )

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data.update(
            maps=list(self.maps),
            sprt=None if self.sprt is None else list(self.sprt),
            observability=self.observability.value,
        )
        return without_unset_lidar(data)

    def fingerprint(self) -> str:
        return fingerprint_of(self.to_json())

    @classmethod
    def from_json(cls, data: Any, where: str) -> DuelSettings:
        if not isinstance(data, dict) or "a" not in data or "b" not in data:
            raise UsageError(f"{where}: settings must be a mapping with a and b")
        unknown = sorted(str(k) for k in data if k not in [f.name for f in fields(cls)])
        if unknown:
            raise UsageError(f"{where}: unknown setting {unknown[0]!r}")
        try:
            settings = cls(**data)
            settings.check()
        except (UsageError, TypeError) as exc:
            raise UsageError(f"{where}: {exc}") from None
        return settings


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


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


class Duel(Tournament):
    info_name = "duel.json"
    command = "arena duel"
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

    @classmethod
    def start(
        cls,
        settings: DuelSettings,
        execution: Execution,
        out: Path | None,  # type: ignore[override]
        argv: list[str],
    ) -> Duel:
        settings.check()
        execution.check()
        check_backend(execution)
        sources = [read_map(name, settings.lidar) for name in settings.maps]
        check_distinct_maps(sources, settings.maps)
        policies = describe_specs([settings.a, settings.b], sources, execution.policy_timeout)
        if out is None:
            from arena_cli.jobs.run import default_out, slug

            out = default_out(f"duel-{slug(settings.a)}-vs-{slug(settings.b)}")
        out = Path(out)
        check_new_folder(out, cls.command)
        info = new_info(
            argv,
            settings,
            execution,
            maps=[s.describe() for s in sources],
            policies={"a": policies[settings.a], "b": policies[settings.b]},
        )
        start_folder(out, info, cls.info_name)
        return cls(settings, execution, out, sources, info)

    @classmethod
    def resume(cls, out: Path, execution: Execution) -> Duel:  # type: ignore[override]
        execution.check()
        info = RunDir(out).read_info(cls.info_name)
        where = str(Path(out) / cls.info_name)
        settings = DuelSettings.from_json(info.get("settings"), where)
        check_resumable(info, where, settings.fingerprint(), out)
        with working_directory(info.get("cwd")):
            sources = recorded_maps(info, where, list(settings.maps), settings.lidar)
            recorded_policies(
                info, where, {"a": settings.a, "b": settings.b}, sources, execution.policy_timeout
            )
        return cls(settings, execution, Path(out), sources, reopened(info, execution))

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
            writer.writerow(MATCH_COLUMNS)
            self._tally = self.tallies(finished, writer)
        look = self.look(at_end=False)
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


def _finite(x: float) -> float | str:
    """JSON has no infinity: an unbounded Elo is written "inf" or "-inf"."""
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")
