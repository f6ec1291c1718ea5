"""The settings of every job: each field declared once, the one source of its default, help,
limits and error messages.

The command line, the folders a job writes (run.json, tournament.json, duel.json) and baseline
files all build these classes, and `check` holds every rule a value must meet, so a value read
back from a file is held to the same limits, with the same message, as one typed by a user.
Nothing here imports numpy or a job: the commands read their options from these classes while
`arena --help` starts.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import types
import typing
from collections.abc import Callable
from dataclasses import MISSING, Field, dataclass, field, fields
from enum import Enum, StrEnum
from itertools import combinations
from pathlib import Path
from typing import Any

from arena_cli.base.codes import Observability
from arena_cli.base.errors import UsageError
from arena_cli.base.limits import (
    DEFAULT_POLICY_TIMEOUT_S,
    MAX_BOOTSTRAP,
    MAX_MATCHES,
    MAX_POLICY_TIMEOUT_S,
    MAX_ROUNDS,
    MAX_SEED,
    MAX_STEPS,
    MAX_TOTAL_MATCHES,
    MAX_WORKERS,
    MIN_POLICY_TIMEOUT_S,
)
from arena_cli.base.rules import STAG_HUNT, Rules, canonical_rules, parse_rules

DEFAULT_MAP = "icra2019"  # the map every command plays when given none
BATCH = 100  # matches (a tournament's: spawn pairs) per chunk: the unit of work and of resuming
MAX_BATCH = 10_000
BOOTSTRAP = 1000  # resamples for a tournament's rating intervals
MAX_ELO = 1000.0  # a duel's SPRT bounds: beyond, expected scores round to 0 or 1


class Format(StrEnum):
    """Which pairings a tournament plays."""

    ROUND_ROBIN = "round-robin"
    GAUNTLET = "gauntlet"


class Backend(StrEnum):
    """Where chunks are played: this machine, or a Dask cluster."""

    LOCAL = "local"
    DASK = "dask"


def setting(
    help: str,
    default: Any = MISSING,
    *,
    low: float | None = None,
    high: float | None = None,
    flag: str | None = None,
    open_bounds: bool = False,
) -> Any:
    """A settings field: its help, its limits ([low, high], or (low, high) with open_bounds;
    for a list, the fewest values) and the name its messages give it (`--name` by default)."""
    meta = {"help": help, "min": low, "max": high, "flag": flag, "open": open_bounds}
    return field(metadata=meta) if default is MISSING else field(default=default, metadata=meta)


@dataclass(frozen=True)
class Settings:
    """What every settings class shares: coercion of values read back from files, `check`
    from the fields' declarations, JSON and a fingerprint. A subclass adds its fields and, in
    `check_together`, the rules that tie two fields together."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value, kind = getattr(self, f.name), _kind(type(self), f.name)
            if isinstance(value, list) and kind.sequence:  # JSON has lists, not tuples
                object.__setattr__(self, f.name, tuple(value))
            elif kind.enum is not None and not isinstance(value, kind.enum):
                try:
                    object.__setattr__(self, f.name, kind.enum(value))
                except ValueError:
                    choices = ", ".join(e.value for e in kind.enum)
                    raise UsageError(
                        f"{flag_of(f)} must be one of {choices}, got {shown(value)}"
                    ) from None
            elif f.name == "lidar":
                object.__setattr__(self, f.name, canonical_lidar(value))
            elif f.name == "rules":
                object.__setattr__(self, f.name, canonical_rules(value))

    def check(self) -> None:
        """Raise UsageError naming the option of the first value that breaks its limits."""
        for f in fields(self):
            _check_field(self, f, _kind(type(self), f.name))
        self.check_together()

    def check_together(self) -> None:
        """Rules on several fields at once (a subclass's)."""

    def to_json(self) -> dict[str, Any]:
        data = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Enum):
                value = value.value
            elif isinstance(value, tuple):
                value = list(value)
            data[f.name] = value
        return without_defaults(data)

    def fingerprint(self) -> str:
        """sha256 of the settings: chunks and the info file carry it, so an edit is noticed."""
        return fingerprint_of(self.to_json())

    @classmethod
    def from_json(cls, data: Any, where: str) -> Any:
        """Settings read back from a file: every key known, every type exact, every limit met."""
        if not isinstance(data, dict):
            raise UsageError(f"{where}: settings must be a mapping")
        declared = fields(cls)
        unknown = sorted(str(k) for k in data if k not in {f.name for f in declared})
        if unknown:
            raise UsageError(f"{where}: unknown setting {unknown[0]!r}")
        missing = [f.name for f in declared if f.default is MISSING and f.name not in data]
        if missing:
            raise UsageError(f"{where}: missing setting {missing[0]!r}")
        try:
            settings = cls(**data)
            settings.check()
        except (UsageError, TypeError) as exc:
            raise UsageError(f"{where}: {exc}") from None
        return settings


class RulesField:
    """The `rules` field's value as Rules (the settings keep its one spelling)."""

    @property
    def rule_set(self) -> Rules:
        return parse_rules(getattr(self, "rules"))  # noqa: B009 - a mixin's field


class JobSettings(Settings, RulesField):
    """Settings of a job that plays policies on maps (run, tournament, duel): what the one job
    lifecycle (arena_cli.jobs.runner.FolderJob) asks of them. Each has `lidar` and
    `observability` fields."""

    @property
    def map_names(self) -> tuple[str, ...]:
        raise NotImplementedError

    def roles(self) -> dict[str, str]:
        """Each policy spec by the name its info file records it under."""
        raise NotImplementedError

    def folder_name(self) -> str:
        """The default folder's name after its time (results/<UTC time>-<name>)."""
        raise NotImplementedError


def _seed(help: str) -> Any:
    return setting(help, 0, low=0, high=MAX_SEED)


def _max_steps(help: str) -> Any:
    return setting(help, None, low=1, high=MAX_STEPS)


OBSERVABILITY_HELP = (
    "full: every position; fused: enemies as last seen by either robot; lidar: as the "
    "simulated lidar and its fusion estimate them; camera: as seen in each robot's forward "
    "90-degree cone."
)
RULES_HELP = (
    "stag-hunt: a match ends at the first 2 vs 1 (the paper's game); combat: robots have "
    "health and shoot, and a match is played until a team is out or time runs out, won on "
    "health; options combat:health=N,damage=N,hit=P."
)


def _rules() -> Any:
    return setting(RULES_HELP, STAG_HUNT.text)


LIDAR_HELP = (
    "Lidar settings over the map's, NAME=VALUE pairs: beams, range, robot_radius, "
    "noise_scale, dropout (e.g. beams=400,dropout=0.05); used by lidar observability."
)


@dataclass(frozen=True)
class RunSettings(JobSettings):
    """Everything that decides a run's results."""

    blue: str = setting("Blue policy spec, e.g. astar.")
    red: str = setting("Red policy spec, e.g. dqn:model1.pt.")
    map: str = setting(
        "A shipped map's name, a map file, gen:N (a generated map), or a suite: gen:A..B, a "
        "folder or a glob (the same rounds and seeds on each map).",
        DEFAULT_MAP,
    )
    rounds: int = setting("Rounds.", 5, low=1, high=MAX_ROUNDS)
    matches: int = setting("Matches per round.", 100, low=1, high=MAX_MATCHES)
    seed: int = _seed("Base seed of every match.")
    max_steps: int | None = _max_steps("Steps before a timeout [default: the map's].")
    observability: Observability = setting(OBSERVABILITY_HELP, Observability.FULL)
    lidar: str = setting(LIDAR_HELP, "")
    rules: str = _rules()
    trace: bool = setting("Also write trace.jsonl.", False)
    batch: int = setting("Matches per chunk.", BATCH, low=1, high=MAX_BATCH)
    # a suite's maps, written out (`map` then holds the suite as given); empty for one map,
    # and then left out of the JSON, so that a run on one map keeps its files and fingerprint
    maps: tuple[str, ...] = setting("The maps of a suite, one a name.", (), flag="--map")

    def check_together(self) -> None:
        if self.maps and len(self.maps) < 2:
            raise UsageError(
                f"--map {shown(self.map)}: a suite of one map is that map; give it as --map NAME"
            )
        if self.total > MAX_TOTAL_MATCHES:
            maps = f" x {len(self.maps)} maps" if self.maps else ""
            raise UsageError(
                f"--rounds x --matches{maps} is {self.total:,} matches; "
                f"at most {MAX_TOTAL_MATCHES:,} in one run"
            )

    def to_json(self) -> dict[str, Any]:
        data = super().to_json()
        if not data["maps"]:
            del data["maps"]
        return data

    @property
    def total(self) -> int:
        return self.rounds * self.matches * len(self.map_names)

    @property
    def map_names(self) -> tuple[str, ...]:
        return self.maps or (self.map,)

    def roles(self) -> dict[str, str]:
        return {"blue": self.blue, "red": self.red}

    def folder_name(self) -> str:
        """The specs, and the observability if not full (a full and a lidar run of one
        matchup must not look alike)."""
        name = f"{spec_label(self.blue)}-vs-{spec_label(self.red)}"
        if self.observability != Observability.FULL:
            name += f"-{self.observability}"
        return name


@dataclass(frozen=True)
class TournamentSettings(JobSettings):
    """Everything that decides a tournament's results."""

    specs: tuple[str, ...] = setting("Two or more policy specs.", low=2, flag="policy spec")
    format: Format = setting(
        "round-robin: every pair of specs; gauntlet: the first spec against each of the others.",
        Format.ROUND_ROBIN,
    )
    maps: tuple[str, ...] = setting(
        "A shipped map's name, a map file, gen:N (a generated map), or a suite: gen:A..B, a "
        f"folder or a glob; repeat for several [default: {DEFAULT_MAP}].",
        (DEFAULT_MAP,),
        low=1,
        flag="--map",
    )
    pairs: int = setting(
        "Colour-swapped spawn pairs per pairing and map.", 100, low=1, high=MAX_MATCHES
    )
    seed: int = _seed("Base seed of the spawns.")
    max_steps: int | None = _max_steps("Steps before a timeout [default: each map's].")
    observability: Observability = setting(OBSERVABILITY_HELP, Observability.FULL)
    lidar: str = setting(LIDAR_HELP, "")
    rules: str = _rules()
    batch: int = setting("Spawn pairs per chunk.", BATCH, low=1, high=MAX_BATCH)
    bootstrap: int = setting(
        "Bootstrap resamples for the rating intervals.", BOOTSTRAP, low=1, high=MAX_BOOTSTRAP
    )

    def check_together(self) -> None:
        if self.total > MAX_TOTAL_MATCHES:
            raise UsageError(f"this tournament would play over {MAX_TOTAL_MATCHES:,} matches")

    def pairings(self) -> list[tuple[int, int]]:
        n = len(self.specs)
        if self.format is Format.GAUNTLET:
            return [(0, j) for j in range(1, n)]
        return list(combinations(range(n), 2))

    @property
    def total(self) -> int:
        return 2 * self.pairs * len(self.pairings()) * len(self.maps)

    @property
    def map_names(self) -> tuple[str, ...]:
        return self.maps

    def roles(self) -> dict[str, str]:
        return {s: s for s in self.specs}

    def folder_name(self) -> str:
        return f"tournament-{len(self.specs)}-policies"


@dataclass(frozen=True)
class DuelSettings(JobSettings):
    """Everything that decides a duel's results."""

    a: str = setting("Policy spec A.", flag="policy A")
    b: str = setting("Policy spec B.", flag="policy B")
    maps: tuple[str, ...] = setting(
        TournamentSettings.__dataclass_fields__["maps"].metadata["help"],
        (DEFAULT_MAP,),
        low=1,
        flag="--map",
    )
    sprt: tuple[float, float] | None = setting(
        "ELO0,ELO1: stop when A is at least ELO1 stronger (H1) or at most ELO0 (H0).", None
    )
    alpha: float = setting("SPRT false positive rate.", 0.05, low=0, high=0.5, open_bounds=True)
    beta: float = setting("SPRT false negative rate.", 0.05, low=0, high=0.5, open_bounds=True)
    max_pairs: int = setting(
        "With --sprt: stop at this many pairs a map without a decision (exit 3).",
        20_000,
        low=1,
        high=MAX_MATCHES,
    )
    pairs: int = setting(
        "Without --sprt: pairs to play, on each map.", 100, low=1, high=MAX_MATCHES
    )
    seed: int = _seed("Base seed of the spawns.")
    max_steps: int | None = _max_steps("Steps before a timeout [default: each map's].")
    observability: Observability = setting(OBSERVABILITY_HELP, Observability.FULL)
    lidar: str = setting(LIDAR_HELP, "")
    rules: str = _rules()
    batch: int = setting("Spawn pairs per chunk.", BATCH, low=1, high=MAX_BATCH)

    def check_together(self) -> None:
        if spec_key(self.a) == spec_key(self.b):
            # its verdict is known without a match (H0 for any ELO0 >= 0): a typo, not a test
            raise UsageError(f"a duel of {self.a} against itself: give two different specs")
        if self.sprt is not None:
            if any(_finite(x) and abs(x) > MAX_ELO for x in self.sprt):
                raise UsageError(
                    f"--sprt bounds must lie within +-{MAX_ELO} Elo, got {shown(self.sprt)}"
                )
            if (
                len(self.sprt) != 2
                or not all(_finite(x) for x in self.sprt)
                or not self.sprt[0] < self.sprt[1]
            ):
                raise UsageError(f"--sprt needs ELO0,ELO1 with ELO0 < ELO1, got {shown(self.sprt)}")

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
            rules=self.rules,
            batch=self.batch,
            bootstrap=1,
        )

    @property
    def map_names(self) -> tuple[str, ...]:
        return self.maps

    def roles(self) -> dict[str, str]:
        return {"a": self.a, "b": self.b}

    def folder_name(self) -> str:
        return f"duel-{spec_label(self.a)}-vs-{spec_label(self.b)}"


@dataclass(frozen=True)
class Execution(Settings):
    """How a job is played, which never changes its results: workers, backend, time limits."""

    workers: int = setting("Worker processes.", 1, low=1, high=MAX_WORKERS)
    policy_timeout: float = setting(
        "Seconds one call into a policy may take before it counts as a crash.",
        DEFAULT_POLICY_TIMEOUT_S,
        low=MIN_POLICY_TIMEOUT_S,
        high=MAX_POLICY_TIMEOUT_S,
    )
    backend: Backend = setting(
        "local: this machine's processes; dask: a Dask cluster (the dask extra).", Backend.LOCAL
    )
    scheduler: str | None = setting(
        "With --backend dask: the scheduler's address, e.g. tcp://host:8786 "
        "[default: a local cluster of --workers processes].",
        None,
    )

    def check_together(self) -> None:
        if self.scheduler is not None and self.backend is not Backend.DASK:
            raise UsageError("--scheduler goes with --backend dask")


@dataclass(frozen=True)
class BaselineSettings(Settings):
    """A baseline file's own settings (`arena check`); each matchup is a RunSettings."""

    level: float = setting(
        "Significance level of the regression tests, Holm-corrected over every test.",
        0.01,
        low=0,
        high=1,
        flag="level",
    )
    min_effect: float = setting(
        "Smallest drop in a success rate that counts as worse.",
        0.0,
        low=0,
        high=1,
        flag="min_effect",
    )


def spec_key(spec: str) -> str:
    """A policy spec as two are compared: the name and every option and value without the
    spaces around them, and `NAME:` as `NAME` (`astar: safe=3 ` and `astar:safe=3` name
    one policy; spaces inside a value, as in a file's name, count)."""
    name, _, arg = spec.partition(":")
    options = ["=".join(part.strip() for part in option.split("=")) for option in arg.split(",")]
    arg = ",".join(options)
    return f"{name.strip()}:{arg}" if arg else name.strip()


def spec_label(spec: str) -> str:
    """A policy spec as part of a folder name: `dqn:model1.pt` -> `dqn_model1`."""
    name = Path(spec).name
    for suffix in FILE_SUFFIXES:
        name = name.removesuffix(suffix)
    return "".join(c if c.isalnum() or c in "-_.=" else "_" for c in name)[:40]


FILE_SUFFIXES = (".pt", ".zip")  # a checkpoint's suffix says nothing about the policy


def flag_of(f: Field[Any]) -> str:
    """The name a field's messages give it: its option, as the user types it."""
    return f.metadata.get("flag") or "--" + f.name.replace("_", "-")


def option_help(cls: type, name: str) -> str:
    """The help text of a settings field, for the command line."""
    return cls.__dataclass_fields__[name].metadata["help"]


def option_limits(cls: type, name: str) -> dict[str, Any]:
    """typer's min= and max= for a settings field (none for an open interval, which typer
    cannot say: `check` refuses its ends, with the field's one message)."""
    meta = cls.__dataclass_fields__[name].metadata
    if meta["open"] or typing.get_origin(_kind(cls, name).base) is tuple:
        return {}
    return {k: meta[k] for k in ("min", "max") if meta[k] is not None}


@dataclass(frozen=True)
class _Kind:
    base: Any  # str, int, float, bool, an Enum, or tuple
    optional: bool
    sequence: bool

    @property
    def enum(self) -> type[Enum] | None:
        return self.base if isinstance(self.base, type) and issubclass(self.base, Enum) else None


@functools.cache
def _kind(cls: type, name: str) -> _Kind:
    """What a field holds, from its annotation (`int | None`, `tuple[str, ...]`, an enum)."""
    hint = typing.get_type_hints(cls)[name]
    args = typing.get_args(hint)
    optional = isinstance(hint, types.UnionType) and type(None) in args
    if optional:
        hint = next(a for a in args if a is not type(None))
    sequence = typing.get_origin(hint) is tuple
    return _Kind(hint, optional, sequence)


def _check_field(settings: Settings, f: Field[Any], kind: _Kind) -> None:
    value, flag, meta = getattr(settings, f.name), flag_of(f), f.metadata
    if f.name == "lidar":
        check_lidar(value, getattr(settings, "observability", None))
    elif f.name == "rules":
        try:
            parse_rules(value, flag)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    elif kind.enum is not None or (kind.optional and value is None):
        return  # an enum was checked as it was made
    elif kind.sequence and typing.get_args(kind.base) == (str, Ellipsis):
        check_texts(flag, value, meta["min"], spec_key if f.name == "specs" else str)
    elif kind.sequence:
        return  # a pair (the duel's --sprt): its class checks it
    elif kind.base is str:
        if not isinstance(value, str) or not value.strip():
            raise UsageError(f"{flag} must be a non-empty text, got {shown(value)}")
    elif kind.base is bool:
        if not isinstance(value, bool):
            raise UsageError(f"{flag} must be true or false, got {shown(value)}")
    elif kind.base is int:
        check_int(flag, value, meta["min"], meta["max"])
    elif kind.base is float:
        check_number(flag, value, meta["min"], meta["max"], meta["open"])


def check_texts(flag: str, value: Any, fewest: int | None, key: Callable[[str], str] = str) -> None:
    """A tuple of non-empty texts, each given once (as `key` compares them), at least
    `fewest` of them."""
    if not isinstance(value, tuple) or not all(isinstance(v, str) and v.strip() for v in value):
        raise UsageError(f"{flag} must be a list of non-empty texts")
    if fewest is not None and len(value) < fewest:
        count = {1: "one", 2: "two"}.get(fewest, f"{fewest:,}")
        plural = "s" if fewest > 1 and not flag.startswith("-") else ""
        raise UsageError(f"give at least {count} {flag}{plural}, got {len(value)}")
    keys = [key(v) for v in value]
    seen = [v for i, v in enumerate(value) if keys[i] in keys[:i]]
    if seen:
        first = value[keys.index(key(seen[0]))]
        also = "" if first == seen[0] else f" (as {first!r})"
        raise UsageError(f"{flag} {seen[0]!r} is given twice{also}; give each once")


def check_number(flag: str, value: Any, low: float, high: float, open_bounds: bool) -> float:
    """A finite number (not a bool) within [low, high], or (low, high) if open_bounds."""
    ok = _finite(value)
    if open_bounds:
        if not ok or not low < value < high:
            raise UsageError(
                f"{flag} must be a number between {low:g} and {high:g}, got {shown(value)}"
            )
    elif not ok or not low <= value <= high:
        raise UsageError(f"{flag} must be a number from {low:g} to {high:,g}, got {shown(value)}")
    return value


def shown(value: Any) -> str:
    """A value read back from a file, as a message shows it: in full if short, else said in
    words (a 5,000-digit integer cannot even be printed, and a long text would flood the
    line)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"a number of about {int(abs(value).bit_length() * 0.30103) + 1:,} digits"
    if isinstance(value, tuple | list) and any(
        isinstance(v, int) and abs(v) > 10**30 for v in value
    ):
        return "a list with a number of over 30 digits"
    text = repr(value)
    return text if len(text) <= 60 else f"a {type(value).__name__} of {len(text):,} characters"


def _finite(x: Any) -> bool:
    """A number that is not a bool, not NaN or infinite, and fits a float (a JSON integer of
    400 digits is refused, not an OverflowError)."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return False
    return abs(x) <= 1e300 if isinstance(x, int) else math.isfinite(x)


def fingerprint_of(settings: dict[str, Any]) -> str:
    """sha256 of a job's settings as JSON (keys sorted): what its files carry."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def without_defaults(settings: dict[str, Any]) -> dict[str, Any]:
    """The settings without an empty `lidar` and without stag-hunt `rules`, so that jobs from
    before `--lidar` and `--rules` existed, and jobs without them, keep their files and
    fingerprints."""
    if not settings.get("lidar"):
        settings.pop("lidar", None)
    if settings.get("rules") == STAG_HUNT.text:
        settings.pop("rules")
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
