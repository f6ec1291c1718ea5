"""Watching a match in a browser: a self-contained HTML replay player.

The player follows the pattern Kaggle's environments use for their replays: an HTML template
(assets/player.html), the matches embedded as JSON, and a small JavaScript renderer
(assets/player.js) inlined into the page. Nothing is ever loaded from the network.
"""

from __future__ import annotations

import hashlib
import html
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from arena_cli.base import atomic
from arena_cli.output.replay_facts import ReplayMatch, match_facts, outcome_text
from arena_cli.output.style import GEOMETRY, STYLE, default_cell_px
from arena_cli.output.templates import asset_text, fill_template, json_for_script
from arena_cli.world.arena import Arena


def player_data(arena: Arena, matches: Sequence[ReplayMatch], *, fps: float = 8.0) -> dict:
    """The JSON the player reads: the map, the style, and per match its frames' facts."""
    if not matches:
        raise ValueError("a player needs at least one match")
    walls = arena.spec.walls
    out = {
        "version": 1,
        "fps": fps,
        "style": STYLE,
        "geometry": GEOMETRY,
        "cell_px": default_cell_px(arena),
        "map": {
            "name": arena.spec.name,
            "width": arena.width,
            "height": arena.height,
            "walls": ["".join("#" if w else "." for w in row) for row in walls.tolist()],
        },
        "matches": [],
    }
    for m in matches:
        facts = match_facts(arena, m)
        # [t] = 16 bits, bit 4 * i + j: robot i attacks robot j (compact: ~4 bytes a frame)
        weights = (1 << np.arange(16)).reshape(4, 4)
        attacks = (facts.attacks * weights).sum(axis=(1, 2)).tolist()
        catches = [[t, c.team, c.target] for t, cs in enumerate(facts.catches) for c in cs]
        entry = {
            "title": m.title,
            "blue": m.blue,
            "red": m.red,
            "outcome": m.outcome,
            "final": outcome_text(m, facts),
            "positions": m.positions.tolist(),
            "attacks": attacks,
            "catches": catches,
        }
        if m.healths is not None:  # combat rules: each frame's health, bars over the robots
            entry |= {"healths": m.healths.tolist(), "max_health": m.max_health}
        out["matches"].append(entry)
    return out


def player_assets() -> str:
    """The player's <style> and <script>, to put once in a page that holds player fragments."""
    return (
        f"<style>\n{asset_text('player.css')}</style>\n"
        f"<script>\n{asset_text('player.js')}</script>\n"
    )


def player_fragment(
    arena: Arena,
    matches: Sequence[ReplayMatch],
    *,
    fps: float = 8.0,
    include_assets: bool = False,
    player_id: str | None = None,
) -> str:
    """The player as an HTML fragment: a <div> holding its data; player.js builds the rest.

    A page needs player_assets() once (or one fragment with include_assets=True); any number
    of fragments may follow. The default id comes from the data, so the same input gives the
    same page; give `player_id` when a page shows the same matches twice.
    """
    data = json_for_script(player_data(arena, matches, fps=fps))
    pid = player_id or f"arena-player-{hashlib.sha256(data.encode()).hexdigest()[:12]}"
    label = html.escape(f"replay of {len(matches)} match{'es' if len(matches) > 1 else ''}")
    fragment = (
        f'<div class="arena-player" id="{html.escape(pid)}" aria-label="{label}">\n'
        f'<script type="application/json" class="arena-player-data">{data}</script>\n'
        "<noscript>This replay needs JavaScript.</noscript>\n</div>\n"
    )
    return (player_assets() + fragment) if include_assets else fragment


def player_html(
    arena: Arena, matches: Sequence[ReplayMatch], *, title: str | None = None, fps: float = 8.0
) -> str:
    """A whole self-contained page: the player, its script, its style and the matches."""
    if title is None:
        first = matches[0] if matches else None
        title = f"{arena.spec.name}: {first.blue} vs {first.red}" if first else arena.spec.name
    return fill_template(
        asset_text("player.html"),
        {
            "title": html.escape(title),
            "assets": player_assets(),
            "player": player_fragment(arena, matches, fps=fps, player_id="arena-player-1"),
        },
    )


def write_player_html(
    arena: Arena,
    matches: Sequence[ReplayMatch],
    out_path: Path | str,
    *,
    title: str | None = None,
    fps: float = 8.0,
) -> Path:
    """Write player_html(...) atomically; open it in any browser, offline."""
    atomic.write_text(Path(out_path), player_html(arena, matches, title=title, fps=fps))
    return Path(out_path)
