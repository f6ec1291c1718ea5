"""`arena check`: replay recorded matchups and flag a team whose success rate got worse.

Each team's successes are compared match by match with its reference's (an exact one-sided
McNemar test, Holm-corrected over the file). Design: docs/baselines.md#ci-baselines-arena-check
"""

from __future__ import annotations

import csv
import hashlib
import io
import re
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from arena_cli import __version__
from arena_cli.base import atomic, safeyaml
from arena_cli.base.errors import ArenaError, UsageError
from arena_cli.base.limits import MAX_FILE_BYTES
from arena_cli.base.rules import STAG_HUNT, parse_rules
from arena_cli.engine.prepare import read_map
from arena_cli.jobs import chunks
from arena_cli.jobs.backends import backend_for
from arena_cli.jobs.chunks import Job, Matchup
from arena_cli.jobs.run import MixedStepsError, Run
from arena_cli.jobs.runner import POOLED, check_distinct_maps, map_labels, pinned
from arena_cli.jobs.settings import BaselineSettings, Execution, RunSettings
from arena_cli.stats.intervals import holm, mcnemar_one_sided, paired_difference_ci
from arena_cli.world.lidar_options import check_overrides, show

TEAMS = ("blue", "red")
SETTING_KEYS = (
    "blue",
    "red",
    "map",
    "rounds",
    "matches",
    "seed",
    "max_steps",
    "observability",
    "lidar",
    "rules",
)
MATCHUP_KEYS = {"name", "reference", *SETTING_KEYS}
FILE_KEYS = {"level", "min_effect", "matchups"}
REFERENCE_COLUMNS = ("round", "match", "seed", "blue_success", "red_success", "outcome")
SUITE_REFERENCE_COLUMNS = ("map", *REFERENCE_COLUMNS)  # a matchup over several maps
VERDICTS = ("same", "better", "worse", "changed")


class BaselineError(UsageError):
    """A baseline file that cannot be read (exit 2)."""


@dataclass
class BaselineMatchup:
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
    map: str = ""  # a matchup over a suite: one map's label, or "all" (pooled); else ""

    @property
    def shown(self) -> str:
        """The matchup as a line names it: with its map, for one map of a suite."""
        return f"{self.matchup} on {self.map}" if self.map not in ("", POOLED) else self.matchup

    def to_json(self) -> dict[str, Any]:
        on = {"map": self.map} if self.map else {}  # a baseline on one map: as it always was
        return {
            "matchup": self.matchup,
            **on,
            "team": self.team,
            "baseline_rate": self.baseline,
            "current_rate": self.current,
            "difference": self.current - self.baseline,
            "difference_ci95": list(self.ci),
            "losses": self.losses,
            "gains": self.gains,
            "matches": self.n,
            "p_value": self.p_adjusted,
            "verdict": self.verdict,
        }


@dataclass
class Baseline:
    path: Path
    level: float
    min_effect: float
    matchups: list[BaselineMatchup]
    raw: dict[str, Any] = field(repr=False)

    def files(self) -> list[Path]:
        """The baseline file and its matchups' reference CSVs."""
        folder = self.path.parent
        return [self.path, *(folder / outcomes_name(self, m.name) for m in self.matchups)]


# (round, match), or (map, round, match) for a suite -> (seed, blue, red success, outcome)
Outcomes = dict[tuple[Any, ...], tuple[int, bool, bool, str]]


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:60]


def outcomes_name(base: Baseline, name: str) -> str:
    return f"{base.path.stem}.{slug(name)}.csv"


def load_baseline(path: Path) -> Baseline:
    where = str(path)
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise BaselineError(f"baseline file {where} not found") from None
    except OSError as exc:
        raise BaselineError(f"{where}: cannot read ({exc.strerror})") from None
    try:
        data = safeyaml.load(raw)
    except safeyaml.YamlRefused as exc:
        raise BaselineError(f"{where}{exc.at}: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("matchups"), list):
        raise BaselineError(f"{where}: a baseline is a mapping with a list of matchups")
    unknown = sorted(str(k) for k in data if k not in FILE_KEYS)
    if unknown:
        raise BaselineError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(FILE_KEYS))})"
        )
    if not data["matchups"]:
        raise BaselineError(f"{where}: the baseline lists no matchups; add at least one")
    given = {k: data[k] for k in ("level", "min_effect") if k in data}
    try:
        own = BaselineSettings.from_json(given, where)
    except UsageError as exc:
        raise BaselineError(str(exc)) from None
    base = Baseline(Path(path), float(own.level), float(own.min_effect), [], data)
    files: dict[str, str] = {}
    for i, item in enumerate(data["matchups"]):
        m = _matchup(item, f"{where}: matchup {i + 1}")
        if m.name in {x.name for x in base.matchups}:
            raise BaselineError(f"{where}: matchup {i + 1}: a second matchup named {m.name!r}")
        csv_name = outcomes_name(base, m.name)
        if csv_name in files:
            raise BaselineError(
                f"{where}: matchups {files[csv_name]!r} and {m.name!r} would share the outcomes "
                f"file {csv_name}; rename one"
            )
        files[csv_name] = m.name
        base.matchups.append(m)
    return base


def _matchup(item: Any, at: str) -> BaselineMatchup:
    if not isinstance(item, dict):
        raise BaselineError(f"{at} is not a mapping")
    bad = sorted(str(k) for k in item if k not in MATCHUP_KEYS)
    if bad:
        raise BaselineError(f"{at}: unknown key {bad[0]!r}")
    for key in ("blue", "red"):
        if not isinstance(item.get(key), str):
            raise BaselineError(f"{at}: {key} must be a policy spec")
    given = {k: item[k] for k in SETTING_KEYS if k in item}
    if isinstance(given.get("lidar"), dict):  # written as a map file writes it
        try:
            given["lidar"] = show(check_overrides(given["lidar"]))
        except ValueError as exc:
            raise BaselineError(f"{at}: {exc}") from None
    if isinstance(given.get("map"), str):
        given.update(suite_maps(given["map"], at))
    try:
        settings = RunSettings.from_json(given, at)
    except UsageError as exc:
        raise BaselineError(str(exc)) from None
    name = item.get("name")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise BaselineError(f"{at}: name must be a non-empty text")
    name = name or f"{settings.blue} vs {settings.red} on {settings.map}"
    if not slug(name):
        raise BaselineError(f"{at}: name {name!r} needs a letter or digit (it names a file)")
    reference = item.get("reference")
    if reference is not None and not isinstance(reference, dict):
        raise BaselineError(f"{at}: reference must be a mapping (record one with --update)")
    return BaselineMatchup(name, settings, reference)


def suite_maps(name: str, at: str) -> dict[str, Any]:
    """A matchup's `map` that names a suite (gen:A..B, a folder, a glob): its maps written
    out, as `arena run --map` writes them; nothing for one map."""
    from arena_cli.world.generate import expand_suites

    try:
        names = expand_suites([name])
    except UsageError as exc:
        raise BaselineError(f"{at}: {exc}") from None
    return {"maps": list(names)} if len(names) > 1 else {"map": names[0]}


def play_matchups(
    base: Baseline,
    execution: Execution,
    on_matchup: Callable[[str], None] | None = None,
) -> dict[str, Outcomes]:
    """Every matchup played afresh: (round, match) -> (seed, blue, red success, outcome)."""
    results = {}
    timeout = execution.policy_timeout
    # the run's own checks of its inputs, every matchup's before any plays: a bad map or spec
    # is one line, as in arena run
    prepared = []
    for m in base.matchups:
        with _in_matchup(base, m):
            prepared.append((m, *Run.inputs(m.settings, timeout)))
    for m, s, sources, described in prepared:
        labels = map_labels(sources)
        matchups = tuple(
            Matchup(
                s.blue,
                s.red,
                source.sha256,
                s.max_steps,
                s.observability,
                label=f"matchup {m.name}" + (f" on {label}" if s.maps else ""),
                rules=s.rule_set,
            )
            for source, label in zip(sources, labels, strict=True)
        )
        job = Job({x.sha256: x for x in sources}, matchups, timeout, pinned(described))
        # the plan of arena run on these maps: the same chunks, so the same matches
        todo = chunks.map_by_map(len(sources), s.rounds, s.matches, s.batch, s.seed)
        n_chunks = chunks.n_map_by_map(len(sources), s.rounds, s.matches, s.batch)
        out: Outcomes = {}
        for outcome in backend_for(execution, n_chunks).play(job, todo):
            if outcome.failure:
                raise ArenaError(outcome.failure)
            label = labels[outcome.chunk.matchup]
            for r in outcome.records:
                key = (label, r.round, r.match) if s.maps else (r.round, r.match)
                out[key] = (r.seed, r.blue_success, r.red_success, r.outcome)
        # in plan order (map by map), whatever order the workers finished in
        place = {label: k for k, label in enumerate(labels)}
        results[m.name] = dict(
            sorted(out.items(), key=lambda kv: (place[kv[0][0]], *kv[0][1:]) if s.maps else kv[0])
        )
        if on_matchup:
            on_matchup(m.name)
    return results


@contextmanager
def _in_matchup(base: Baseline, m: BaselineMatchup) -> Iterator[None]:
    """A suite's maps of different max_steps, said as the other errors of a matchup are."""
    try:
        yield
    except MixedStepsError as exc:
        at = f"{base.path}: matchup {base.matchups.index(m) + 1}"
        raise BaselineError(
            f"{at}: map: {exc.given}: {exc.detail}; give max_steps: for them all"
        ) from None


def read_reference(
    base: Baseline, m: BaselineMatchup
) -> dict[tuple[Any, ...], tuple[int, bool, bool]]:
    """A matchup's reference outcomes, checked against the file's record and the matchup."""
    ref = m.reference
    if not ref or not isinstance(ref.get("outcomes"), str):
        raise BaselineError(
            f"{base.path}: matchup {m.name!r} has no reference run; record "
            f"one with arena check {base.path} --update"
        )
    name = ref["outcomes"]
    if Path(name).name != name or name in ("", ".", ".."):
        raise BaselineError(
            f"{base.path}: matchup {m.name!r}: outcomes must be a file name "
            f"beside the baseline, got {name!r}"
        )
    if name != outcomes_name(base, m.name):
        raise BaselineError(
            f"{base.path}: matchup {m.name!r}: its outcomes file is named {name!r}, not "
            f"{outcomes_name(base, m.name)!r} (another matchup's?); record it with --update"
        )
    csv_path = base.path.parent / name
    try:
        with open(csv_path, "rb") as handle:
            raw = handle.read(64 * MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise BaselineError(f"{csv_path}: the outcomes of {m.name!r} are missing") from None
    except OSError as exc:
        raise BaselineError(f"{csv_path}: cannot read ({exc.strerror})") from None
    recorded = ref.get("outcomes_sha256")
    if recorded is not None and recorded != hashlib.sha256(raw).hexdigest():
        raise BaselineError(
            f"{csv_path}: its sha256 differs from the one {base.path} records "
            "(edited, or an --update that did not finish); record again with "
            "--update"
        )
    s = m.settings
    table = _parse_reference(raw, csv_path, m)
    expected: set[tuple[Any, ...]] = {(r, i) for r in range(s.rounds) for i in range(s.matches)}
    if s.maps:  # every map the file names (compared with the maps played, before any play)
        labels = reference_maps(table)
        expected = {(label, *k) for label in labels for k in expected}
    if set(table) != expected:
        maps = f" x {len(labels)} maps" if s.maps else ""
        raise BaselineError(
            f"{csv_path}: {len(table)} outcomes, not the {len(expected)} "
            f"matches (rounds x matches{maps}) of {m.name!r}"
        )
    from arena_cli.base.seeds import match_seed

    for (*_map, r, i), (seed, *_rest) in table.items():
        if seed != match_seed(s.seed, r, i):
            raise BaselineError(
                f"{csv_path}: round {r} match {i} has seed {seed}, not the seed "
                f"{m.name!r} plays there (was the file edited?)"
            )
    return table


def reference_maps(table: dict[tuple[Any, ...], Any]) -> list[str]:
    """The map labels of a suite's reference outcomes, in the file's order."""
    return list(dict.fromkeys(k[0] for k in table))


def _parse_reference(
    raw: bytes, csv_path: Path, m: BaselineMatchup
) -> dict[tuple[Any, ...], tuple[int, bool, bool]]:
    """(round, match) -> (seed, blue, red success); over a suite, (map, round, match): its
    rows have the map first."""
    bad = BaselineError(f"{csv_path}: not an outcomes CSV that arena check wrote")
    try:
        rows = list(csv.reader(io.StringIO(raw.decode("utf-8"))))
    except (UnicodeDecodeError, csv.Error):
        raise bad from None
    suite = bool(m.settings.maps)
    columns = SUITE_REFERENCE_COLUMNS if suite else REFERENCE_COLUMNS
    other = REFERENCE_COLUMNS if suite else SUITE_REFERENCE_COLUMNS
    if rows and tuple(rows[0]) == other:
        raise _other_shape(csv_path, m, rows)
    if not rows or tuple(rows[0]) != columns:
        raise bad
    table: dict[tuple[Any, ...], tuple[int, bool, bool]] = {}
    flag = {"1": True, "0": False}
    for full in rows[1:]:
        if len(full) != len(columns):
            raise bad
        on, row = (full[:1], full[1:]) if suite else ([], full)
        if row[3] not in flag or row[4] not in flag:
            raise bad  # successes are written 1 and 0; TRUE/FALSE is a spreadsheet's re-save
        try:
            key = (*on, int(row[0]), int(row[1]))
            table[key] = (int(row[2]), flag[row[3]], flag[row[4]])
        except ValueError:
            raise bad from None
    if len(table) != len(rows) - 1:
        raise BaselineError(f"{csv_path}: a match is listed twice")
    return table


def _other_shape(csv_path: Path, m: BaselineMatchup, rows: list[list[str]]) -> BaselineError:
    """A reference recorded on a suite for a matchup on one map now, or the other way round."""
    s = m.settings
    if s.maps:
        return BaselineError(
            f"{csv_path}: the reference of {m.name!r} was played on one map, and its map: "
            f"{s.map} is a suite of {len(s.maps)} maps now; record it with --update"
        )
    import os

    from arena_cli.world.generate import generated_seed
    from arena_cli.world.mapfile import shipped_maps

    labels = list(dict.fromkeys(row[0] for row in rows[1:] if row))
    shown = ", ".join(labels[:5]) + (", ..." if len(labels) > 5 else "")
    known = s.map in shipped_maps() or generated_seed(s.map) is not None
    how = (
        "record it with --update"
        if known or Path(s.map).exists()
        else f"no such file or folder from {os.getcwd()}, where arena check reads a folder or "
        "glob: run it from the folder it was recorded in, or record it with --update"
    )
    return BaselineError(
        f"{csv_path}: the reference of {m.name!r} was played on {len(labels)} maps ({shown}), "
        f"and its map: {s.map} is one map now; {how}"
    )


def check_maps(base: Baseline, m: BaselineMatchup, ref: dict[tuple[Any, ...], Any]) -> None:
    """A suite's maps now, as the files label them, against its reference's: before any play."""
    if not m.settings.maps:
        return
    s = m.settings
    sources = [read_map(name, s.lidar) for name in s.map_names]
    check_distinct_maps(sources, s.map_names)
    with _in_matchup(base, m):
        Run.completed(s, sources)  # one max_steps for every map, or one line now
    now, before = map_labels(sources), reference_maps(ref)
    if now == before:
        return
    gone = [x for x in before if x not in now]
    new = [x for x in now if x not in before]
    parts = [f"gone: {', '.join(gone)}"] * bool(gone) + [f"new: {', '.join(new)}"] * bool(new)
    what = "; ".join(parts) or "the same maps in another order"
    raise BaselineError(
        f"{base.path}: matchup {m.name!r}: its map: {s.map} is not the suite its reference "
        f"was played on ({what}); record it with --update"
    )


def compare(
    base: Baseline,
    execution: Execution | None = None,
    on_matchup: Callable[[str], None] | None = None,
) -> list[Verdict]:
    refs = {m.name: read_reference(base, m) for m in base.matchups}  # all checked first
    for m in base.matchups:
        check_maps(base, m, refs[m.name])
    played = play_matchups(base, execution or Execution(), on_matchup)
    verdicts = []
    for m in base.matchups:
        ref, now = refs[m.name], played[m.name]
        assert set(ref) == set(now)  # the same maps (check_maps), rounds and matches
        if not m.settings.maps:
            verdicts += _verdicts(m.name, "", sorted(ref), ref, now)
            continue
        # the pooled test first, then one a map: all of them in the Holm correction
        verdicts += _verdicts(m.name, POOLED, list(ref), ref, now)
        for label in dict.fromkeys(k[0] for k in ref):
            verdicts += _verdicts(m.name, label, [k for k in ref if k[0] == label], ref, now)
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


def _verdicts(
    name: str, label: str, keys: list[tuple[Any, ...]], ref: dict[Any, Any], now: Outcomes
) -> list[Verdict]:
    """Each team's paired comparison over the matches `keys` (one map's, or all of them)."""
    verdicts = []
    for t, team in enumerate(TEAMS):
        before = [ref[k][1 + t] for k in keys]
        after = [now[k][1 + t] for k in keys]
        losses = sum(b and not a for b, a in zip(before, after, strict=True))
        gains = sum(a and not b for b, a in zip(before, after, strict=True))
        n = len(before)
        verdicts.append(
            Verdict(
                name,
                team,
                sum(before) / n,
                sum(after) / n,
                losses,
                gains,
                n,
                mcnemar_one_sided(losses, gains),
                mcnemar_one_sided(gains, losses),
                ci=paired_difference_ci(losses, gains, n),
                map=label,
            )
        )
    return verdicts


def under_rules(base: Baseline, rules: str, recording: bool) -> None:
    """`arena check --rules R`: every matchup played under R. A reference recorded under
    other rules is no reference for R, so without --update that is refused; with it, each
    matchup is recorded under R and the file says so (`rules:`), so that a later check plays
    what it recorded."""
    from dataclasses import replace

    try:
        wanted = parse_rules(rules).text
    except ValueError as exc:
        raise BaselineError(str(exc)) from None
    for m, item in zip(base.matchups, base.raw["matchups"], strict=True):
        if m.settings.rules == wanted:
            continue
        if not recording:
            raise BaselineError(
                f"{base.path}: matchup {m.name!r} is recorded under {m.settings.rules} rules, "
                f"not {wanted}: record it under {wanted} with --update --rules {wanted}"
            )
        m.settings = replace(m.settings, rules=wanted)
        if wanted == STAG_HUNT.text:
            item.pop("rules", None)
        else:
            item["rules"] = wanted


def update(
    base: Baseline,
    execution: Execution | None = None,
    on_matchup: Callable[[str], None] | None = None,
) -> None:
    """Record a fresh reference run of every matchup: all of it, or (if stopped) none of it.

    Every matchup is played before anything is written; then each CSV is written aside, the
    new files are renamed into place and the YAML, which records each CSV's sha256, last,
    with Ctrl-C and SIGTERM held back meanwhile.
    """
    played = play_matchups(base, execution or Execution(), on_matchup)
    staged: list[tuple[Path, bytes]] = []
    for m, item in zip(base.matchups, base.raw["matchups"], strict=True):
        name = outcomes_name(base, m.name)
        lines = io.StringIO()
        writer = csv.writer(lines, lineterminator="\n")
        writer.writerow(SUITE_REFERENCE_COLUMNS if m.settings.maps else REFERENCE_COLUMNS)
        rows = list(played[m.name].items())  # in plan order
        for key, (seed, b, red, outcome) in rows:
            writer.writerow([*key, seed, int(b), int(red), outcome])
        data = lines.getvalue().encode()
        staged.append((base.path.parent / name, data))
        n = len(rows)
        item["reference"] = {
            "blue_success_rate": round(sum(v[1] for _, v in rows) / n, 6),
            "red_success_rate": round(sum(v[2] for _, v in rows) / n, 6),
            "outcomes": name,
            "outcomes_sha256": hashlib.sha256(data).hexdigest(),
            "arena_version": __version__,
            "recorded_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
    header = (
        "# arena check baseline: matchups and their reference runs.\n"
        "# Re-record every reference with: arena check THIS_FILE --update\n"
    )
    staged.append((base.path, (header + yaml.safe_dump(base.raw, sort_keys=False)).encode()))
    # every file written aside first; only then renamed, the YAML last, signals held back
    with atomic.staged([path for path, _ in staged]) as stage:
        for path, data in staged:
            stage(path, data)
        with _signals_held():
            stage.commit()


@contextmanager
def _signals_held() -> Iterator[None]:
    """Deliver Ctrl-C, SIGTERM and SIGHUP only after the block: a few renames, not a hang."""
    held = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (AttributeError, OSError, ValueError):
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
