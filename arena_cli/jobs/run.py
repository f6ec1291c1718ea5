"""`arena run`: rounds of matches between two policies, resumable, written to a run folder.

The runner's one lifecycle (`arena_cli.jobs.runner.FolderJob`) starts and resumes it; this
module says what a run plays and writes.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from arena_cli.base.errors import PolicyFailure, RunDirError
from arena_cli.engine.prepare import MapSource
from arena_cli.jobs import chunks
from arena_cli.jobs.chunks import Chunk, Job, Matchup
from arena_cli.jobs.results import MatchRecord, SummaryRow, write_outputs
from arena_cli.jobs.runner import FolderJob, JobEnd, pinned
from arena_cli.jobs.settings import Execution, RunSettings


class Run(FolderJob):
    """One run of `arena run`: its settings, its map, its folder and run.json."""

    settings_type = RunSettings

    def __init__(
        self,
        settings: RunSettings,
        execution: Execution,
        out: Path,
        sources: list[MapSource],
        info: dict[str, Any],
    ) -> None:
        (source,) = sources
        self.settings, self.source, self.map = settings, source, source.spec()
        assert settings.max_steps is not None
        matchup = Matchup(
            settings.blue,
            settings.red,
            source.sha256,
            settings.max_steps,
            settings.observability,
            settings.trace,
        )
        job = Job(
            {source.sha256: source},
            (matchup,),
            execution.policy_timeout,
            pinned(info.get("policies")),
        )
        self.setup(job, out, info, execution, settings.fingerprint())

    @classmethod
    def completed(cls, settings: RunSettings, sources: list[MapSource]) -> RunSettings:
        return replace(settings, max_steps=settings.max_steps or sources[0].spec().max_steps)

    @classmethod
    def map_records(cls, settings: RunSettings, sources: list[MapSource]) -> dict[str, Any]:
        return {"base_seed": settings.seed, "map": sources[0].describe()}

    @classmethod
    def check_recorded(cls, settings: RunSettings, where: str) -> None:
        if settings.max_steps is None:
            raise RunDirError(
                f"{where}: max_steps is not recorded; it is not a run.json that arena wrote"
            )

    def plan(self) -> Iterator[Chunk]:
        s = self.settings
        return chunks.plan(0, s.rounds, s.matches, s.batch, s.seed)

    def n_chunks(self) -> int:
        return self.settings.rounds * -(-self.settings.matches // self.settings.batch)

    def total(self) -> int:
        return self.settings.total

    def write_outputs(
        self, finished: Iterable[tuple[Chunk, list[MatchRecord]]]
    ) -> list[SummaryRow]:
        return write_outputs(
            self.dir.path, (records for _, records in finished), self.settings.trace
        )


def failure_error(job: FolderJob, outcome: JobEnd) -> PolicyFailure:
    return PolicyFailure(job.failure_message(outcome))
