"""`arena run`: rounds of matches between two policies, resumable, written to a run folder.

`Run.start` prepares a new run (every input is checked before the folder is created),
`Run.resume` continues one (run.json is validated in full before anything is written); the
runner (`arena_cli.jobs.runner`) plays it.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

from arena_cli.base.codes import Observability
from arena_cli.base.errors import PolicyFailure, RunDirError, UsageError
from arena_cli.engine.prepare import describe_specs, read_map
from arena_cli.jobs import chunks
from arena_cli.jobs.backends import check_backend
from arena_cli.jobs.chunks import Chunk, Job, Matchup
from arena_cli.jobs.results import MatchRecord, SummaryRow, write_outputs
from arena_cli.jobs.rundir import RunDir
from arena_cli.jobs.runner import (
    FolderJob,
    Outcome,
    check_new_folder,
    check_resumable,
    new_info,
    pinned,
    recorded_maps,
    recorded_policies,
    reopened,
    start_folder,
    working_directory,
)
from arena_cli.jobs.settings import Execution, RunSettings


def default_out(prefix: str, now: datetime | None = None) -> Path:
    """results/<UTC time>-<prefix>, made unique if two jobs start in one second."""
    now = now or datetime.now(UTC)
    base = Path("results") / f"{now.strftime('%Y%m%dT%H%M%SZ')}-{prefix}"
    out, n = base, 1
    while out.exists():
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


def slug(spec: str) -> str:
    """A spec as part of a folder name: `dqn:model1.pt` -> `dqn_model1`."""
    name = Path(spec).name
    for suffix in FILE_SUFFIXES:
        name = name.removesuffix(suffix)
    return "".join(c if c.isalnum() or c in "-_.=" else "_" for c in name)[:40]


FILE_SUFFIXES = (".pt", ".zip")  # a checkpoint's suffix says nothing about the policy


def run_name(settings: RunSettings) -> str:
    """A run folder's name after its time: the specs, and the observability if not full (a
    full and a lidar run of one matchup must not look alike)."""
    name = f"{slug(settings.blue)}-vs-{slug(settings.red)}"
    if settings.observability != Observability.FULL:
        name += f"-{settings.observability}"
    return name


class Run(FolderJob):
    """One run of `arena run`: its settings, its map, its folder and run.json."""

    def __init__(
        self,
        settings: RunSettings,
        execution: Execution,
        out: Path,
        source,
        info: dict,
    ) -> None:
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
        super().__init__(job, out, info, execution, settings.fingerprint())

    @classmethod
    def start(
        cls, settings: RunSettings, execution: Execution, out: Path | None, argv: list[str]
    ) -> Run:
        settings.check()
        execution.check()
        check_backend(execution)
        source = read_map(settings.map, settings.lidar)
        settings = replace(settings, max_steps=settings.max_steps or source.spec().max_steps)
        policies = describe_specs([settings.blue, settings.red], [source], execution.policy_timeout)
        out = Path(out) if out is not None else default_out(run_name(settings))
        check_new_folder(out, cls.command)
        info = new_info(
            argv,
            settings,
            execution,
            base_seed=settings.seed,
            map=source.describe(),
            policies={"blue": policies[settings.blue], "red": policies[settings.red]},
        )
        start_folder(out, info, cls.info_name)
        return cls(settings, execution, out, source, info)

    @classmethod
    def resume(cls, out: Path, execution: Execution) -> Run:
        """Continue a run; nothing is written until every check of run.json has passed."""
        execution.check()
        info = RunDir(out).read_info(cls.info_name)
        where = str(Path(out) / cls.info_name)
        settings = RunSettings.from_json(info.get("settings"), where)
        check_resumable(info, where, settings.fingerprint(), out)
        if settings.max_steps is None:
            raise RunDirError(
                f"{where}: max_steps is not recorded; it is not a run.json that arena wrote"
            )
        with working_directory(info.get("cwd")):
            (source,) = recorded_maps(info, where, [settings.map], settings.lidar)
            recorded_policies(
                info,
                where,
                {"blue": settings.blue, "red": settings.red},
                [source],
                execution.policy_timeout,
            )
        return cls(settings, execution, Path(out), source, reopened(info, execution))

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


def failure_error(job: FolderJob, outcome: Outcome) -> PolicyFailure:
    return PolicyFailure(job.failure_message(outcome))


def check_resume_options(given: list[str], resume: Path) -> None:
    if given:
        raise UsageError(
            f"--resume takes every setting from {resume}/run.json; drop {', '.join(given)}"
        )
