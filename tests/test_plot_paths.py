"""`arena plot-paths` with chosen colours, and the exposure measure it prints."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from arena_cli.base.codes import Team
from arena_cli.cli.app import app
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.registry import make_policy
from arena_cli.jobs.trajectories import Trajectory, split_colour
from arena_cli.world.exposure import hare_exposure
from tests.conftest import cells, make_arena

runner = CliRunner()


def _colour(text: str) -> bool:
    from matplotlib.colors import is_color_like

    return is_color_like(text)


@pytest.mark.parametrize(
    "text,split",
    [
        ("astar", ("astar", None)),
        ("astar@red", ("astar", "red")),
        ("dqn:model1.pt@#e6a700", ("dqn:model1.pt", "#e6a700")),
        ("astar:safe=0,look=1@gold", ("astar:safe=0,look=1", "gold")),
    ],
)
def test_a_spec_takes_a_colour_after_an_at(text, split):
    assert split_colour(text, _colour) == split


def test_a_file_whose_name_holds_an_at_is_a_spec_not_a_colour(tmp_path):
    path = tmp_path / "net@v2.pt"
    path.write_bytes(b"")
    assert split_colour(f"dqn:{path}", _colour) == (f"dqn:{path}", None)


def test_plot_paths_in_chosen_colours_lists_the_bare_specs(tmp_path):
    out = tmp_path / "p.png"
    args = ["plot-paths", "--blue", "astar@red", "--blue", "random@#2ca02c", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "robot-steps" in result.output and "in the hare's range" in result.output
    with open(out.with_suffix(".csv"), newline="") as handle:
        assert {r["policy"] for r in csv.DictReader(handle)} == {"astar", "random"}


def test_a_bad_colour_is_one_line(tmp_path):
    result = runner.invoke(
        app, ["plot-paths", "--blue", "astar@nocolour", "--out", str(tmp_path / "p.png")]
    )
    assert result.exit_code == 2 and "'nocolour' is not a colour" in result.output
    assert not (tmp_path / "p.png").exists()


def _run(colour: str | None) -> Trajectory:
    from arena_cli.world.exposure import Exposure

    return Trajectory("x", np.zeros((1, 4, 2), dtype=np.int64), "draw", 0, Exposure(0, 0), colour)


def test_the_enemy_team_changes_colour_when_a_path_is_red():
    from arena_cli.output.plots import RED, run_colours

    colours, enemy = run_colours([_run(None), _run(None)])
    assert enemy == RED and len(set(colours)) == 2
    colours, enemy = run_colours([_run("red"), _run("green"), _run(None)])
    assert colours[:2] == ["red", "green"] and enemy != RED
    assert colours[2] not in ("red", "green", "#2ca02c")  # the palette's green is taken


ROOM = make_arena(
    """
    bb.......
    .........
    .........
    .......rr
    """,
    attack_range=2.0,
    vision_range=20.0,
)


def test_exposure_counts_robot_steps_the_hare_can_attack():
    # red stands still; blue robot 1 walks right along the bottom row towards the two reds
    spawn = cells(ROOM, (0, 3), (0, 0), (7, 3), (8, 3))[None, :]
    right = np.array([[4, 0]] * 8)

    class Walk:
        def reset(self, arena, team, rngs):
            self.t = 0

        def act(self, obs):
            self.t += 1
            return right[self.t - 1 : self.t].repeat(obs.batch, axis=0)

    result = play_batch(
        ROOM, Walk(), make_policy("stop"), [0], spawns=spawn, trace=True, max_steps=4
    )
    e = hare_exposure(ROOM, result.trace, result.steps, Team.BLUE)
    attack = ROOM.attack
    hare = cells(ROOM, (8, 3))[0]
    path = result.trace[1 : result.steps[0] + 1, 0, :2]
    assert e.robot_steps == 2 * int(result.steps[0])
    assert e.exposed == int(attack[hare, path].sum())
