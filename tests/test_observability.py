"""Observability `camera` and `lidar`, and policies that search for enemies they have not
located (docs/rules.md section 5)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.engine.lockstep import Lockstep, play_batch
from arena_cli.engine.policy import Observation
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.engine.search import EnemySearch
from arena_cli.world.arena import CAMERA_FOV_DEG
from tests.conftest import cells, make_arena
from tests.test_engine import Recorder

ICRA = read_map("icra2019").arena()
runner = CliRunner()


def test_rules5_the_camera_cone_is_sight_within_half_the_field_of_view_of_the_heading():
    a = ICRA
    rng = np.random.default_rng(0)
    c, e = rng.integers(0, a.n_cells, size=(2, 400))
    for h, (ux, uy) in enumerate(((0, -1), (0, 1), (-1, 0), (1, 0))):
        v = (a.cells[e] - a.cells[c]).astype(float)
        norm = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-12)
        angle = np.degrees(np.arccos(np.clip((v[:, 0] * ux + v[:, 1] * uy) / norm, -1, 1)))
        inside = angle <= CAMERA_FOV_DEG / 2 + 1e-6
        expect = a.vision[c, e] & inside
        got = a.camera_cone[h, c, e]
        assert (got[c != e] == expect[c != e]).all()


OPEN = make_arena(
    """
    bb.......
    .........
    .......rr
    """,
    attack_range=1.0,
    vision_range=20.0,
)


def test_rules5_the_camera_sees_ahead_not_behind():
    # blue1 at (2, 1) first faces the map's centre (to its right) and sees red1 at (8, 1);
    # it steps left, then faces left and does not; blue2 at (8, 0) faces left throughout,
    # so red1, right below it, is outside its cone
    spawns = cells(OPEN, (2, 1), (8, 0), (8, 1), (0, 2))[None, :]
    batch = Lockstep(OPEN, spawns, max_steps=5, observability="camera")
    first = batch.observe("blue")
    batch.step(np.array([[3, 0, 0, 0]]))
    second = batch.observe("blue")
    assert first.enemy_visible[0, 0] and not second.enemy_visible[0, 0]
    assert second.enemy_known[0, 0]  # still known, at the cell it was last seen on


@pytest.mark.parametrize("observability", ["fused", "camera", "lidar"])
def test_rules5_an_enemy_never_seen_is_unknown_and_never_given_at_its_spawn(observability):
    blue = Recorder()
    seeds = list(range(40))
    play_batch(ICRA, blue, make_policy("stop"), seeds, observability=observability, max_steps=3)
    enemies, _, known = blue.seen[0]
    centre = ICRA.cells[ICRA.centre_cell]
    assert (enemies[~known] == centre).all()
    assert (~known).any() if observability == "camera" else True


@pytest.mark.parametrize("observability", ["camera", "lidar"])
def test_rules5_a_match_senses_the_same_in_any_batch(observability):
    blue, red = make_policy("astar"), make_policy("scripted:focus")
    whole = play_batch(ICRA, blue, red, list(range(12)), observability=observability)
    part = play_batch(ICRA, blue, red, list(range(6, 12)), observability=observability)
    assert (whole.outcome[6:] == part.outcome).all() and (whole.steps[6:] == part.steps).all()


@pytest.mark.slow
def test_lidar_runs_give_the_same_files_on_any_workers(tmp_path):
    outs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        args = ["run", "--blue", "astar", "--red", "scripted:focus", "--observability", "lidar"]
        args += ["--rounds", "1", "--matches", "200", "--workers", workers]
        result = runner.invoke(app, [*args, "--out", str(out), "--quiet"])
        assert result.exit_code == 0, result.output
        outs.append((out / "matches.csv").read_bytes())
    assert outs[0] == outs[1]


def test_rules5_the_search_starts_in_the_enemy_spawn_zone_and_grows_a_cell_a_step():
    search = EnemySearch(ICRA, "blue", 1)
    zone = np.zeros(ICRA.n_cells, dtype=bool)
    zone[ICRA.ids(ICRA.spec.red_spawn)] = True
    assert (search.possible[0, 0] == zone).all()
    spawns = ICRA.ids(np.array([[0, 0], [0, 1], [31, 19], [31, 18]]))[None, :]
    batch = Lockstep(ICRA, spawns, max_steps=10, observability="camera")
    obs = batch.observe("blue")
    target = search.targets(obs, np.array([0]))
    seen = ICRA.vision[spawns[0, :2]].any(axis=0)
    assert (search.possible[0, 0] == zone & ~seen).all()
    assert search.possible[0, 0, target[0, 0]]
    batch.step(np.zeros((1, 4), dtype=np.int64))
    before = search.possible[0, 0].copy()
    search.targets(batch.observe("blue"), np.array([0]))
    grown = before[ICRA.move].any(axis=1) & ~seen
    assert (search.possible[0, 0] == grown).all()


def test_the_search_gives_each_match_the_targets_it_gets_alone():
    # the search runs only for matches with an enemy still unknown: a batch mixing those with
    # matches whose enemies are located must give every match what it gets alone
    rng = np.random.default_rng(5)
    spawns = np.stack([rng.choice(ICRA.n_cells, size=4, replace=False) for _ in range(12)])
    batch = Lockstep(ICRA, spawns, max_steps=30, observability="camera")
    together = EnemySearch(ICRA, "blue", len(spawns))
    alone = [EnemySearch(ICRA, "blue", 1) for _ in spawns]
    mixed = False
    for _ in range(8):
        obs = batch.observe("blue")
        mixed |= bool(obs.enemy_known.all(axis=1).any() and not obs.enemy_known.all())
        got = together.targets(obs, np.arange(len(spawns)))
        for row, search in enumerate(alone):
            one = Observation(
                obs.step,
                "blue",
                obs.own_cells[row : row + 1],
                obs.enemy_cells[row : row + 1],
                obs.active[row : row + 1],
                ICRA,
                None,
                obs.enemy_known[row : row + 1],
            )
            assert (search.targets(one, np.array([0]))[0] == got[row]).all()
        batch.step(rng.integers(0, 5, size=(len(spawns), 4)))
    assert mixed  # the case the restriction is about was met


@pytest.mark.parametrize("policy", ["astar", "scripted:focus"])
def test_rules5_policies_find_enemies_they_cannot_see_at_the_start(policy):
    # camera: most enemies start unseen; searching, both policies still reach them
    seeds = list(range(100))
    r = play_batch(ICRA, make_policy(policy), make_policy("stop"), seeds, observability="camera")
    assert r.blue_success.mean() >= 0.8


def test_sense_draws_a_scan_and_measures_the_detector(tmp_path):
    png, report = tmp_path / "scan.png", tmp_path / "eval.json"
    result = runner.invoke(app, ["sense", "--seed", "3", "--paper", "--out", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = runner.invoke(app, ["sense", "--eval", "--matches", "40", "--out", str(report)])
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    fused = data["variants"]["default"]["fused_pair"]
    assert fused["precision"] > 0.9 and fused["recall"] > 0.9 and data["spawns"] == 40


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--spawn", "1,1", "--out", "x.png"], "give four cells"),
        (["--eval", "--out", "x.png"], "--eval writes JSON"),
        (["--out", "x.json"], "a scan is drawn as PNG"),
        (["--seed", "1", "--spawn", "0,0 1,0 20,0 21,0", "--out", "x.png"], "not both"),
    ],
)
def test_sense_bad_input_is_one_line(tmp_path, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["sense", *args])
    assert result.exit_code == 2 and needle in result.output, result.output
    assert not list(tmp_path.iterdir())


ICRA_TEXT = Path(read_map("icra2019").path).read_text()
#: The commands that play matches and take --lidar (sense, which draws scans, takes it too).
LIDAR_COMMANDS = [
    ["run", "--blue", "astar", "--red", "stop"],
    ["tournament", "astar", "stop"],
    ["duel", "astar", "stop"],
    ["plot-paths", "--blue", "astar", "--red", "stop", "--out", "p.png"],
    ["train", "--steps", "1000"],
]


def _map_with(tmp_path, section: str):
    path = tmp_path / "m.yaml"
    path.write_text(ICRA_TEXT.replace("layout:", section + "layout:", 1))
    return path


def test_rules5_lidar_settings_come_from_the_map_file_and_then_the_command_line(tmp_path):
    from arena_cli.world.sensing import LidarSettings

    default = LidarSettings.for_map(ICRA.spec)
    path = _map_with(tmp_path, "lidar:\n  beams: 400\n  dropout: 0.1\n  range: 20\n")
    from_file = LidarSettings.for_map(read_map(str(path)).spec())
    assert (from_file.beams, from_file.dropout, from_file.max_range) == (400, 0.1, 20.0)
    assert from_file.robot_radius == default.robot_radius  # not named: the default
    both = LidarSettings.for_map(read_map(str(path), "dropout=0,robot_radius=0.5").spec())
    assert (both.beams, both.dropout, both.robot_radius) == (400, 0.0, 0.5)


@pytest.mark.slow
def test_lidar_settings_change_a_lidar_run_and_either_route_gives_the_same_files(tmp_path):
    path = _map_with(tmp_path, "lidar:\n  beams: 64\n  dropout: 0.3\n")
    args = ["run", "--blue", "astar", "--red", "scripted:focus", "--observability", "lidar"]
    args += ["--rounds", "1", "--matches", "30", "--quiet"]
    outs = {}
    for name, extra in (
        ("default", []),
        ("file", ["--map", str(path)]),
        ("flag", ["--lidar", "dropout=0.3,beams=64"]),
    ):
        result = runner.invoke(app, [*args, *extra, "--out", str(tmp_path / name)])
        assert result.exit_code == 0, result.output
        outs[name] = (tmp_path / name / "matches.csv").read_bytes()
    assert outs["file"] == outs["flag"] != outs["default"]
    settings = json.loads((tmp_path / "flag" / "run.json").read_text())["settings"]
    assert settings["lidar"] == "beams=64,dropout=0.3"  # one spelling: one fingerprint
    assert "lidar" not in json.loads((tmp_path / "default" / "run.json").read_text())["settings"]


@pytest.mark.parametrize(
    "section,needle",
    [
        ("lidar: 5\n", "m.yaml:10:1: lidar must be a mapping"),
        ("lidar:\n  beems: 400\n", "unknown lidar setting 'beems'"),
        ("lidar:\n  beams: 4.5\n", "lidar beams must be an integer"),
        ("lidar:\n  dropout: 1\n", "dropout must be a number, at least 0 and under 1; got 1"),
        ("lidar:\n  robot_radius: 1.0\n", "robot_radius must be a number, over 0 and under 1"),
        ("lidar:\n  range: .nan\n", "lidar range must be a number"),
        ("lidar:\n  noise_scale: true\n", "lidar noise_scale must be a number"),
    ],
)
def test_a_bad_lidar_section_in_a_map_file_is_one_line(tmp_path, section, needle):
    path = _map_with(tmp_path, section)
    result = runner.invoke(app, ["run", "--blue", "astar", "--red", "stop", "--map", str(path)])
    assert result.exit_code == 2 and needle in result.output, result.output
    assert len(result.output.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "command",
    # with and without lidar observability: a bad value is reported first either way
    [*LIDAR_COMMANDS, *[[*c, "--observability", "lidar"] for c in LIDAR_COMMANDS]]
    + [["sense", "--out", "s.png"]],
)
@pytest.mark.parametrize(
    "value,needle",
    [
        ("beams=4", "lidar beams must be an integer, at least 8 and at most 8192; got 4"),
        ("colour=red", "unknown lidar setting 'colour'"),
        ("beams", "--lidar takes NAME=VALUE pairs"),
        ("dropout=lots", "--lidar dropout must be a number, got 'lots'"),
        ("beams=400,beams=800", "--lidar sets beams twice"),
    ],
)
def test_a_bad_lidar_option_is_one_line_on_every_command(
    tmp_path, monkeypatch, command, value, needle
):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, [*command, "--lidar", value])
    assert result.exit_code == 2 and needle in result.output, result.output
    assert not list(tmp_path.iterdir())


def test_a_lidar_run_replays_from_its_seeds_with_its_own_lidar_settings(tmp_path):
    out = tmp_path / "run"
    args = ["run", "--blue", "astar", "--red", "scripted:focus", "--observability", "lidar"]
    args += ["--lidar", "beams=64,dropout=0.3", "--rounds", "1", "--matches", "20"]
    result = runner.invoke(app, [*args, "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    for match in ("first-loss", "worst"):
        gif = tmp_path / f"{match}.gif"
        result = runner.invoke(app, ["replay", str(out), "--match", match, "--out", str(gif)])
        # replayed with the default lidar instead, the match would not end as recorded
        assert result.exit_code == 0, result.output
        assert gif.read_bytes()[:6] == b"GIF89a"
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    page = (out / "report.html").read_text()
    assert "lidar settings" in page and "beams=64,dropout=0.3" in page


@pytest.mark.parametrize("command", LIDAR_COMMANDS)
def test_lidar_settings_without_lidar_observability_are_refused(tmp_path, monkeypatch, command):
    # they would change nothing but the run's fingerprint
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, [*command, "--observability", "fused", "--lidar", "beams=400"])
    assert result.exit_code == 2 and "only --observability lidar reads" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "section,needle",
    [
        ("lidar:\n  range: 0.5\n", "within the lidar's minimum range"),
        ("lidar:\n  beams: 8192\n", "need about 0.6 GiB for the wall ranges, over the 0.5 GiB"),
    ],
)
def test_lidar_settings_that_cannot_work_on_the_map_are_refused(
    tmp_path, monkeypatch, section, needle
):
    # a limit the test can reach on icra2019 (the real one takes a map of over 2,000 cells)
    monkeypatch.setattr("arena_cli.world.lidar_options.MAX_LIDAR_BYTES", 512 << 20)
    path = _map_with(tmp_path, section)
    result = runner.invoke(app, ["run", "--blue", "astar", "--red", "stop", "--map", str(path)])
    assert result.exit_code == 2 and needle in result.output, result.output
    assert str(path) in result.output


def test_a_baseline_matchup_takes_lidar_settings_as_a_map_file_writes_them(tmp_path):
    base = tmp_path / "base.yaml"
    matchup = "{name: a, blue: astar, red: stop, rounds: 1, matches: 5, observability: lidar"
    base.write_text(f"matchups:\n- {matchup}, lidar: {{beams: 64, dropout: 0.1}}}}\n")
    result = runner.invoke(app, ["check", str(base), "--update"])
    assert result.exit_code == 0, result.output
    assert runner.invoke(app, ["check", str(base), "--strict"]).exit_code == 0
    base.write_text(f"matchups:\n- {matchup}, lidar: {{beams: 4}}}}\n")
    result = runner.invoke(app, ["check", str(base)])
    assert result.exit_code == 2 and "lidar beams must be an integer, at least 8" in result.output


def test_rules5_a_lidar_match_is_sensed_once_a_step_when_another_row_restarts():
    """A regression test: looking again at the same step after a restart sensed every match
    a second time (its tracks aged twice), so the environments' views differed from play."""
    from arena_cli.engine.lockstep import Lockstep, match_spawn
    from arena_cli.engine.prepare import read_map

    arena = read_map("gen:1000").arena()
    seeds = np.arange(1, 4, dtype=np.uint64)
    spawns = np.stack([match_spawn(arena, int(s)) for s in seeds])

    def run(look_twice: bool):
        batch = Lockstep(arena, spawns, max_steps=50, observability="lidar", seeds=seeds)
        rng = np.random.default_rng(0)
        for t in range(12):
            batch.step(rng.integers(0, 5, (3, 4)))
            if t == 9:
                if look_twice:
                    batch.known_enemies("blue")
                batch.restart(np.array([0]), spawns[:1], seeds[:1])
            cells, _, known = batch.known_enemies("blue")
        return cells[1:], known[1:], batch.observers["blue"].shared.sensing.state.age.copy()

    once, twice = run(False), run(True)
    assert np.array_equal(once[0], twice[0]) and np.array_equal(once[1], twice[1])
    assert np.array_equal(once[2][2:], twice[2][2:])  # the other matches' tracks' ages
