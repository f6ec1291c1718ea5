"""A finished (or interrupted) run's folder, read back to be watched or reported on.

Everything in a run folder is read as untrusted: run.json's settings are validated as a
resume validates them, every matches.csv row is checked against the rules, and a trace line
must agree with its matches.csv row and follow the rules (legal moves, no 2 vs 1 before the
last step, the recorded outcome on it). A run without trace.jsonl is replayed from the seed
with fresh policies, and the replay must end as matches.csv says (outcome and steps), so a
policy that is not deterministic, or a checkpoint that changed, is caught instead of drawn.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena_cli import __version__
from arena_cli.base.errors import ArenaError, RunDirError
from arena_cli.base.rules import Rules
from arena_cli.jobs.results import MatchRecord, outcome_words, read_matches, read_trace
from arena_cli.jobs.rundir import checked_folder, not_a_folder, read_info_json
from arena_cli.world.mapfile import valid_name

if TYPE_CHECKING:
    import numpy as np

    from arena_cli.jobs.settings import RunSettings
    from arena_cli.world.arena import Arena

SHA256_RE = re.compile(r"[0-9a-f]{64}")  # a map record's layout hash


class ReplayMismatch(ArenaError):
    """A match replayed from its seed did not end as the run recorded it."""


@dataclass(frozen=True)
class Found:
    """A matches.csv row and its place among the data rows (0-based: its trace.jsonl line)."""

    index: int
    record: MatchRecord
    map: str = ""  # its map's label in a run over several maps ("" on one map)

    @property
    def key(self) -> tuple[str, int, int] | tuple[int, int]:
        """(map, round, match) in a run over several maps, else (round, match)."""
        rec = self.record
        return (self.map, rec.round, rec.match) if self.map else (rec.round, rec.match)


@dataclass
class MatchIndex:
    """What one pass over matches.csv finds; every choice keeps the first in (round, match)
    order on a tie."""

    count: int = 0
    first: Found | None = None
    wanted: Found | None = None  # the row asked for by (round, match) or (map, round, match)
    first_blue_fail: Found | None = None
    first_red_fail: Found | None = None
    first_draw: Found | None = None
    worst: Found | None = None  # the match blue failed with the most steps
    longest: Found | None = None


@dataclass(frozen=True)
class RunInfo:
    """A run's settings as a report shows them: a key/value table (`rows`)."""

    blue: str
    red: str
    map: str
    rounds: int
    matches: int  # per round
    seed: int
    observability: str = "full"
    status: str = "complete"  # complete | interrupted | failed
    arena_version: str = __version__
    max_steps: int | None = None
    extra: Mapping[str, str] = field(default_factory=dict)  # more rows, shown after these
    rules: str = "stag-hunt"

    def rows(self) -> list[tuple[str, str]]:
        rows = [
            ("blue policy", self.blue),
            ("red policy", self.red),
            ("map", self.map),
            ("rounds", str(self.rounds)),
            ("matches per round", str(self.matches)),
            ("base seed", str(self.seed)),
            ("observability", self.observability),
        ]
        if self.max_steps is not None:
            rows.append(("max steps", str(self.max_steps)))
        if self.rules != "stag-hunt":
            rows.append(("rules", self.rules))
        rows += [("status", self.status), ("arena version", self.arena_version)]
        return rows + [(str(k), str(v)) for k, v in self.extra.items()]

    @classmethod
    def from_run_json(cls, info: Mapping[str, Any]) -> RunInfo:
        """From a parsed run.json (settings, map, status, arena_version, ...)."""
        s = info.get("settings", {})
        extra: dict[str, str] = {}
        if s.get("lidar"):
            extra["lidar settings"] = str(s["lidar"])
        m = info.get("map", {})
        if isinstance(m, Mapping):
            for key in ("source", "sha256"):
                if m.get(key):
                    extra[f"map {key}"] = str(m[key])
        for key in ("matches_done", "started_utc", "finished_utc", "failure"):
            if info.get(key) not in (None, ""):
                extra[key.replace("_", " ")] = str(info[key])
        if info.get("command"):
            cmd = info["command"]
            extra["command"] = " ".join(map(str, cmd)) if isinstance(cmd, list) else str(cmd)
        map_name = m.get("name") if isinstance(m, Mapping) else None
        return cls(
            blue=str(s.get("blue", "?")),
            red=str(s.get("red", "?")),
            map=str(map_name or s.get("map", "?")),
            rounds=int(s.get("rounds", 0)),
            matches=int(s.get("matches", 0)),
            seed=int(info.get("base_seed", s.get("seed", 0))),
            observability=str(s.get("observability", "full")),
            status=str(info.get("status", "?")),
            arena_version=str(info.get("arena_version", "?")),
            max_steps=s.get("max_steps"),
            extra=extra,
            rules=str(s.get("rules", "stag-hunt")),
        )


@dataclass
class RunFolder:
    """A run folder's run.json, read and validated; matches.csv and trace.jsonl on demand."""

    path: Path
    info: dict[str, Any]
    settings: RunSettings
    _arenas: dict[str, Arena] = field(default_factory=dict, repr=False)

    @classmethod
    def open(cls, path: Path) -> RunFolder:
        from arena_cli.jobs.settings import RunSettings

        checked_folder(path)
        if not (path / "run.json").is_file():
            raise RunDirError(not_a_folder(path, "run"))
        info = read_info_json(path, "run.json")
        where = str(path / "run.json")
        settings = RunSettings.from_json(info.get("settings"), where)
        if settings.max_steps is None:
            raise RunDirError(f"{where}: max_steps is not recorded; not a run.json arena wrote")
        folder = cls(path, info, settings)
        if folder.several:  # its rows name their maps: a record of each, in the settings' order
            from arena_cli.jobs.runner import check_map_records

            check_map_records(settings.maps, folder.map_records(), folder.cwd, where)
        return folder

    @property
    def several(self) -> bool:
        """A run over several maps (a suite)."""
        return bool(self.settings.maps)

    def map_records(self) -> list[dict[str, Any]]:
        """run.json's record of each map the run played: one, or a suite's."""
        where = self.path / "run.json"
        recorded = self.info.get("maps") if self.several else [self.info.get("map")]
        ok = isinstance(recorded, list) and len(recorded) == len(self.settings.map_names)
        if not ok or not all(
            isinstance(m, dict)
            and isinstance(m.get("sha256"), str)
            and SHA256_RE.fullmatch(m["sha256"])
            and valid_name(m.get("name"))  # it names files: a replay's, the figures'
            for m in recorded  # type: ignore[union-attr]
        ):
            maps = "maps" if self.several else "map"
            raise RunDirError(f"{where}: no record of the {maps} it was played on")
        return recorded  # type: ignore[return-value]

    @property
    def labels(self) -> list[str]:
        """Each map's label, as matches.csv names it (a run over several maps)."""
        from arena_cli.jobs.runner import map_labels

        return map_labels([_Named(m["name"], m["sha256"]) for m in self.map_records()])

    @property
    def cwd(self) -> Any:
        return self.info.get("cwd")

    @property
    def map_name(self) -> str:
        if self.several:
            return self.settings.map  # the suite, as given
        m = self.info.get("map")
        name = m.get("name") if isinstance(m, dict) else None
        return name if isinstance(name, str) and name else self.settings.map

    def run_info(self) -> RunInfo:
        """The run's settings for a report: run.json's own numbers are untrusted, so the rows
        show the validated settings."""
        s = self.settings
        return RunInfo.from_run_json({**self.info, "settings": s.to_json(), "base_seed": s.seed})

    def arena(self, label: str = "") -> Arena:
        """The map a match was played on (`label`: its map in a run over several maps), read
        again and checked against the sha256 that run.json records."""
        if label not in self._arenas:
            from arena_cli.engine.prepare import read_map_at
            from arena_cli.jobs.runner import working_directory

            where = self.path / "run.json"
            k = self.labels.index(label) if self.several else 0
            recorded = self.map_records()[k]
            with working_directory(self.cwd):
                source = read_map_at(
                    str(recorded.get("source", "")),
                    self.settings.map_names[k],
                    self.settings.lidar,
                )
            if source.sha256 != recorded["sha256"]:
                raise RunDirError(
                    f"map {source.source} changed since the run (its sha256 differs from "
                    f"{where}'s): the run's matches cannot be drawn on it"
                )
            self._arenas[label] = source.arena()
        return self._arenas[label]

    # -- matches.csv ----------------------------------------------------------------------------

    def records(self) -> Iterator[Found]:
        """Every matches.csv row, checked against the rules and the settings, in file order."""
        s = self.settings
        assert s.max_steps is not None
        maps = self.labels if self.several else ()
        for k, label, rec in read_matches(
            self.path / "matches.csv", s.max_steps, s.rounds, s.matches, maps, s.rule_set
        ):
            yield Found(k, rec, label)

    def scan(self, wanted: tuple[Any, ...] | None = None) -> MatchIndex:
        """One pass over matches.csv (constant memory, however long the run); `wanted` as
        `Found.key` has it."""
        index = MatchIndex()
        for found in self.records():
            rec = found.record
            index.count += 1
            index.first = index.first or found
            if found.key == wanted:
                index.wanted = found
            if not rec.blue_success:
                index.first_blue_fail = index.first_blue_fail or found
                if index.worst is None or rec.steps > index.worst.record.steps:
                    index.worst = found
            if not rec.red_success:
                index.first_red_fail = index.first_red_fail or found
            if rec.outcome == "draw":
                index.first_draw = index.first_draw or found
            if index.longest is None or rec.steps > index.longest.record.steps:
                index.longest = found
        return index

    # -- one match's positions --------------------------------------------------------------

    def match_title(self, rec: MatchRecord, label: str = "") -> str:
        """How a picture of the match names it: map, round, match and seed."""
        shown = label or self.map_name
        return f"{shown} · round {rec.round} · match {rec.match} · seed {rec.seed}"

    def load_match(self, found: Found, arena: Arena) -> tuple[np.ndarray, np.ndarray | None, bool]:
        """The match's (steps + 1, 4, 2) positions and, under combat rules, (steps + 1, 4)
        healths: from trace.jsonl, or replayed from its seed (then True)."""
        trace = self.path / "trace.jsonl"
        if trace.is_file():
            return *self.traced(trace, found, arena), False
        return *self.replay(found, arena), True

    def traced(
        self, trace: Path, found: Found, arena: Arena
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Positions (and healths) from trace line `found.index`, checked against the row and
        the rules."""
        import numpy as np

        label = found.map if self.several else None
        rules = self.settings.rule_set
        rec = read_trace(trace, found.index, found.record, arena.spec.walls, label, rules)
        positions = np.asarray(rec.positions, dtype=np.int64)
        healths = None if rec.healths is None else np.asarray(rec.healths, dtype=np.int64)
        if healths is None:
            problem = rules_problem(arena, positions, rec.outcome)
        else:
            assert self.settings.max_steps is not None
            problem = combat_problem(arena, positions, healths, rec, rules, self.settings.max_steps)
        if problem:
            where = f"{trace}, line {found.index + 1}"
            raise RunDirError(f"{where}: these positions break the rules ({problem})")
        return positions, healths

    def replay(self, found: Found, arena: Arena) -> tuple[np.ndarray, np.ndarray | None]:
        """Play the match again from its seed with fresh policies; it must end as recorded."""
        from arena_cli.base.codes import FirstTwoVsOne, Outcome
        from arena_cli.base.errors import PolicyFailure
        from arena_cli.base.seeds import match_seed
        from arena_cli.engine.lockstep import PolicyCrash, play_batch
        from arena_cli.engine.registry import describe_policy, make_policy
        from arena_cli.jobs.runner import working_directory

        rec, s = found.record, self.settings
        if rec.seed != match_seed(s.seed, rec.round, rec.match):
            raise RunDirError(
                f"{self.path / 'matches.csv'}: the seed of round {rec.round} match "
                f"{rec.match} is not this run's (the file was edited): cannot replay it"
            )
        timeout = self.policy_timeout()
        with working_directory(self.cwd):  # a relative checkpoint path means what it meant
            policies = {team: make_policy(spec, timeout) for team, spec in self.specs()}
            for team, spec in self.specs():
                self.check_pinned(team, describe_policy(spec, policies[team], timeout))
            try:
                result = play_batch(
                    arena,
                    policies["blue"],
                    policies["red"],
                    [rec.seed],
                    observability=s.observability,
                    max_steps=s.max_steps,
                    trace=True,
                    timeout=timeout,
                    rules=s.rule_set,
                )
            except PolicyCrash as crash:
                spec = s.blue if crash.team == "blue" else s.red
                raise PolicyFailure(
                    f"policy {spec} ({crash.team}) {crash.detail} while replaying round "
                    f"{rec.round} match {rec.match} from its seed"
                ) from None
        outcome, steps = Outcome(int(result.outcome[0])).label, int(result.steps[0])
        combat_differs = result.health is not None and (
            result.health[0].tolist(),
            FirstTwoVsOne(int(result.first_2v1[0])).label,
            int(result.first_2v1_step[0]),
        ) != (rec.health, rec.first_2v1, rec.first_2v1_step)
        if combat_differs and (outcome, steps) == (rec.outcome, rec.steps):
            raise ReplayMismatch(
                f"round {rec.round} match {rec.match} replayed from its seed ends after "
                f"{steps} steps as matches.csv records, but with other health or another "
                "first 2 vs 1: a policy is not deterministic or changed since the run (run "
                "with --trace to record positions)"
            )
        if (outcome, steps) != (rec.outcome, rec.steps):
            raise ReplayMismatch(
                f"round {rec.round} match {rec.match} replayed from its seed ends in "
                f"{outcome_words(outcome)} after {steps} steps, but matches.csv records "
                f"{outcome_words(rec.outcome)} after {rec.steps}: a policy is not "
                "deterministic or changed since the run (run with --trace to record positions)"
            )
        healths = None if result.health_trace is None else result.healths(0)
        return result.positions(arena, 0), healths

    def specs(self) -> list[tuple[str, str]]:
        return [("blue", self.settings.blue), ("red", self.settings.red)]

    def policy_timeout(self) -> float:
        from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S, MAX_POLICY_TIMEOUT_S

        execution = self.info.get("execution")
        t = execution.get("policy_timeout") if isinstance(execution, dict) else None
        ok = isinstance(t, int | float) and not isinstance(t, bool)
        return float(t) if ok and 0 < t <= MAX_POLICY_TIMEOUT_S else DEFAULT_POLICY_TIMEOUT_S

    def check_pinned(self, team: str, now: dict[str, Any]) -> None:
        """A checkpoint whose sha256 differs from run.json's cannot replay the run's matches."""
        policies = self.info.get("policies")
        then = policies.get(team) if isinstance(policies, dict) else None
        before = then.get("sha256") if isinstance(then, dict) else None
        if isinstance(before, str) and now.get("sha256") != before:
            raise RunDirError(
                f"the {team} checkpoint {now.get('spec')} changed since the run (its sha256 "
                f"differs from {self.path / 'run.json'}'s): its matches cannot be replayed"
            )


@dataclass(frozen=True)
class _Named:
    name: str
    sha256: str


def rules_problem(arena: Arena, positions: np.ndarray, outcome: str) -> str | None:
    """What is wrong with a traced match, or None: every move one cell or none, no 2 vs 1
    before the last step, and on the last step the recorded outcome."""
    import numpy as np

    from arena_cli.engine.lockstep import two_vs_one

    moves = np.abs(np.diff(positions, axis=0)).sum(axis=2)
    if (moves > 1).any():
        t, robot = (int(v) for v in np.argwhere(moves > 1)[0])
        return f"robot {robot + 1} jumps more than one cell at step {t + 1}"
    blue, red = two_vs_one(arena.attack, arena.ids(positions))
    early = np.flatnonzero((blue | red)[:-1])
    if len(early):  # a match ends at its first 2 vs 1
        return f"a 2 vs 1 at step {int(early[0])}, before the match ended"
    final = {(True, False): "blue", (False, True): "red", (True, True): "draw"}.get(
        (bool(blue[-1]), bool(red[-1])), "timeout"
    )
    if final != outcome:
        return f"the last step shows {outcome_words(final)}, not {outcome_words(outcome)}"
    return None


def combat_problem(
    arena: Arena,
    positions: np.ndarray,
    healths: np.ndarray,
    record: MatchRecord,
    rules: Rules,
    max_steps: int,
) -> str | None:
    """What is wrong with a traced combat match, or None: the referee, step by step and
    robot by robot (docs/rules.md section 12), written apart from the engine's batched step
    so that each checks the other. Hits are drawn again from the match's seed."""
    import numpy as np

    from arena_cli.base.seeds import SeedChild, child_sequence

    rng = None
    if not rules.hits_for_sure:
        rng = np.random.default_rng(child_sequence(record.seed, SeedChild.COMBAT))
    ids = arena.ids(positions).tolist()
    health = [rules.health] * 4
    if healths[0].tolist() != health:
        return "the robots do not start with full health"
    first, first_at = "none", 0
    steps = len(ids) - 1
    blue_out = red_out = False
    for t in range(1, steps + 1):
        now = ids[t]
        for robot in range(4):
            if positions[t, robot].tolist() != positions[t - 1, robot].tolist():
                if health[robot] == 0:
                    return f"robot {robot + 1} moves at step {t} while out"
                if abs(positions[t, robot] - positions[t - 1, robot]).sum() > 1:
                    return f"robot {robot + 1} jumps more than one cell at step {t}"
        if len(set(now)) < 4:
            return f"two robots share a cell at step {t}"

        attacks = [
            [
                bool(health[i] > 0 and health[j] > 0 and arena.attack[now[i], now[j]])
                for j in range(4)
            ]
            for i in range(4)
        ]
        blue = any(attacks[0][e] and attacks[1][e] for e in (2, 3))
        red = any(attacks[2][e] and attacks[3][e] for e in (0, 1))
        if first == "none" and (blue or red):
            first, first_at = ("both" if blue and red else "blue" if blue else "red"), t
        hits = rng.random(4) < rules.hit if rng is not None else [True] * 4
        lost = [0] * 4
        for robot in range(4):
            enemies = (2, 3) if robot < 2 else (0, 1)
            aimed = [e for e in enemies if attacks[robot][e]]
            if aimed and hits[robot]:
                target = min(aimed, key=lambda e: (health[e], e))
                lost[target] += rules.damage
        health = [max(h - d, 0) for h, d in zip(health, lost, strict=True)]
        if healths[t].tolist() != health:
            return f"the health after step {t} is {healths[t].tolist()}, the rules give {health}"
        blue_out, red_out = health[0] == health[1] == 0, health[2] == health[3] == 0
        if (blue_out or red_out) and t < steps:
            return f"a team is out at step {t}, but the match goes on"
    if steps != max_steps and not (blue_out or red_out):
        return f"the match ends after {steps} steps with both teams in"
    if (first, first_at) != (record.first_2v1, record.first_2v1_step):
        return f"the first 2 vs 1 is {first} at step {first_at}, not as recorded"
    return None
