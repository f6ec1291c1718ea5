"""The single environment's fast paths (issue 22): the same moves, 2 vs 1s, observations and
features as the general code, read-only as before; and `arena bench`'s measure of one
`arena/Team-v0` env against Minigrid's single env."""

from __future__ import annotations

import numpy as np
import pytest

from arena_cli.base.codes import Team
from arena_cli.engine.lockstep import Lockstep, resolve_moves, two_vs_one
from arena_cli.engine.prepare import read_map

ARENA = read_map("icra2019").arena()


def _crowded(rng: np.random.Generator, rows: int) -> np.ndarray:
    """(rows, 4) distinct cells, most rows within two steps of each other: many conflicts."""
    out = []
    while len(out) < rows:
        near = np.unique(ARENA.move[ARENA.move[rng.integers(ARENA.n_cells)]])
        if len(near) >= 4:
            out.append(rng.choice(near, 4, replace=False))
    return np.array(out)


def test_rules3_a_match_alone_moves_as_in_a_large_batch():
    # a large batch goes through the conflict rule itself; one match, its no-conflict check
    rng = np.random.default_rng(22)
    cells = np.concatenate([_crowded(rng, 3000), rng.integers(0, ARENA.n_cells, (1000, 4))])
    cells = cells[[len(set(row)) == 4 for row in cells.tolist()]]
    actions = rng.integers(0, 5, cells.shape)
    together = resolve_moves(ARENA.move, cells, actions)
    alone = np.concatenate(
        [resolve_moves(ARENA.move, c[None], a[None]) for c, a in zip(cells, actions, strict=True)]
    )
    assert alone.dtype == together.dtype and np.array_equal(alone, together)
    assert (together != ARENA.move[cells, actions]).any()  # conflicts were met


def test_rules2_two_vs_one_is_both_robots_attacking_the_same_enemy():
    rng = np.random.default_rng(2)
    cells = np.concatenate([_crowded(rng, 2000), rng.integers(0, ARENA.n_cells, (500, 4))])
    blue, red = two_vs_one(ARENA.attack, cells)
    att = ARENA.attack
    for row, (b1, b2, r1, r2) in enumerate(cells.tolist()):
        assert blue[row] == ((att[b1, r1] and att[b2, r1]) or (att[b1, r2] and att[b2, r2]))
        assert red[row] == ((att[r1, b1] and att[r2, b1]) or (att[r1, b2] and att[r2, b2]))
    assert blue.any() and red.any() and blue.dtype == bool and blue.shape == (len(cells),)


@pytest.mark.parametrize("observability", ["full", "fused"])
def test_rules4_observations_stay_read_only_snapshots(observability):
    batch = Lockstep(
        ARENA, _crowded(np.random.default_rng(4), 3), max_steps=3, observability=observability
    )
    before = {team: batch.observe(team) for team in Team}
    kept = {
        t: (o.own_cells.copy(), o.enemy_cells.copy(), o.active.copy()) for t, o in before.items()
    }
    for _ in range(3):
        batch.step(np.full((3, 4), 4))
    for team, obs in before.items():
        for array, copy in zip(
            (obs.own_cells, obs.enemy_cells, obs.active), kept[team], strict=True
        ):
            assert np.array_equal(array, copy)  # a later step changes no earlier observation
            assert array.flags.c_contiguous
            with pytest.raises(ValueError):
                array.flags.writeable = True
            with pytest.raises(ValueError):
                array[...] = 0
    assert not batch.observe("blue").active.any()  # the new copy of `active` after the end


@pytest.mark.parametrize("observability", ["full", "fused", "camera"])
def test_rules11_env_features_are_the_dqn_features(observability):
    pytest.importorskip("gymnasium")
    from arena_cli.learn.dqn.features import observe
    from arena_cli.learn.envs.core import features

    rng = np.random.default_rng(11)
    batch = Lockstep(ARENA, _crowded(rng, 20), max_steps=40, observability=observability)
    for _ in range(25):
        for team in Team:
            obs = batch.observe(team)
            want = observe(ARENA, obs.own_cells, obs.enemy_cells, "model1")
            got = features(batch, team)
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
        batch.step(rng.integers(0, 5, (20, 4)))


def test_bench_measures_one_team_env_against_minigrids_single_env():
    pytest.importorskip("gymnasium")
    pytest.importorskip("minigrid")
    from arena_cli.bench import single_env_speed

    rate, ratio = single_env_speed(steps=300, repeats=2)
    assert rate.unit == "steps/s" and rate.value > 0 and len(rate.samples) == 2
    assert ratio.unit == "x" and len(ratio.samples) == 2 and all(r > 0 for r in ratio.samples)
    assert "minigrid" in ratio.name.lower() and ratio.target == ">= 1"
    assert ratio.met == (ratio.value >= 1)
