"""The settings of a run: one dataclass, the one source of its defaults, help and limits.

The command line (`arena run`), baseline files (`arena check`) and a run folder's run.json
(`arena run --resume`) all build RunSettings, and `check` holds every rule a value must
meet, so a value read back from a file is held to the same limits as one typed by a user.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, fields
from enum import StrEnum
from typing import Any

from arena_cli.base.codes import Observability
from arena_cli.base.errors import UsageError
from arena_cli.base.limits import (
    DEFAULT_POLICY_TIMEOUT_S,
    MAX_MATCHES,
    MAX_POLICY_TIMEOUT_S,
    MAX_ROUNDS,
    MAX_SEED,
    MAX_STEPS,
    MAX_TOTAL_MATCHES,
    MAX_WORKERS,
)
from arena_cli.world.mapfile import DEFAULT_MAP

BATCH = 100  # matches per chunk: the unit of work, of saving and of resuming
MAX_BATCH = 10_000


def _meta(help: str, low: float | None = None, high: float | None = None) -> dict[str, Any]:
    return {"help": help, "min": low, "max": high}


@dataclass(frozen=True)
class RunSettings:
    """Everything that decides a run's results."""

    blue: str = field(metadata=_meta("Blue policy spec, e.g. astar."))
    red: str = field(metadata=_meta("Red policy spec, e.g. dqn:model1.pt."))
    map: str = field(default=DEFAULT_MAP, metadata=_meta("A shipped map's name or a map file."))
    rounds: int = field(default=5, metadata=_meta("Rounds.", 1, MAX_ROUNDS))
    matches: int = field(default=100, metadata=_meta("Matches per round.", 1, MAX_MATCHES))
    seed: int = field(default=0, metadata=_meta("Base seed of every match.", 0, MAX_SEED))
    max_steps: int | None = field(
        default=None, metadata=_meta("Steps before a timeout [default: the map's].", 1, MAX_STEPS)
    )
    observability: Observability = field(
        default=Observability.FULL,
        metadata=_meta(
            "full: every position; fused: enemies as last seen by either robot; lidar: as "
            "the simulated lidar and its fusion estimate them; camera: as seen in each "
            "robot's forward 90-degree cone."
        ),
    )
    lidar: str = field(
        default="",
        metadata=_meta(
            "Lidar settings over the map's, NAME=VALUE pairs: beams, range, robot_radius, "
            "noise_scale, dropout (e.g. beams=400,dropout=0.05); used by lidar observability."
        ),
    )
    trace: bool = field(default=False, metadata=_meta("Also write trace.jsonl."))
    batch: int = field(default=BATCH, metadata=_meta("Matches per chunk.", 1, MAX_BATCH))

    def __post_init__(self) -> None:
        object.__setattr__(self, "lidar", canonical_lidar(self.lidar))
        if not isinstance(self.observability, Observability):
            try:
                object.__setattr__(self, "observability", Observability(self.observability))
            except ValueError:
                choices = ", ".join(o.value for o in Observability)
                raise UsageError(
                    f"--observability must be one of {choices}, got {self.observability!r}"
                ) from None

    def check(self) -> None:
        """Raise UsageError naming the option of the first value that breaks its limits."""
        for f in fields(self):
            value = getattr(self, f.name)
            option = "--" + f.name.replace("_", "-")
            if f.name == "lidar":
                check_lidar(value, self.observability)
                continue
            if f.name in ("blue", "red", "map"):
                if not isinstance(value, str) or not value.strip():
                    raise UsageError(f"{option} must be a non-empty text, got {value!r}")
                continue
            if f.name == "trace":
                if not isinstance(value, bool):
                    raise UsageError(f"{option} must be true or false, got {value!r}")
                continue
            if f.name == "observability" or (f.name == "max_steps" and value is None):
                continue
            check_int(option, value, f.metadata["min"], f.metadata["max"])
        if self.rounds * self.matches > MAX_TOTAL_MATCHES:
            raise UsageError(
                f"--rounds x --matches is {self.rounds * self.matches:,} matches; "
                f"at most {MAX_TOTAL_MATCHES:,} in one run"
            )

    @property
    def total(self) -> int:
        return self.rounds * self.matches

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["observability"] = self.observability.value
        return without_unset_lidar(data)

    def fingerprint(self) -> str:
        """sha256 of the settings: chunks and run.json carry it, so an edit is noticed."""
        return fingerprint_of(self.to_json())

    @classmethod
    def from_json(cls, data: Any, where: str) -> RunSettings:
        """Settings read back from a file: every key known, every type exact, every limit met."""
        if not isinstance(data, dict):
            raise UsageError(f"{where}: settings must be a mapping")
        names = [f.name for f in fields(cls)]
        unknown = sorted(str(k) for k in data if k not in names)
        if unknown:
            raise UsageError(f"{where}: unknown setting {unknown[0]!r}")
        for key in ("blue", "red"):
            if key not in data:
                raise UsageError(f"{where}: missing setting {key!r}")
        try:
            settings = cls(**data)
            settings.check()
        except UsageError as exc:
            raise UsageError(f"{where}: {exc}") from None
        except TypeError as exc:
            raise UsageError(f"{where}: {exc}") from None
        return settings


def fingerprint_of(settings: dict[str, Any]) -> str:
    """sha256 of a job's settings as JSON (keys sorted): what its files carry."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def without_unset_lidar(settings: dict[str, Any]) -> dict[str, Any]:
    """The settings without an empty `lidar`, so that jobs from before `--lidar` existed, and
    jobs without it, keep their fingerprints."""
    if not settings.get("lidar"):
        settings.pop("lidar", None)
    return settings


def check_lidar(value: Any, observability: Any, option: str = "--lidar") -> None:
    """`--lidar` text whose pairs are known settings within their limits, given only with
    lidar observability (the only one that reads it), or UsageError."""
    from arena_cli.world.lidar_options import parse_option

    if not isinstance(value, str):
        raise UsageError(f"{option} must be NAME=VALUE pairs, got a {type(value).__name__}")
    try:
        parse_option(value)
    except ValueError as exc:
        raise UsageError(str(exc).replace("--lidar", option)) from None
    if value and str(observability) != Observability.LIDAR.value:
        raise UsageError(
            f"{option} sets the simulated lidar, which only --observability lidar reads "
            f"(this is {observability}): drop {option} or add --observability lidar"
        )


def canonical_lidar(value: Any) -> Any:
    """`--lidar` text in one spelling (sorted names, numbers as Python writes them), so the
    same settings give the same fingerprint; text that does not parse is left for the check."""
    from arena_cli.world.lidar_options import parse_option, show

    if not isinstance(value, str):
        return value
    try:
        return show(parse_option(value))
    except ValueError:
        return value


def check_int(option: str, value: Any, low: float | None, high: float | None) -> int:
    """An integer (not a bool, not a float) within [low, high], or UsageError."""
    if isinstance(value, bool) or not isinstance(value, int):
        shown = repr(value) if len(repr(value)) <= 60 else f"a {type(value).__name__}"
        raise UsageError(f"{option} must be an integer, got {shown}")
    bounds = f"from {low:,} to {high:,}" if high is not None else f"at least {low:,}"
    if abs(value) > 10**30:  # said in words: printing it in full could take pages, or fail
        limit = bounds if high is not None else f"from {low:,} to 10^30"
        raise UsageError(
            f"{option} must be {limit}, got a number of about "
            f"{int(abs(value).bit_length() * 0.30103) + 1:,} digits"
        )
    if (low is not None and value < low) or (high is not None and value > high):
        raise UsageError(f"{option} must be {bounds}, got {value:,}")
    return value


class Backend(StrEnum):
    """Where chunks are played: this machine, or a Dask cluster."""

    LOCAL = "local"
    DASK = "dask"


@dataclass(frozen=True)
class Execution:
    """How a job is played, which never changes its results: workers, backend, time limits."""

    workers: int = field(default=1, metadata=_meta("Worker processes.", 1, MAX_WORKERS))
    policy_timeout: float = field(
        default=DEFAULT_POLICY_TIMEOUT_S,
        metadata=_meta(
            "Seconds one call into a policy may take before it counts as a crash.",
            0.001,
            MAX_POLICY_TIMEOUT_S,
        ),
    )
    backend: Backend = field(
        default=Backend.LOCAL,
        metadata=_meta("local: this machine's processes; dask: a Dask cluster (the dask extra)."),
    )
    scheduler: str | None = field(
        default=None,
        metadata=_meta(
            "With --backend dask: the scheduler's address, e.g. tcp://host:8786 "
            "[default: a local cluster of --workers processes]."
        ),
    )

    def to_json(self) -> dict[str, Any]:
        return {
            "workers": self.workers,
            "policy_timeout": self.policy_timeout,
            "backend": Backend(self.backend).value,
            "scheduler": self.scheduler,
        }

    def check(self) -> None:
        check_int("--workers", self.workers, 1, MAX_WORKERS)
        if self.scheduler is not None and Backend(self.backend) is not Backend.DASK:
            raise UsageError("--scheduler goes with --backend dask")
        t = self.policy_timeout
        if (
            isinstance(t, bool)
            or not isinstance(t, int | float)
            or not 0 < t <= MAX_POLICY_TIMEOUT_S
        ):
            raise UsageError(
                f"--policy-timeout must be a number of seconds from 0.001 to "
                f"{MAX_POLICY_TIMEOUT_S:,g}, got {t!r}"
            )


def option_help(cls: type, name: str) -> str:
    """The help text of a settings field, for the command line."""
    return next(f.metadata["help"] for f in fields(cls) if f.name == name)


def option_limits(cls: type, name: str) -> dict[str, Any]:
    """typer's min= and max= for a settings field."""
    meta = next(f.metadata for f in fields(cls) if f.name == name)
    return {k: meta[k] for k in ("min", "max") if meta[k] is not None}
