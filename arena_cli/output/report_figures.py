"""The report's figures, drawn with matplotlib (imported only inside these functions): a run's
success rates and outcomes per round, a tournament's crosstable heat map. Each is PNG bytes,
the same bytes for the same data. Text from a user is escaped for matplotlib's mathtext.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import Any

from arena_cli.jobs.results import RoundSummary
from arena_cli.jobs.standings import Crosstable
from arena_cli.output.style import OUTCOME_COLOURS, STYLE


def rates_figure(
    rounds: Sequence[RoundSummary], pooled: RoundSummary | None, names: Mapping[str, str]
) -> bytes:
    """Each team's success rate per round with its 95% interval, over the pooled rate."""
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


def outcomes_figure(rounds: Sequence[RoundSummary]) -> bytes:
    """The outcomes of each round, stacked."""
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
    cmap = colormap()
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


def colormap() -> Any:
    """Pink (loses) to green (wins), white-ish at 50%: readable for red-green colour blindness."""
    from matplotlib import colormaps

    return colormaps["PiYG"]


def _mpl(text: str) -> str:
    """Text for matplotlib: a `$` would start mathtext (and can make savefig raise)."""
    return text.replace("$", r"\$")


def _short(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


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


def history_figure(history: Sequence[tuple[str, int, dict[str, float]]]) -> bytes:
    """Each entrant's rating at each point of a league's history (label, matches, ratings)."""
    fig = _new_figure(7.0, 3.6)
    ax = fig.add_subplot()
    names = list(dict.fromkeys(n for _, _, ratings in history for n in ratings))
    x = list(range(len(history)))
    for name in names:
        ys = [ratings.get(name) for _, _, ratings in history]
        at = [(i, y) for i, y in zip(x, ys, strict=True) if y is not None]
        ax.plot([i for i, _ in at], [y for _, y in at], marker="o", label=_mpl(_short(name, 30)))
    ax.set_xticks(x, [_mpl(_short(f"{label} ({n})", 24)) for label, n, _ in history])
    ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    ax.set_ylabel("rating (Elo)")
    ax.set_xlabel("before each entrant joined (matches then), and now")
    ax.axhline(0, color="0.8", lw=0.8)
    ax.legend(fontsize=7, loc="best")
    return _png(fig)
