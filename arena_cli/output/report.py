"""Self-contained HTML report pages: a run's, and a tournament's.

The functions take data already read (the dataclasses below; `from_row` and `from_run_json`
parse the CSV rows and run.json that arena writes) and return one HTML page with its style
inline, its figures as base64 PNG (matplotlib, imported only inside the figure functions) and,
for a run, replay players of a few matches. Every text that comes from a user (policy specs,
map names, titles) is escaped, for HTML and for matplotlib's mathtext.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arena_cli import __version__
from arena_cli.base import atomic
from arena_cli.output.replay import STYLE, ReplayMatch, asset_text, fill_template, player_assets
from arena_cli.output.replay import player_fragment as _player_fragment
from arena_cli.world.arena import Arena

OUTCOME_COLOURS = {
    "blue": STYLE["blue"],
    "red": STYLE["red"],
    "draw": "#8e6bbf",
    "timeout": "#9a9a92",
}
# The CSV columns a report reads (its readers check each file against them) ...
SUMMARY_HEADER = (
    "round",
    "matches",
    "blue_success_rate",
    "red_success_rate",
    "draws",
    "timeouts",
    "blue_ci_low",
    "blue_ci_high",
    "red_ci_low",
    "red_ci_high",
    "mean_steps",
)
STANDINGS_HEADER = ("rank", "policy", "rating", "ci_low", "ci_high", "score", "matches", "2v1_rate")
PAIRINGS_HEADER = (
    "map",
    "a",
    "b",
    "pairs",
    "matches",
    "a_score",
    "b_score",
    "a_2v1_rate",
    "b_2v1_rate",
    "draws",
    "timeouts",
)
# ... and what a person reads over them
SUMMARY_SHOWN = (
    "round",
    "matches",
    "blue success %",
    "red success %",
    "draws",
    "timeouts",
    "blue 95% CI low",
    "blue 95% CI high",
    "red 95% CI low",
    "red 95% CI high",
    "mean steps",
)
STANDINGS_SHOWN = (
    "rank",
    "policy",
    "rating (Elo)",
    "95% CI low",
    "95% CI high",
    "score",
    "matches",
    "2 vs 1 %",
)
PAIRINGS_SHOWN = (
    "map",
    "policy A",
    "policy B",
    "spawn pairs",
    "matches",
    "A score %",
    "B score %",
    "A 2 vs 1 %",
    "B 2 vs 1 %",
    "draws",
    "timeouts",
)


# -- inputs -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunInfo:
    """A run's settings, shown as a key/value table at the top of its report."""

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
        )


@dataclass(frozen=True)
class RoundSummary:
    """One row of summary.csv: a round, or the pooled row `all`. Rates are fractions 0-1."""

    round: int | str
    matches: int
    blue_success_rate: float
    red_success_rate: float
    draws: int
    timeouts: int
    blue_ci_low: float
    blue_ci_high: float
    red_ci_low: float
    red_ci_high: float
    mean_steps: float
    blue_wins: int | None = None  # outcome "blue" (None: derived from the rates and draws)
    red_wins: int | None = None

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> RoundSummary:
        """From a summary.csv row as csv.DictReader gives it (strings), or from numbers."""
        r = row["round"]
        label: int | str = int(r) if str(r).strip().lstrip("-").isdigit() else str(r)
        opt = {
            k: int(float(row[k])) for k in ("blue_wins", "red_wins") if row.get(k) not in (None, "")
        }
        floats = (
            "blue_success_rate",
            "red_success_rate",
            "blue_ci_low",
            "blue_ci_high",
            "red_ci_low",
            "red_ci_high",
            "mean_steps",
        )
        return cls(
            round=label,
            matches=int(float(row["matches"])),
            draws=int(float(row["draws"])),
            timeouts=int(float(row["timeouts"])),
            **{k: float(row[k]) for k in floats},
            **opt,
        )

    @property
    def pooled(self) -> bool:
        return not isinstance(self.round, int)

    def outcome_counts(self) -> dict[str, int]:
        """Matches that ended blue, red, draw, timeout (a success is a win or a draw)."""
        blue = self.blue_wins
        if blue is None:
            blue = round(self.blue_success_rate * self.matches) - self.draws
        red = self.red_wins
        if red is None:
            red = round(self.red_success_rate * self.matches) - self.draws
        return {"blue": blue, "red": red, "draw": self.draws, "timeout": self.timeouts}


@dataclass(frozen=True)
class ReplayPick:
    """A match shown with a player in a run report, under a heading that says why."""

    label: str  # e.g. "first match blue failed"
    match: ReplayMatch


@dataclass(frozen=True)
class RunReport:
    """Everything a run report shows; `arena` is needed only when there are replays."""

    info: RunInfo
    summary: Sequence[RoundSummary]  # rounds in order, then (optionally) the pooled `all`
    replays: Sequence[ReplayPick] = ()
    arena: Arena | None = None
    title: str | None = None  # default: "arena run: BLUE vs RED on MAP"
    # lines shown above the players: how they were made, or why one is missing
    replay_notes: Sequence[str] = ()


@dataclass(frozen=True)
class Standing:
    """One row of a tournament's standings (standings.csv).

    `score` is points, as standings.csv holds them: 1 a win, 0.5 a draw or a timeout, out of
    `matches`. The rating and its interval are None when no pair was complete (standings.csv
    leaves them empty). `two_v_one_rate` is a fraction 0-1.
    """

    rank: int
    policy: str
    rating: float | None
    ci_low: float | None
    ci_high: float | None
    score: float
    matches: int
    two_v_one_rate: float  # the column "2v1_rate"

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> Standing:
        def rating(key: str) -> float | None:
            text = str(row[key]).strip()
            return None if text == "" else float(text)

        return cls(
            rank=int(float(row["rank"])),
            policy=str(row["policy"]),
            rating=rating("rating"),
            ci_low=rating("ci_low"),
            ci_high=rating("ci_high"),
            score=float(row["score"]),
            matches=int(float(row["matches"])),
            two_v_one_rate=float(row["2v1_rate"]),
        )


@dataclass(frozen=True)
class Pairing:
    """One pairing of two policies on one map. Scores and rates are fractions 0-1.

    `a_score` is a's share of the pairing's points (so a_score + b_score is 1 when every
    point is given out); it is what the crosstable shows when none is given.
    """

    map: str
    a: str
    b: str
    pairs: int
    matches: int
    a_score: float
    b_score: float
    a_2v1_rate: float
    b_2v1_rate: float
    draws: int
    timeouts: int

    @classmethod
    def from_row(cls, row: Mapping[str, Any]) -> Pairing:
        """From a pairings.csv row as tournament.py writes it.

        That file's a_score and b_score are points (a's and b's share of the pairing's
        `matches` points), so they are divided by `matches` here; the rates are fractions.
        """
        n = {k: int(float(row[k])) for k in ("pairs", "matches", "draws", "timeouts")}
        games = n["matches"]
        scores = {k: float(row[k]) / games if games else 0.0 for k in ("a_score", "b_score")}
        rates = {k: float(row[k]) for k in ("a_2v1_rate", "b_2v1_rate")}
        return cls(map=str(row["map"]), a=str(row["a"]), b=str(row["b"]), **scores, **rates, **n)


@dataclass(frozen=True)
class Crosstable:
    """score[i][j]: policy i's score share (0-1) against policy j; None where none was played."""

    policies: Sequence[str]
    score: Sequence[Sequence[float | None]]

    def __post_init__(self) -> None:
        n = len(self.policies)
        if len(self.score) != n or any(len(row) != n for row in self.score):
            raise ValueError(f"a crosstable of {n} policies needs an {n} x {n} score table")

    @classmethod
    def from_pairings(cls, pairings: Iterable[Pairing], policies: Sequence[str]) -> Crosstable:
        """Each pair's score share over all its pairings (every map), weighted by matches."""
        index = {p: i for i, p in enumerate(policies)}
        n = len(policies)
        points = [[0.0] * n for _ in range(n)]
        weight = [[0] * n for _ in range(n)]
        for p in pairings:
            if p.a not in index or p.b not in index or p.matches <= 0:
                continue
            i, j = index[p.a], index[p.b]
            points[i][j] += p.a_score * p.matches
            points[j][i] += p.b_score * p.matches
            weight[i][j] += p.matches
            weight[j][i] += p.matches
        score = [
            [points[i][j] / weight[i][j] if weight[i][j] else None for j in range(n)]
            for i in range(n)
        ]
        return cls(list(policies), score)


@dataclass(frozen=True)
class TournamentReport:
    """Everything a tournament report shows. Without a crosstable, it comes from the pairings."""

    standings: Sequence[Standing]
    pairings: Sequence[Pairing]
    crosstable: Crosstable | None = None
    settings: Sequence[tuple[str, str]] = ()  # key/value rows shown first (maps, seeds, ...)
    title: str = "arena tournament"


# -- run report -----------------------------------------------------------------------------------


def pick_replays(matches: Sequence[ReplayMatch], limit: int = 3) -> list[ReplayPick]:
    """The first match each team failed in (no 2 vs 1), then the first draw: at most `limit`.

    `matches` in run order (round, then match). A timeout is a failure of both teams, so it
    may answer for both.
    """
    wanted: list[tuple[str, Callable[[ReplayMatch], bool]]] = [
        ("first match blue failed", lambda m: m.outcome in ("red", "timeout")),
        ("first match red failed", lambda m: m.outcome in ("blue", "timeout")),
        ("first draw", lambda m: m.outcome == "draw"),
    ]
    picks: list[ReplayPick] = []
    for label, test in wanted:
        found = next((m for m in matches if test(m)), None)
        if found is None:
            continue
        same = next((p for p in picks if p.match is found), None)
        if same is not None:  # one match, two reasons: one player, both headings
            picks[picks.index(same)] = ReplayPick(
                f"{same.label}; {label.removeprefix('first ')}", found
            )
        else:
            picks.append(ReplayPick(label, found))
    return picks[:limit]


def run_report_html(report: RunReport) -> str:
    """The run report page: settings, summary with intervals, figures, outcomes, replays."""
    info = report.info
    title = report.title or f"arena run: {info.blue} vs {info.red} on {info.map}"
    rounds = [r for r in report.summary if not r.pooled]
    pooled = next((r for r in report.summary if r.pooled), None)
    body = [
        "<h2>Settings</h2>",
        _settings_table(info.rows()),
        "<h2>Success rates</h2>",
        '<p class="note">A team succeeds in a match when it gets the 2 vs 1 first (a draw '
        "counts for both). Intervals are 95% Wilson score intervals.</p>",
        _summary_table(report.summary),
    ]
    if rounds:
        names = {"blue": info.blue, "red": info.red}
        body.append(
            _figure(
                _rates_figure(rounds, pooled, names),
                "Success rate per round, with 95% intervals; the dashed lines and "
                "bands are the pooled rate over all rounds.",
            )
        )
    body += ["<h2>Outcomes</h2>", _outcomes_table(pooled or _pool(rounds))]
    if len(rounds) > 1:
        body.append(_figure(_outcomes_figure(rounds), "Outcomes per round."))
    head = ""
    if report.replays or report.replay_notes:
        body.append("<h2>Replays</h2>")
        body += [f'<p class="note">{_e(note)}</p>' for note in report.replay_notes]
    if report.replays:
        if report.arena is None:
            raise ValueError("a run report with replays needs the arena to draw them on")
        head = player_assets()
        body.append(
            '<p class="note">Click a player, then use space to play and pause, the '
            "arrow keys to step.</p>"
        )
        for k, pick in enumerate(report.replays):
            heading = pick.label + (f": {pick.match.title}" if pick.match.title else "")
            body.append(f"<h3>{_e(heading)}</h3>")
            body.append(_player_fragment(report.arena, [pick.match], player_id=f"replay-{k + 1}"))
    return _page(title, "\n".join(body), head)


def write_run_report(report: RunReport, out_path: Path | str) -> Path:
    """Write run_report_html(report) atomically."""
    atomic.write_text(Path(out_path), run_report_html(report))
    return Path(out_path)


def _pool(rounds: Sequence[RoundSummary]) -> RoundSummary:
    """A pooled row when the summary has none (outcome counts only; intervals are not pooled)."""
    n = sum(r.matches for r in rounds)
    counts = [r.outcome_counts() for r in rounds]
    blue_s = sum(c["blue"] + c["draw"] for c in counts)
    red_s = sum(c["red"] + c["draw"] for c in counts)
    return RoundSummary(
        "all",
        n,
        blue_s / n if n else 0.0,
        red_s / n if n else 0.0,
        sum(r.draws for r in rounds),
        sum(r.timeouts for r in rounds),
        0.0,
        1.0,
        0.0,
        1.0,
        sum(r.mean_steps * r.matches for r in rounds) / n if n else 0.0,
        sum(c["blue"] for c in counts),
        sum(c["red"] for c in counts),
    )


def _summary_table(rows: Sequence[RoundSummary]) -> str:
    body = []
    for r in rows:
        cells = [
            str(r.round),
            str(r.matches),
            _pct(r.blue_success_rate),
            _pct(r.red_success_rate),
            str(r.draws),
            str(r.timeouts),
            _pct(r.blue_ci_low),
            _pct(r.blue_ci_high),
            _pct(r.red_ci_low),
            _pct(r.red_ci_high),
            f"{r.mean_steps:.1f}",
        ]
        body.append((cells, "pooled" if r.pooled else ""))
    return _table(SUMMARY_SHOWN, body, "summary")


def _outcomes_table(row: RoundSummary) -> str:
    counts = row.outcome_counts()
    n = row.matches or 1
    body = [([name, str(k), _pct(k / n)], "") for name, k in counts.items()]
    body.append((["all", str(row.matches), _pct(1.0 if row.matches else 0.0)], "pooled"))
    return _table(("outcome", "matches", "share"), body, "outcomes", text_columns=(0,))


def _rates_figure(
    rounds: Sequence[RoundSummary], pooled: RoundSummary | None, names: Mapping[str, str]
) -> bytes:
    fig = _new_figure(max(5.5, min(11.0, 3.5 + 0.5 * len(rounds))), 3.6)
    ax = fig.subplots()
    xs = list(range(len(rounds)))
    for team, shift in (("blue", -0.09), ("red", 0.09)):
        rate = [getattr(r, f"{team}_success_rate") for r in rounds]
        low = [getattr(r, f"{team}_ci_low") for r in rounds]
        high = [getattr(r, f"{team}_ci_high") for r in rounds]
        err = [
            [max(0.0, v - lo) * 100 for v, lo in zip(rate, low, strict=True)],
            [max(0.0, hi - v) * 100 for v, hi in zip(rate, high, strict=True)],
        ]
        label = _mpl(f"{team}: {_short(names[team], 40)}")
        ax.errorbar(
            [x + shift for x in xs],
            [v * 100 for v in rate],
            yerr=err,
            fmt="o",
            color=STYLE[team],
            ms=6,
            capsize=4,
            lw=1.6,
            label=label,
            zorder=3,
        )
        if pooled is not None:
            lo, hi = getattr(pooled, f"{team}_ci_low"), getattr(pooled, f"{team}_ci_high")
            ax.axhspan(lo * 100, hi * 100, color=STYLE[team], alpha=0.08, lw=0, zorder=1)
            ax.axhline(
                getattr(pooled, f"{team}_success_rate") * 100,
                color=STYLE[team],
                ls="--",
                lw=1,
                alpha=0.7,
                zorder=2,
            )
    ax.set_xticks(xs, [_mpl(str(r.round)) for r in rounds])
    ax.set_xlim(-0.5, len(rounds) - 0.5)
    ax.set_ylim(-2, 102)
    ax.set_xlabel("round")
    ax.set_ylabel("success rate (%)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=9)
    return _png(fig)


def _outcomes_figure(rounds: Sequence[RoundSummary]) -> bytes:
    fig = _new_figure(max(5.5, min(11.0, 3.5 + 0.5 * len(rounds))), 3.0)
    ax = fig.subplots()
    xs = list(range(len(rounds)))
    bottom = [0] * len(rounds)
    for name, colour in OUTCOME_COLOURS.items():
        counts = [r.outcome_counts()[name] for r in rounds]
        ax.bar(xs, counts, bottom=bottom, color=colour, width=0.6, label=name)
        bottom = [b + c for b, c in zip(bottom, counts, strict=True)]
    ax.set_xticks(xs, [_mpl(str(r.round)) for r in rounds])
    ax.set_ylim(0, max(r.matches for r in rounds) * 1.02 or 1)
    ax.set_xlabel("round")
    ax.set_ylabel("matches")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    return _png(fig)


# -- tournament report ----------------------------------------------------------------------------


def tournament_report_html(report: TournamentReport) -> str:
    """The tournament report page: standings, the crosstable heat map, per-pairing rates."""
    standings = sorted(report.standings, key=lambda s: s.rank)
    order = [s.policy for s in standings]
    table = report.crosstable
    if table is None:
        names = order + sorted({p for q in report.pairings for p in (q.a, q.b)} - set(order))
        table = Crosstable.from_pairings(report.pairings, names)
    table = _reorder(table, order)
    body = []
    if report.settings:
        body += ["<h2>Settings</h2>", _settings_table(report.settings)]
    body += [
        "<h2>Standings</h2>",
        '<p class="note">Rating (Bradley-Terry, on the Elo scale) with its 95% interval '
        "(ci_low, ci_high); score is points out of matches (1 a win, 0.5 a draw or a "
        "timeout); 2v1_rate the share of matches in which the policy got the 2 vs 1.</p>",
        _table(
            STANDINGS_SHOWN,
            [
                (
                    [
                        str(s.rank),
                        s.policy,
                        _rating(s.rating),
                        _rating(s.ci_low),
                        _rating(s.ci_high),
                        f"{s.score:g}",
                        str(s.matches),
                        _pct(s.two_v_one_rate),
                    ],
                    "",
                )
                for s in standings
            ],
            "standings",
            text_columns=(1,),
        ),
    ]
    if table.policies:
        body += [
            "<h2>Crosstable</h2>",
            '<p class="note">Each cell: the row policy\'s score (%) against the column policy, '
            "over every map. Rows and columns are numbered by rank.</p>",
            _figure(
                crosstable_png(table),
                "Crosstable heat map: row policy's score (%) against the column policy.",
            ),
            "<details><summary>The crosstable as a table</summary>",
            _crosstable_table(table),
            "</details>",
        ]
    body += [
        "<h2>Pairings</h2>",
        _table(
            PAIRINGS_SHOWN,
            [
                (
                    [
                        p.map,
                        p.a,
                        p.b,
                        str(p.pairs),
                        str(p.matches),
                        _pct(p.a_score),
                        _pct(p.b_score),
                        _pct(p.a_2v1_rate),
                        _pct(p.b_2v1_rate),
                        str(p.draws),
                        str(p.timeouts),
                    ],
                    "",
                )
                for p in report.pairings
            ],
            "pairings",
            text_columns=(0, 1, 2),
        ),
    ]
    return _page(report.title, "\n".join(body), "")


def write_tournament_report(report: TournamentReport, out_path: Path | str) -> Path:
    """Write tournament_report_html(report) atomically."""
    atomic.write_text(Path(out_path), tournament_report_html(report))
    return Path(out_path)


def _reorder(table: Crosstable, order: Sequence[str]) -> Crosstable:
    """Rows and columns in standings order, then any policy the standings do not list."""
    names = list(table.policies)
    ranked = [p for p in order if p in names] + [p for p in names if p not in order]
    idx = [names.index(p) for p in ranked]
    return Crosstable(ranked, [[table.score[i][j] for j in idx] for i in idx])


def heat_map(policies: list[str], score: list[list[float | None]]) -> bytes:
    """crosstable.png for a tournament (arena_cli.jobs.tournament.HeatMap)."""
    return crosstable_png(Crosstable(policies, score))


def crosstable_png(table: Crosstable) -> bytes:
    """The crosstable as a heat map (PNG bytes): readable with 8 or more policies."""
    import numpy as np

    n = len(table.policies)
    values = np.array([[np.nan if v is None else 100 * v for v in row] for row in table.score])
    labels = [f"{k + 1}. {_short(p, 26)}" for k, p in enumerate(table.policies)]
    side = max(4.0, 0.45 * n + 1.6)
    # no layout engine: the tight bounding box at saving is enough here, and a tournament
    # draws this figure every time it ends (the layout pass cost a fifth of its time)
    fig = _new_figure(side + 2.6, side, layout=None)
    ax = fig.subplots()
    cmap = _colormap()
    image = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=0, vmax=100)
    ax.set_xticks(range(n), [str(k + 1) for k in range(n)], fontsize=9)
    ax.set_yticks(range(n), [_mpl(s) for s in labels], fontsize=9)
    ax.tick_params(top=True, labeltop=True, bottom=False, labelbottom=False)
    ax.set_xticks(np.arange(-0.5, n, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, n, 1), minor=True)
    ax.grid(which="minor", color="white", lw=1.5)
    ax.tick_params(which="minor", length=0)
    size = max(7.0, min(11.0, 13.0 - 0.3 * n))
    for i in range(n):
        for j in range(n):
            v = values[i, j]
            if np.isnan(v):
                ax.text(j, i, "–", ha="center", va="center", color="#9a9a92", fontsize=size)
                continue
            r, g, b, _ = cmap(v / 100)
            dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
            ax.text(
                j,
                i,
                f"{v:.0f}",
                ha="center",
                va="center",
                fontsize=size,
                color="white" if dark else "#111111",
            )
    bar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    bar.set_label("row policy's score (%)")
    ax.set_xlabel("column policy (by rank)")
    ax.xaxis.set_label_position("top")
    return _png(fig)


def _crosstable_table(table: Crosstable) -> str:
    header = ("policy", *[str(k + 1) for k in range(len(table.policies))])
    cmap = _colormap()
    rows = []
    for k, (name, row) in enumerate(zip(table.policies, table.score, strict=True)):
        cells = [f'<td class="text">{k + 1}. {_e(name)}</td>']
        for v in row:
            if v is None:
                cells.append("<td>–</td>")
            else:
                r, g, b, _ = cmap(v)
                colour = f"#{int(r * 255):02x}{int(g * 255):02x}{int(b * 255):02x}"
                cells.append(f'<td class="heat" style="background:{colour}">{100 * v:.0f}%</td>')
        rows.append(f"<tr>{''.join(cells)}</tr>")
    head = "".join(
        f'<th class="{"text" if i == 0 else ""}">{_e(h)}</th>' for i, h in enumerate(header)
    )
    return (
        f'<div class="table-wrap"><table class="crosstable"><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


def _colormap() -> Any:
    """Pink (loses) to green (wins), white-ish at 50%: readable for red-green colour blindness."""
    from matplotlib import colormaps

    return colormaps["PiYG"]


# -- shared building blocks -----------------------------------------------------------------------


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _mpl(text: str) -> str:
    """Text for matplotlib: a `$` would start mathtext (and can make savefig raise)."""
    return text.replace("$", r"\$")


def _short(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def _rating(x: float | None) -> str:
    return "–" if x is None else f"{x:.1f}"  # None: no complete pair, so no rating


def _table(
    header: Sequence[str],
    rows: Sequence[tuple[Sequence[str], str]],
    cls: str,
    text_columns: Sequence[int] = (),
) -> str:
    """An HTML table; every cell is escaped here. rows: (cells, row class)."""

    def cell(tag: str, i: int, v: str) -> str:
        return f'<{tag} class="text">{v}</{tag}>' if i in text_columns else f"<{tag}>{v}</{tag}>"

    # headers may break after an underscore (blue_<wbr>success_<wbr>rate): narrower tables
    head = "".join(cell("th", i, _e(h).replace("_", "_<wbr>")) for i, h in enumerate(header))
    body = "".join(
        (f'<tr class="{row_cls}">' if row_cls else "<tr>")
        + "".join(cell("td", i, _e(v)) for i, v in enumerate(cells))
        + "</tr>"
        for cells, row_cls in rows
    )
    return (
        f'<div class="table-wrap"><table class="{cls}"><thead><tr>{head}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def _settings_table(rows: Iterable[tuple[str, str]]) -> str:
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    return f'<div class="table-wrap"><table class="settings"><tbody>{body}</tbody></table></div>'


def _new_figure(width: float, height: float, layout: str | None = "constrained") -> Any:
    # a bare Figure, not pyplot: no global state, no GUI backend, safe in any thread
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout=layout)


def _png(fig: Any) -> bytes:
    buffer = io.BytesIO()
    # no Software metadata: the same data gives the same bytes, and the page has no URL in it
    fig.savefig(
        buffer,
        format="png",
        dpi=110,
        metadata={"Software": None},
        bbox_inches="tight",
        pad_inches=0.08,
    )  # tight: long tick labels are never cut off
    return buffer.getvalue()


def _figure(png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (
        f'<figure><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{_e(caption)}</figcaption></figure>"
    )


def _page(title: str, body: str, head: str) -> str:
    return fill_template(
        asset_text("report.html"),
        {
            "title": _e(title),
            "version": _e(__version__),
            "css": asset_text("report.css"),
            "head": head,
            "body": body,
        },
    )
