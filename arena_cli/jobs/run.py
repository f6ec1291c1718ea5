"""`arena run`: rounds of matches between two policies on one map or a suite of them,
resumable, written to a run folder.

The runner's one lifecycle (`arena_cli.jobs.runner.FolderJob`) starts and resumes it; this
module says what a run plays and writes.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from arena_cli.base.errors import PolicyFailure, RunDirError, UsageError
from arena_cli.engine.prepare import MapSource
from arena_cli.jobs import chunks
from arena_cli.jobs.chunks import Chunk, Job, Matchup
from arena_cli.jobs.results import MatchRecord, SummaryRow, write_outputs
from arena_cli.jobs.runner import FolderJob, JobEnd, map_labels, pinned
from arena_cli.jobs.settings import Execution, RunSettings
from arena_cli.jobs.suite_results import write_suite_outputs


class MixedStepsError(UsageError):
    """A suite whose maps' own max_steps differ, with no max_steps given for them all."""

    def __init__(self, given: str, detail: str) -> None:
        self.given, self.detail = given, detail
        super().__init__(f"--map {given}: {detail}; give --max-steps for them all")


class Run(FolderJob):
    """One run of `arena run`: its settings, its maps (one, or a suite's), its folder and
    run.json. Over several maps it plays the same rounds and seeds on each, map by map."""

    settings_type = RunSettings

    def __init__(
        self,
        settings: RunSettings,
        execution: Execution,
        out: Path,
        sources: list[MapSource],
        info: dict[str, Any],
    ) -> None:
        self.settings, self.sources = settings, sources
        self.source, self.map = sources[0], sources[0].spec()
        self.labels = map_labels(sources)
        assert settings.max_steps is not None
        matchups = tuple(
            Matchup(
                settings.blue,
                settings.red,
                source.sha256,
                settings.max_steps,
                settings.observability,
                settings.trace,
                # a run on one map names no map in its failures, as it always did
                label=f"{settings.blue} vs {settings.red} on {shown}" if settings.maps else "",
                rules=settings.rule_set,
            )
            for source, shown in zip(sources, self.labels, strict=True)
        )
        job = Job(
            {source.sha256: source for source in sources},
            matchups,
            execution.policy_timeout,
            pinned(info.get("policies")),
        )
        self.setup(job, out, info, execution, settings.fingerprint())

    @property
    def several(self) -> bool:
        return bool(self.settings.maps)

    @classmethod
    def completed(cls, settings: RunSettings, sources: list[MapSource]) -> RunSettings:
        if settings.max_steps is not None:
            return settings
        steps = {s.name: s.spec().max_steps for s in sources}
        if len(set(steps.values())) > 1:
            # one max_steps for the whole run: every reader checks each match against it
            ordered = sorted(steps.items(), key=lambda kv: kv[1])
            (a, x), (b, y) = ordered[0], ordered[-1]
            raise MixedStepsError(
                settings.map,
                f"its maps end matches after different numbers of steps ({x} on {a}, {y} on {b})",
            )
        return replace(settings, max_steps=next(iter(steps.values())))

    @classmethod
    def map_records(cls, settings: RunSettings, sources: list[MapSource]) -> dict[str, Any]:
        if settings.maps:
            return {"base_seed": settings.seed, "maps": [s.describe() for s in sources]}
        return {"base_seed": settings.seed, "map": sources[0].describe()}

    @classmethod
    def check_recorded(cls, settings: RunSettings, where: str) -> None:
        if settings.max_steps is None:
            raise RunDirError(
                f"{where}: max_steps is not recorded; it is not a run.json that arena wrote"
            )

    def plan(self) -> Iterator[Chunk]:
        """Map by map, each map's rounds in order: matchup m is map m."""
        s = self.settings
        return chunks.map_by_map(len(self.sources), s.rounds, s.matches, s.batch, s.seed)

    def n_chunks(self) -> int:
        s = self.settings
        return chunks.n_map_by_map(len(self.sources), s.rounds, s.matches, s.batch)

    def total(self) -> int:
        return self.settings.total

    def where(self, chunk: Chunk) -> str:
        if not self.several:
            return super().where(chunk)
        m = self.job.matchups[chunk.matchup]
        return f"{m.label}, round {chunk.round}, matches {chunk.start}-{chunk.stop - 1}"

    def write_outputs(
        self, finished: Iterable[tuple[Chunk, list[MatchRecord]]]
    ) -> list[SummaryRow]:
        if self.several:
            labelled = ((self.labels[c.matchup], records) for c, records in finished)
            return write_suite_outputs(
                self.dir.path, labelled, self.settings.trace, self.settings.rule_set
            )
        return write_outputs(
            self.dir.path,
            (records for _, records in finished),
            self.settings.trace,
            self.settings.rule_set,
        )


def failure_error(job: FolderJob, outcome: JobEnd) -> PolicyFailure:
    return PolicyFailure(job.failure_message(outcome))
