"""`arena check`: replay recorded matchups and flag a team whose success rate got worse.

A baseline file (YAML) lists matchups and, for each, a reference run: both success rates and,
in a CSV beside the file, every match's outcome. The check replays each matchup with the same
seeds, so every match meets the same spawn as in the reference, and compares each team's
successes match by match:

- `same`: every match's success is identical;
- `worse`: the current rate is lower, the drop is at least `min_effect`, and an exact one-sided
  McNemar test on the discordant matches rejects "no change" at `level` after Holm's
  correction over every (matchup, team) test in the file;
- `better`: the same test in the other direction;
- `changed`: some matches differ, but not significantly.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from arena_cli import __version__, atomic
from arena_cli.errors import ArenaError, UsageError
from arena_cli.mapfile import parse_map, resolve_map
from arena_cli.stats import holm, mcnemar_one_sided, paired_difference_ci
from arena_cli.tournament import RunSettings, fresh_policies, plan_chunks, play_chunks

TEAMS = ("blue", "red")
MATCHUP_KEYS = {"name", "blue", "red", "map", "rounds", "matches", "seed", "max_steps",
                "observability", "reference"}  # fmt: skip
FILE_KEYS = {"level", "min_effect", "matchups"}


class BaselineError(UsageError):
    """A baseline file that cannot be read (exit 2)."""


@dataclass
class Matchup:
    name: str
    settings: RunSettings
    reference: dict[str, Any] | None


@dataclass
class Verdict:
    matchup: str
    team: str
    baseline: float
    current: float
    losses: int  # succeeded in the reference, fail now
    gains: int
    n: int
    p_worse: float
    p_better: float
    p_adjusted: float = 1.0
    verdict: str = ""
    ci: tuple[float, float] = (0.0, 0.0)

    def to_json(self) -> dict[str, Any]:
        return {"matchup": self.matchup, "team": self.team, "baseline_rate": self.baseline,
                "current_rate": self.current, "difference": self.current - self.baseline,
                "difference_ci95": list(self.ci), "losses": self.losses, "gains": self.gains,
                "matches": self.n, "p_value": self.p_adjusted, "verdict": self.verdict}  # fmt: skip


@dataclass
class Baseline:
    path: Path
    level: float
    min_effect: float
    matchups: list[Matchup]
    raw: dict[str, Any] = field(repr=False)


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:60]


def load_baseline(path: Path) -> Baseline:
    where = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise BaselineError(f"baseline file {where} not found") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        raise BaselineError(f"{where}{at}: not valid YAML") from None
    if not isinstance(data, dict) or not isinstance(data.get("matchups"), list):
        raise BaselineError(f"{where}: a baseline is a mapping with a list of matchups")
    unknown = set(data) - FILE_KEYS
    if unknown:
        raise BaselineError(f"{where}: unknown key {sorted(unknown)[0]!r} "
                            f"(known: {', '.join(sorted(FILE_KEYS))})")  # fmt: skip
    level = _number(data.get("level", 0.01), f"{where}: level", 0, 1)
    min_effect = _number(data.get("min_effect", 0.0), f"{where}: min_effect", 0, 1)
    matchups, names = [], set()
    for i, item in enumerate(data["matchups"]):
        at = f"{where}: matchup {i + 1}"
        if not isinstance(item, dict):
            raise BaselineError(f"{at} is not a mapping")
        bad = set(item) - MATCHUP_KEYS
        if bad:
            raise BaselineError(f"{at}: unknown key {sorted(bad)[0]!r}")
        for key in ("blue", "red"):
            if not isinstance(item.get(key), str):
                raise BaselineError(f"{at}: {key} must be a policy spec")
        try:
            settings = RunSettings(
                blue=item["blue"], red=item["red"], map=str(item.get("map", "icra2019")),
                rounds=int(item.get("rounds", 1)), matches=int(item.get("matches", 100)),
                seed=int(item.get("seed", 0)), max_steps=item.get("max_steps"),
                observability=str(item.get("observability", "full")),
            )  # fmt: skip
            settings.check()
        except (TypeError, ValueError, UsageError) as exc:
            raise BaselineError(f"{at}: {exc}") from None
        name = str(item.get("name") or f"{settings.blue} vs {settings.red} on {settings.map}")
        if name in names:
            raise BaselineError(f"{at}: a second matchup named {name!r}")
        names.add(name)
        reference = item.get("reference")
        if reference is not None and not isinstance(reference, dict):
            raise BaselineError(f"{at}: reference must be a mapping (record one with --update)")
        matchups.append(Matchup(name, settings, reference))
    return Baseline(Path(path), level, min_effect, matchups, data)


def _number(value: Any, what: str, low: float, high: float) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool) or not low <= value <= high:
        raise BaselineError(f"{what} must be a number from {low} to {high}, got {value!r}")
    return float(value)


def play_matchup(m: Matchup, workers: int) -> dict[tuple[int, int], tuple[int, bool, bool, str]]:
    """(round, match) -> (seed, blue_success, red_success, outcome) of a fresh run."""
    path = resolve_map(m.settings.map)
    raw = path.read_bytes()
    parse_map(raw, str(path))
    fresh_policies(m.settings)  # a bad spec fails here, with its own line
    out = {}
    for outcome in play_chunks(raw, str(path), m.settings, plan_chunks(m.settings), workers):
        if outcome.failure:
            raise ArenaError(f"matchup {m.name}: {outcome.failure}")
        for r in outcome.records:
            out[(r.round, r.match)] = (r.seed, r.blue_success, r.red_success, r.outcome)
    return out


def read_reference(base: Baseline, m: Matchup) -> dict[tuple[int, int], tuple[int, bool, bool]]:
    ref = m.reference
    if not ref or "outcomes" not in ref:
        raise BaselineError(f"{base.path}: matchup {m.name!r} has no reference run; record "
                            f"one with arena check {base.path} --update")  # fmt: skip
    csv_path = base.path.parent / str(ref["outcomes"])
    try:
        with open(csv_path, newline="") as handle:
            rows = list(csv.DictReader(handle))
        table = {
            (int(r["round"]), int(r["match"])):
                (int(r["seed"]), r["blue_success"] == "1", r["red_success"] == "1")
            for r in rows
        }  # fmt: skip
    except FileNotFoundError:
        raise BaselineError(f"{csv_path}: the outcomes of {m.name!r} are missing") from None
    except (KeyError, ValueError, TypeError):
        raise BaselineError(f"{csv_path}: not an outcomes CSV that arena check wrote") from None
    expected = m.settings.rounds * m.settings.matches
    if len(table) != expected or len(rows) != expected:
        raise BaselineError(f"{csv_path}: {len(rows)} outcomes for a matchup of {expected} "
                            "matches")  # fmt: skip
    return table


def compare(base: Baseline, workers: int = 1,
            on_matchup: Callable[[Matchup], None] | None = None) -> list[Verdict]:  # fmt: skip
    verdicts = []
    for m in base.matchups:
        ref = read_reference(base, m)
        now = play_matchup(m, workers)
        for key, (seed, *_rest) in ref.items():
            if key not in now or now[key][0] != seed:
                raise BaselineError(f"{base.path}: matchup {m.name!r} round {key[0]} match "
                                    f"{key[1]} has seed {seed} in the reference; the replay "
                                    "meets other spawns (was the file edited?)")  # fmt: skip
        for t, team in enumerate(TEAMS):
            before = [ref[k][1 + t] for k in sorted(ref)]
            after = [now[k][1 + t] for k in sorted(ref)]
            losses = sum(b and not a for b, a in zip(before, after, strict=True))
            gains = sum(a and not b for b, a in zip(before, after, strict=True))
            n = len(before)
            verdicts.append(Verdict(
                m.name, team, sum(before) / n, sum(after) / n, losses, gains, n,
                mcnemar_one_sided(losses, gains), mcnemar_one_sided(gains, losses),
                ci=paired_difference_ci(losses, gains, n),
            ))  # fmt: skip
        if on_matchup:
            on_matchup(m)
    worse_p = holm([v.p_worse for v in verdicts])
    better_p = holm([v.p_better for v in verdicts])
    for v, pw, pb in zip(verdicts, worse_p, better_p, strict=True):
        drop = v.baseline - v.current
        if v.losses == 0 and v.gains == 0:
            v.verdict, v.p_adjusted = "same", 1.0
        elif drop > 0 and drop >= base.min_effect and pw <= base.level:
            v.verdict, v.p_adjusted = "worse", pw
        elif -drop > 0 and -drop >= base.min_effect and pb <= base.level:
            v.verdict, v.p_adjusted = "better", pb
        else:
            v.verdict, v.p_adjusted = "changed", min(pw, pb)
    return verdicts


def update(base: Baseline, workers: int = 1,
           on_matchup: Callable[[Matchup], None] | None = None) -> None:  # fmt: skip
    """Record a fresh reference run of every matchup into the file and the CSVs beside it."""
    items = base.raw["matchups"]
    for m, item in zip(base.matchups, items, strict=True):
        now = play_matchup(m, workers)
        name = f"{base.path.stem}.{slug(m.name)}.csv"
        rows = [[r, i, seed, int(b), int(red), outcome]
                for (r, i), (seed, b, red, outcome) in sorted(now.items())]  # fmt: skip
        atomic.write_csv(base.path.parent / name,
                         ("round", "match", "seed", "blue_success", "red_success", "outcome"),
                         rows)  # fmt: skip
        n = len(rows)
        item["reference"] = {
            "blue_success_rate": round(sum(r[3] for r in rows) / n, 6),
            "red_success_rate": round(sum(r[4] for r in rows) / n, 6),
            "outcomes": name,
            "arena_version": __version__,
            "recorded_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        if on_matchup:
            on_matchup(m)
    header = ("# arena check baseline: matchups and their reference runs.\n"
              "# Re-record every reference with: arena check THIS_FILE --update\n")  # fmt: skip
    atomic.write_text(base.path, header + yaml.safe_dump(base.raw, sort_keys=False))
