"""The arena's tables and the observations are read-only (docs/rules.md sections 2 and 4): a
policy cannot change the rules for its opponent."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import small_run


def test_rules2_a_policy_cannot_change_the_rules_for_its_opponent(tmp_path, plugins):
    # the clean run first: a vandal that could write would leave its tables to the next run
    stop, vandal = tmp_path / "stop", tmp_path / "vandal"
    assert small_run(stop, "astar", "stop").exit_code == 0
    assert small_run(vandal, "astar", "vandal").exit_code == 0
    assert (vandal / "matches.csv").read_bytes() == (stop / "matches.csv").read_bytes()
    assert b",1,0\n" in (stop / "matches.csv").read_bytes()  # astar does win some


def test_rules4_every_table_and_observation_array_is_read_only():
    from arena_cli.engine.lockstep import Lockstep
    from arena_cli.engine.prepare import read_map

    arena = read_map("icra2019").arena()
    for name in (
        "cell_id",
        "cells",
        "move",
        "dist",
        "sight",
        "attack",
        "vision",
        "path",
        "goal_path",
        "unit_cells",
    ):
        table = getattr(arena, name)
        with pytest.raises(ValueError):
            table.flags.writeable = True
        with pytest.raises(ValueError):
            table.reshape(-1)[0] = 0
    with pytest.raises(AttributeError):
        arena.attack = np.zeros_like(arena.attack)
    with pytest.raises(ValueError):
        arena.spec.walls[0, 0] = True
    batch = Lockstep(arena, np.array([[0, 1, 2, 3]]), max_steps=5)
    obs = batch.observe("blue")
    for array in (obs.own_cells, obs.enemy_cells, obs.active):
        with pytest.raises(ValueError):
            array[...] = 0
