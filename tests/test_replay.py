"""Watching a match: the GIF (frames, pixels, caption, speed) and the HTML player, in a browser.

The browser tests start Debian's `chromium` themselves (set ARENA_CHROMIUM to use another
binary) and skip, saying why, when it is not installed. They open the page from a file with
the player's self-test (#selftest): it steps through every frame of every match with the
player's own buttons and slider, then plays on timers, and writes what it drew into the DOM,
which `--dump-dom` returns once the page's virtual time has run out.
"""

from __future__ import annotations

import html.parser
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.registry import make_policy
from arena_cli.output.replay_facts import ReplayMatch, caption_lines, match_facts
from arena_cli.output.replay_gif import render_frame, write_gif
from arena_cli.output.replay_player import (
    player_assets,
    player_fragment,
    player_html,
    write_player_html,
)
from arena_cli.output.style import GEOMETRY, STYLE
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map

HOSTILE = "<b>\"round\" & </script><!-- '0'</b>"


@pytest.fixture(scope="module")
def arena():
    return build_arena(load_map("icra2019"))


def _outcome(result, row: int) -> str:
    blue, red = bool(result.blue_success[row]), bool(result.red_success[row])
    return "draw" if blue and red else "blue" if blue else "red" if red else "timeout"


def _play(arena, blue: str, red: str, seeds, **kwargs) -> list[ReplayMatch]:
    result = play_batch(
        arena, make_policy(blue), make_policy(red), list(seeds), trace=True, **kwargs
    )
    return [
        ReplayMatch(
            result.positions(arena, k),
            _outcome(result, k),
            blue,
            red,
            f"icra2019 · round 0 · match {k} · seed {s}",
        )
        for k, s in enumerate(seeds)
    ]


@pytest.fixture(scope="module")
def played(arena) -> dict[str, ReplayMatch]:
    """A blue win, a red win and a timeout, all played by the engine with a trace."""
    matches = _play(arena, "astar", "scripted:focus", range(12))
    out = {}
    for team in ("blue", "red"):
        out[team] = next(m for m in matches if m.outcome == team)
    short = _play(arena, "random", "stop", range(6), max_steps=12)
    out["timeout"] = next(m for m in short if m.outcome == "timeout")
    return out


def _px(colour: str) -> tuple[int, int, int]:
    v = int(colour.lstrip("#"), 16)
    return (v >> 16) & 255, (v >> 8) & 255, v & 255


def _close(a, b, tol: int = 2) -> bool:
    return all(abs(int(x) - int(y)) <= tol for x, y in zip(a[:3], b[:3], strict=True))


def _quiet_cell(arena, match: ReplayMatch, step: int) -> tuple[int, int]:
    """A free cell far from every robot, trail and line of frame `step`: plain floor there."""
    pos = match.positions[: step + 1].reshape(-1, 2).astype(float)
    now = match.positions[step].astype(float)
    segments = [(now[i], now[j]) for i in range(4) for j in range(4) if i < j]
    for y, x in np.argwhere(~arena.spec.walls):
        p = np.array([x, y], dtype=float)
        if np.min(np.abs(pos - p).max(axis=1)) < 2:
            continue
        far = True
        for a, b in segments:
            d = b - a
            t = 0.0 if not d.any() else float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0, 1))
            far &= bool(np.linalg.norm(a + t * d - p) > 1.5)
        if far:
            return int(x), int(y)
    raise AssertionError("no quiet cell")


def _wall_cell(arena) -> tuple[int, int]:
    y, x = np.argwhere(arena.spec.walls)[0]
    return int(x), int(y)


# -- the data both renderers read --------------------------------------------------------------


def test_facts_find_the_2v1_only_on_the_final_frame(arena, played):
    for team in ("blue", "red"):
        m = played[team]
        facts = match_facts(arena, m)
        assert len(facts.catches) == m.steps + 1
        assert all(not c for c in facts.catches[:-1])  # the match ends at the first 2 vs 1
        assert {c.team for c in facts.catches[-1]} == {team}
        status = caption_lines(m, facts, m.steps)[2]
        caught = [c.target for c in facts.catches[-1]]
        robot = ("blue 1", "blue 2", "red 1", "red 2")[caught[0]]
        assert status == f"step {m.steps} / {m.steps} · {team} wins: 2 vs 1 on {robot}"
    m = played["timeout"]
    status = caption_lines(m, match_facts(arena, m), m.steps)[2]
    assert status == f"step {m.steps} / {m.steps} · timeout: no 2 vs 1 in {m.steps} steps"


def test_facts_attacks_follow_the_attack_table(arena, played):
    m = played["blue"]
    facts = match_facts(arena, m)
    ids = arena.ids(m.positions)
    for t in range(m.steps + 1):
        for i in range(4):
            for j in range(4):
                enemy = (i < 2) != (j < 2)
                assert facts.attacks[t, i, j] == (enemy and arena.attack[ids[t, i], ids[t, j]])


@pytest.mark.parametrize("name", ["icra2019", "maze", "pillars", "open"])
def test_who_has_2v1_on_whom_is_the_engines_rule(name):
    """The facts' 2 vs 1s (and the path figure's) come from lockstep.two_vs_one: on random
    cells (robots sharing a cell too), a robot is caught exactly when both its enemies attack
    it, and a team has its 2 vs 1 exactly when it has caught someone."""
    from arena_cli.engine.lockstep import caught, two_vs_one

    arena = build_arena(load_map(name))
    n = arena.attack.shape[0]  # free cells, numbered row by row
    rng = np.random.default_rng(0)
    # near one another (ids close together): most random cells on a big map attack nobody
    near = rng.integers(0, n, size=(4000, 1)) + rng.integers(0, 40, size=(4000, 4))
    cells = np.minimum(near, n - 1)
    on = caught(arena.attack, cells)
    a = arena.attack
    for robot, (e1, e2) in enumerate([(2, 3), (2, 3), (0, 1), (0, 1)]):
        both = a[cells[:, e1], cells[:, robot]] & a[cells[:, e2], cells[:, robot]]
        assert (on[:, robot] == both).all()
    blue, red = two_vs_one(arena.attack, cells)
    assert (blue == on[:, 2:].any(axis=1)).all() and (red == on[:, :2].any(axis=1)).all()
    assert on.any() and not on.all()


def test_one_palette_colours_every_picture_of_a_team():
    from arena_cli.base.codes import Team
    from arena_cli.base.palette import TEAM_COLOURS, rgb
    from arena_cli.learn.envs import render
    from arena_cli.output import plots

    for team, robot in ((Team.BLUE, 0), (Team.RED, 2)):
        colour = TEAM_COLOURS[team]
        assert STYLE[team] == colour and (plots.BLUE, plots.RED)[robot // 2] == colour
        assert tuple(render.ROBOT[robot]) == rgb(colour) == tuple(render.LINE[robot + 1])
    assert rgb("#1f4fd6") == (31, 79, 214)


def test_seed_children_are_named_once():
    """A match's spawn, blue, red and sensing draws: the children of its SeedSequence."""
    from arena_cli.base.seeds import SeedChild, child_sequence, match_sequences
    from arena_cli.world.sensing.lidar import match_noise_key

    for seed in (0, 7, 2**63 - 1):
        children = np.random.SeedSequence(seed).spawn(4)
        named = [*match_sequences(seed), child_sequence(seed, SeedChild.SENSING)]
        assert [c.generate_state(4).tolist() for c in children] == [
            c.generate_state(4).tolist() for c in named
        ]
        sensing = child_sequence(seed, SeedChild.SENSING).generate_state(1, np.uint64)[0]
        assert match_noise_key(seed) == int(sensing)


def test_replay_match_checks_its_input(arena, played):
    with pytest.raises(ValueError, match="shape"):
        ReplayMatch(np.zeros((3, 2, 2)), "blue", "a", "b")
    with pytest.raises(ValueError, match="outcome"):
        ReplayMatch(np.zeros((3, 4, 2)), "won", "a", "b")
    bad = played["blue"].positions.copy()
    bad[1, 2] = _wall_cell(arena)
    with pytest.raises(ValueError, match="red 1 at step 1 .* a wall"):
        match_facts(arena, ReplayMatch(bad, "blue", "a", "b"))
    bad[1, 2] = (99, 0)
    with pytest.raises(ValueError, match="outside the 32x20 map"):
        match_facts(arena, ReplayMatch(bad, "blue", "a", "b"))


def test_from_trace_reads_a_trace_line(played):
    m = played["red"]
    line = json.loads(
        json.dumps(
            {
                "round": 2,
                "match": 7,
                "seed": 99,
                "outcome": m.outcome,
                "positions": m.positions.tolist(),
            }
        )
    )
    got = ReplayMatch.from_trace(line, "astar", "scripted:focus", map_name="icra2019")
    assert got.title == "icra2019 · round 2 · match 7 · seed 99"
    assert got.steps == m.steps and (got.positions == m.positions).all()


# -- the GIF ----------------------------------------------------------------------------------


def test_gif_has_a_frame_per_step_and_ends_on_the_outcome(arena, played, tmp_path):
    m = played["blue"]
    info = write_gif(arena, m, tmp_path / "match.gif", fps=8, hold_s=2.0)
    gif = Image.open(info.path)
    assert gif.n_frames == info.frames == m.steps + 1
    assert gif.size == (info.width, info.height)
    delays = []
    for k in range(m.steps):
        gif.seek(k)
        delays.append(gif.info["duration"])
    assert set(delays) <= {120, 130} and abs(np.mean(delays) - 125) <= 5  # 8 fps on average
    gif.seek(m.steps)
    assert gif.info["duration"] == 2000  # the outcome stays on screen before the loop
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically: no temporary file left

    facts = match_facts(arena, m)
    assert info.captions[0] == caption_lines(m, facts, 0)
    assert info.captions[-1] == caption_lines(m, facts, m.steps)
    assert info.captions[-1][2].endswith("blue wins: 2 vs 1 on " + info.captions[-1][2][-5:])
    assert "blue wins" in info.captions[-1][2] and "wins" not in info.captions[-2][2]

    def frame(k):
        gif.seek(k)
        return np.asarray(gif.convert("RGB"))

    first, last, before = frame(0), frame(m.steps), frame(m.steps - 1)
    wx, wy = _wall_cell(arena)
    qx, qy = _quiet_cell(arena, m, m.steps)
    for img in (first, last):
        x, y = info.cell_centre(wx, wy)
        assert _close(img[y, x], _px(STYLE["wall"]))
        x, y = info.cell_centre(qx, qy)
        assert _close(img[y, x], _px(STYLE["floor"]))
    # each robot's body, above its number, in its team's colour, where the trace puts it
    for k, img in ((0, first), (m.steps, last)):
        for robot, (x, y) in enumerate(m.positions[k].tolist()):
            cx, cy = info.cell_centre(x, y)
            team = "blue" if robot < 2 else "red"
            assert _close(img[cy - int(0.3 * info.cell_px), cx], _px(STYLE[team])), (k, robot)
    # the final status line is drawn in the winner's colour; the one before it is not
    x0, y0, x1, y1 = info.status_box
    blue = np.all(np.abs(last[y0:y1, x0:x1].astype(int) - _px(STYLE["blue"])) <= 2, axis=2)
    assert blue.sum() > 30
    assert not np.all(
        np.abs(before[y0:y1, x0:x1].astype(int) - _px(STYLE["blue"])) <= 2, axis=2
    ).any()
    # the 2 vs 1: a ring in blue's colour around the caught robot, on the last frame only
    target = facts.catches[-1][0].target
    cx, cy = info.cell_centre(*m.positions[-1, target].tolist())
    ring = int(GEOMETRY["ring_radius"] * info.cell_px)
    yy, xx = np.mgrid[0 : info.height, 0 : info.width]
    annulus = np.abs(np.hypot(xx - cx, yy - cy) - ring) <= 1

    def blue_on_ring(img):
        return int(np.all(np.abs(img[annulus].astype(int) - _px(STYLE["blue"])) <= 2, axis=1).sum())

    assert blue_on_ring(last) > blue_on_ring(before) + 20
    # the GIF shows what render_frame draws (up to the 256-colour palette)
    still = np.asarray(render_frame(arena, m, m.steps)).astype(int)
    assert np.abs(still - last).mean() < 1.5


def test_gif_of_a_200_step_match_has_201_frames(arena, tmp_path):
    # no time limit asserted here: timings depend on the machine (docs/benchmarks.md quotes
    # one, from results/bench/bench.json)
    matches = _play(arena, "random", "random", range(8))
    m = next(m for m in matches if m.steps == 200)
    info = write_gif(arena, m, tmp_path / "long.gif")
    assert Image.open(info.path).n_frames == 201
    assert info.captions[-1][2] == "step 200 / 200 · timeout: no 2 vs 1 in 200 steps"


def test_gif_of_a_match_without_steps_has_one_frame(arena, played, tmp_path):
    m = ReplayMatch(played["red"].positions[:1], "timeout", "astar", "stop")
    info = write_gif(arena, m, str(tmp_path / "spawn.gif"))
    assert Image.open(info.path).n_frames == 1
    assert info.captions == (
        ("", "blue: astar  vs  red: stop", "step 0 / 0 · timeout: no 2 vs 1 in 0 steps"),
    )


def test_gif_cuts_long_policy_names_to_fit(arena, played, tmp_path):
    m = played["red"]
    long = ReplayMatch(m.positions, m.outcome, "dqn:" + "x" * 200, "scripted:" + "y" * 200)
    info = write_gif(arena, long, tmp_path / "long-names.gif")
    names = info.captions[-1][1]
    assert names.startswith("blue: dqn:xx") and "…" in names and len(names) < 150


# -- the HTML player --------------------------------------------------------------------------


def _hostile(m: ReplayMatch) -> ReplayMatch:
    return ReplayMatch(m.positions, m.outcome, m.blue, HOSTILE, title=HOSTILE)


def test_player_page_is_self_contained_and_escapes_names(arena, played, tmp_path):
    page = player_html(arena, [_hostile(played["blue"]), played["red"]], title=HOSTILE)
    assert not re.search(r"https?://", page)  # nothing to fetch, not even a link
    assert not re.search(r"<(link|iframe|img|object|embed)\b|\bsrc=|@import|url\(", page)
    assert "Content-Security-Policy" in page and "default-src 'none'" in page
    assert HOSTILE not in page and "</script><!--" not in page
    assert "&lt;b&gt;&quot;round&quot; &amp;" in page  # the <title> and heading, escaped
    path = write_player_html(arena, [played["blue"]], tmp_path / "replay.html")
    assert path.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")


def test_player_fragments_share_one_copy_of_the_script(arena, played):
    a = player_fragment(arena, [played["blue"]])
    b = player_fragment(arena, [played["red"], played["timeout"]])
    assert "<script>" not in a and 'class="arena-player-data"' in a
    ids = re.findall(r'class="arena-player" id="([^"]+)"', a + b)
    assert len(ids) == 2 and ids[0] != ids[1]
    with_assets = player_fragment(arena, [played["blue"]], include_assets=True)
    assert with_assets.startswith(player_assets())


# -- in a real browser --------------------------------------------------------------------------


def chromium() -> str:
    """The browser binary, or skip the test saying how to get one."""
    exe = os.environ.get("ARENA_CHROMIUM") or shutil.which("chromium")
    if not exe:
        pytest.skip(
            "chromium is not installed (apt-get install -y chromium): the browser "
            "tests need a headless browser"
        )
    return exe


# why each flag: --no-sandbox: tests may run as root, where Chromium's sandbox will not start;
# --user-data-dir: a throwaway profile (no lock held by another Chromium); the rest keep the
# run quiet and the pixels exact (scale 1, no GPU, no scrollbars)
BROWSER_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-extensions",
    "--mute-audio",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
)
WINDOW = (900, 800)


def browser(page: Path, fragment: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp / "chromium-profile"
    size = f"--window-size={WINDOW[0]},{WINDOW[1]}"
    cmd = [
        chromium(),
        *BROWSER_FLAGS,
        f"--user-data-dir={profile}",
        size,
        *args,
        f"{page.as_uri()}#{fragment}",
    ]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    except subprocess.TimeoutExpired:
        pytest.fail(f"chromium did not finish in 90 s: {' '.join(cmd)}")
    assert done.returncode == 0, done.stderr[-2000:]
    return done


class _SelfTestParser(html.parser.HTMLParser):
    """Collects the text of every <pre class="arena-selftest" data-player=...>."""

    def __init__(self) -> None:
        super().__init__()
        self.reports: list[dict] = []
        self.done = False
        self._open: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "pre" and a.get("class") == "arena-selftest" and "data-player" in a:
            self._open = []
        if a.get("id") == "arena-selftest-done":
            self.done = True

    def handle_data(self, data):
        if self._open is not None:
            self._open.append(data)

    def handle_endtag(self, tag):
        if tag == "pre" and self._open is not None:
            self.reports.append(json.loads("".join(self._open)))
            self._open = None


def self_test(page: Path, tmp: Path) -> list[dict]:
    """Run the page's #selftest in headless Chromium; the reports of its players."""
    done = browser(page, "selftest", tmp, "--virtual-time-budget=60000", "--dump-dom")
    parser = _SelfTestParser()
    parser.feed(done.stdout)
    assert parser.done, "the self-test did not finish: " + done.stdout[-1500:]
    return parser.reports


def check_player_report(arena, report: dict, matches: list[ReplayMatch]) -> None:
    """The player drew every position of every match, through its own controls."""
    assert report["resources"] == [] and report["violations"] == []  # loaded nothing at all
    assert [r["match"] for r in report["matches"]] == list(range(len(matches)))
    for got, m in zip(report["matches"], matches, strict=True):
        assert got["frames"] == m.positions.tolist()  # robot cells read back from the pixels
        assert got["shown"] == list(range(m.steps + 1))
        assert got["slider_max"] == m.steps
        assert got["after_end"] == m.steps  # a step past the end stays on the end
        assert got["after_back"] == max(m.steps - 1, 0)
        assert got["after_slider"] == 0
        title, names, status = caption_lines(m, match_facts(arena, m), m.steps)
        assert got["caption"] == [title, names, status]  # text, exactly as given: not markup
    first = matches[0]
    assert report["played"] == list(range(1, first.steps + 1))  # playback on timers, to the end


@pytest.mark.slow
def test_player_in_browser_steps_through_every_frame(arena, played, tmp_path):
    spawn_only = ReplayMatch(played["blue"].positions[:1], "timeout", "astar", "stop", "no steps")
    matches = [played["blue"], _hostile(played["red"]), played["timeout"], spawn_only]
    page = write_player_html(arena, matches, tmp_path / "replay.html")
    reports = self_test(page, tmp_path)
    assert len(reports) == 1
    check_player_report(arena, reports[0], matches)


@pytest.mark.slow
def test_player_screenshot_shows_walls_and_robots(arena, played, tmp_path):
    m = played["blue"]
    page = write_player_html(arena, [m], tmp_path / "replay.html")
    layout = self_test(page, tmp_path)[0]["layout"]
    shot = tmp_path / "shot.png"
    browser(page, "frame=last", tmp_path, f"--screenshot={shot}")
    img = np.asarray(Image.open(shot).convert("RGB"))
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    scale = layout["width"] / layout["css_width"]

    def pixel(x: float, y: float, dy: float = 0.0):
        c = layout["cell"]
        px = layout["left"] + (layout["pad"] + (x + 0.5) * c) * scale
        py = layout["top"] + (layout["pad"] + (y + 0.5) * c + dy * c) * scale
        return img[int(py), int(px)]

    assert _close(pixel(*_wall_cell(arena)), _px(STYLE["wall"]))
    assert _close(pixel(*_quiet_cell(arena, m, m.steps)), _px(STYLE["floor"]))
    for robot, (x, y) in enumerate(m.positions[-1].tolist()):
        team = "blue" if robot < 2 else "red"
        assert _close(pixel(x, y, dy=-0.3), _px(STYLE[team]), tol=3), robot
