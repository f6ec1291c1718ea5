"""The report pages: self-contained HTML of a run (settings, summary with intervals, figures,
outcomes, replay players) and of a tournament (standings, the crosstable heat map, pairings).

The functions take what a report shows (report_models) and return one page with its style
inline and its figures as base64 PNG. Every text that comes from a user (policy specs, map
names, titles) is escaped here, by the few builders below that every cell goes through.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from pathlib import Path

from arena_cli import __version__
from arena_cli.base import atomic
from arena_cli.jobs.results import RoundSummary
from arena_cli.jobs.standings import Crosstable, Pairing, Standing
from arena_cli.output.replay_player import player_assets, player_fragment
from arena_cli.output.report_figures import (
    colormap,
    crosstable_png,
    outcomes_figure,
    rates_figure,
)
from arena_cli.output.report_models import RunReport, TournamentReport
from arena_cli.output.templates import asset_text, fill_template

# What a person reads over the tables' columns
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


# -- run report -----------------------------------------------------------------------------------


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
        (
            '<p class="note">Under the combat rules a team succeeds in a match when it wins it '
            "(the other team out, or more health at max_steps); a draw is no team's success. "
            "Intervals are 95% Wilson score intervals.</p>"
            if info.rules.startswith("combat")
            else '<p class="note">A team succeeds in a match when it gets the 2 vs 1 first (a '
            "draw counts for both). Intervals are 95% Wilson score intervals.</p>"
        ),
        _summary_table(report.summary),
    ]
    if rounds:
        names = {"blue": info.blue, "red": info.red}
        body.append(
            _figure(
                rates_figure(rounds, pooled, names),
                "Success rate per round, with 95% intervals; the dashed lines and "
                "bands are the pooled rate over all rounds.",
            )
        )
    body += ["<h2>Outcomes</h2>", _outcomes_table(pooled or _pool(rounds))]
    if len(rounds) > 1:
        body.append(_figure(outcomes_figure(rounds), "Outcomes per round."))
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
            body.append(player_fragment(report.arena, [pick.match], player_id=f"replay-{k + 1}"))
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
        "timeout); 2v1_rate the share of matches in which the policy got the "
        + ("first 2 vs 1 (the combat rules play on after it)" if report.combat else "2 vs 1")
        + ".</p>",
        _standings_table(standings),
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
    body += ["<h2>Pairings</h2>", _pairings_table(report.pairings)]
    return _page(report.title, "\n".join(body), "")


def write_tournament_report(report: TournamentReport, out_path: Path | str) -> Path:
    """Write tournament_report_html(report) atomically."""
    atomic.write_text(Path(out_path), tournament_report_html(report))
    return Path(out_path)


def _standings_table(standings: Sequence[Standing]) -> str:
    rows = [
        (
            [
                str(s.rank),
                s.policy,
                _rating(s.rating),
                _rating(s.ci_low),
                _rating(s.ci_high),
                f"{s.score:g}",
                str(s.matches),
                _pct(s.rate_2v1),
            ],
            "",
        )
        for s in standings
    ]
    return _table(STANDINGS_SHOWN, rows, "standings", text_columns=(1,))


def _pairings_table(pairings: Sequence[Pairing]) -> str:
    rows = [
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
        for p in pairings
    ]
    return _table(PAIRINGS_SHOWN, rows, "pairings", text_columns=(0, 1, 2))


def _reorder(table: Crosstable, order: Sequence[str]) -> Crosstable:
    """Rows and columns in standings order, then any policy the standings do not list."""
    names = list(table.policies)
    ranked = [p for p in order if p in names] + [p for p in names if p not in order]
    idx = [names.index(p) for p in ranked]
    return Crosstable(ranked, [[table.score[i][j] for j in idx] for i in idx])


def _crosstable_table(table: Crosstable) -> str:
    header = ("policy", *[str(k + 1) for k in range(len(table.policies))])
    cmap = colormap()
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


# -- shared building blocks -----------------------------------------------------------------------


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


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


def league_report_html(
    title: str,
    settings: Iterable[tuple[str, str]],
    entrants: Sequence[tuple[str, str, str, str]],
    standings: Sequence[Standing],
    by_map: Sequence[tuple[str, Sequence[Standing]]],
    history: Sequence[tuple[str, int, dict[str, float]]],
) -> str:
    """A league's page: settings, standings, each map's, the entrants (name, spec,
    fingerprint, state) and the rating history (label, matches, ratings by name)."""
    from arena_cli.output.report_figures import history_figure

    body = ["<h2>Settings</h2>", _settings_table(settings)]
    body += [
        "<h2>Standings</h2>",
        '<p class="note">Bradley-Terry ratings of every stored match (Elo scale) with their 95% '
        "bootstrap intervals over spawn pairs, as arena tournament fits them.</p>",
        _standings_table(standings),
    ]
    if len(history) > 1:
        body += [
            "<h2>Rating history</h2>",
            _figure(
                history_figure(history),
                "Each entrant's rating fitted on the matches stored before each entrant "
                "joined, and now.",
            ),
        ]
    body += [
        "<h2>Entrants</h2>",
        _table(
            ("name", "spec", "fingerprint", "state"),
            [(list(row), "") for row in entrants],
            "entrants",
            text_columns=(0, 1, 2, 3),
        ),
    ]
    for label, rows in by_map:
        body += [f"<h3>On {_e(label)}</h3>", _standings_table(rows)]
    return _page(title, "\n".join(body), "")
