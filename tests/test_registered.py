"""Tests driven by the registry and the shipped maps: a new policy or map is tested at once."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.engine import registry
from arena_cli.engine.lockstep import play_batch, two_vs_one
from arena_cli.engine.registry import make_policy
from arena_cli.jobs.conformance import check_policy
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map, shipped_maps

# the specs each built-in name is played with; a third-party name is played bare
SPECS = {
    "scripted": ["scripted:chase", "scripted:focus"],
    "astar": ["astar", "astar:safe=0"],
    "dqn": ["dqn:model1.pt", "dqn:model2.pt", "dqn:model3.pt"],
    "sb3": ["sb3:ppo-stop.zip"],
    "ppo": ["ppo:ppo-league.pt"],
}


def registered_specs() -> list[str]:
    return [s for name in sorted(registry.entries()) for s in SPECS.get(name, [name])]


# the dqn: checks take 5-10 s each (slow); the others a few seconds
@pytest.mark.parametrize(
    "spec",
    [
        pytest.param(s, marks=pytest.mark.slow) if s.startswith("dqn:") else s
        for s in registered_specs()
    ],
)
def test_every_registered_policy_conforms(spec):
    report = check_policy(spec, matches=8)
    assert report.ok, report.problems


@pytest.mark.parametrize("name", sorted(shipped_maps()))
@pytest.mark.parametrize("spec", ["astar", "scripted:focus", "dqn:model1.pt"])
def test_every_shipped_map_plays_by_the_rules(name, spec):
    arena = build_arena(load_map(name))
    result = play_batch(
        arena,
        make_policy(spec),
        make_policy("random"),
        list(range(12)),
        trace=True,
        observability="fused",
    )
    for row in range(12):
        ids = arena.ids(result.positions(arena, row))
        assert all(len(set(step.tolist())) == 4 for step in ids)
        blue, red = two_vs_one(arena.attack, ids)
        assert not (blue[:-1] | red[:-1]).any()
        assert np.isin(ids[0, :2], arena.ids(arena.spec.blue_spawn)).all()


def test_check_policy_catches_a_policy_that_shares_state_across_rows(plugins, tmp_path):
    from tests.conftest import install_plugin

    source = (
        "import numpy as np\n"
        "from arena_cli.engine.policy import BasePolicy\n"
        "class Shared(BasePolicy):\n"
        "    def reset(self, arena, team, rngs):\n"
        "        super().reset(arena, team, rngs)\n"
        "        self.rng = np.random.default_rng(len(rngs))  # one generator for the batch\n"
        "    def act(self, obs):\n"
        "        return self.rng.integers(0, 5, size=(obs.batch, 2))\n"
    )
    root = install_plugin(
        tmp_path / "more", "arena-shared", "arena_shared", source, {"shared": "arena_shared:Shared"}
    )
    import sys

    sys.path.insert(0, str(root))
    try:
        import os

        os.environ["ARENA_PLUGINS"] = "arena-test-plugins,arena-shared"
        registry.entries(refresh=True)
        result = CliRunner().invoke(app, ["check-policy", "shared"])
        assert result.exit_code == 1 and "played alone differs" in result.output, result.output
        crash = CliRunner().invoke(app, ["check-policy", "crash"])
        assert crash.exit_code == 1 and "raised RuntimeError" in crash.output
        ok = CliRunner().invoke(app, ["check-policy", "stop"])
        assert ok.exit_code == 0 and "ok" in ok.output
    finally:
        sys.path.remove(str(root))
        sys.modules.pop("arena_shared", None)
