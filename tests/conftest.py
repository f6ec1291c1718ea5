"""Shared fixtures: hand-drawn arenas, and throwaway plugin packages found through entry points."""

from __future__ import annotations

import os
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

# Keep a developer's own installed plugins out of the tests (arena's built-ins always load).
os.environ["ARENA_PLUGINS"] = ""

from arena_cli import registry  # noqa: E402
from arena_cli.arena import Arena  # noqa: E402
from arena_cli.mapfile import parse_map  # noqa: E402


def make_arena(layout: str, **keys) -> Arena:
    """An arena from a layout drawn in the test (rows of . # b r)."""
    rows = textwrap.dedent(layout).strip("\n").splitlines()
    body = "".join(f"  {r}\n" for r in rows)
    extra = "".join(f"{k}: {v}\n" for k, v in keys.items())
    raw = f"name: test\n{extra}layout: |\n{body}".encode()
    return Arena(parse_map(raw, "test.yaml"))


def cells(arena: Arena, *xy: tuple[int, int]) -> np.ndarray:
    return np.array([arena.cell_id[y, x] for x, y in xy], dtype=np.int64)


PLUGIN_MODULE = '''
import numpy as np
from arena_cli.policy import BasePolicy


class Crash(BasePolicy):
    """raises on its first move"""
    help = "raises"

    def act(self, obs):
        raise RuntimeError("boom\\nsecond line of a long story")


class BadRange(BasePolicy):
    """returns 7 for the robots of match 3"""

    def act(self, obs):
        out = np.zeros((obs.batch, 2), dtype=np.int64)
        if obs.batch > 3 and obs.step == 2:
            out[3] = 7
        return out


class BadShape(BasePolicy):
    def act(self, obs):
        return np.zeros(obs.batch, dtype=np.int64)


class Interrupt(BasePolicy):
    """stops the run with Ctrl-C on its third batch"""

    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        self.calls = getattr(self, "calls", 0) + 1
        if self.calls == int(self.arg or 3):
            raise KeyboardInterrupt

    def act(self, obs):
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Slow(BasePolicy):
    """never moves, and takes 2 ms a step: a run long enough to interrupt"""

    def act(self, obs):
        import time
        time.sleep(0.002)
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Lazy(BasePolicy):
    """scripted:focus that stops for good in one match out of $ARENA_TEST_LAZINESS (0: never):
    a policy made worse on purpose, under an unchanged spec"""

    def reset(self, arena, team, rngs):
        import os
        from arena_cli.policies.scripted import ScriptedPolicy
        super().reset(arena, team, rngs)
        self.inner = ScriptedPolicy("focus")
        self.inner.reset(arena, team, rngs)
        k = int(os.environ.get("ARENA_TEST_LAZINESS", "0"))
        self.lazy = np.array([k > 0 and g.integers(k) == 0 for g in rngs], dtype=bool)

    def act(self, obs):
        out = self.inner.act(obs)
        out[self.lazy] = 0
        return out
'''


def install_plugin(
    root: Path, dist: str, module: str, source: str, entries: dict[str, str]
) -> Path:
    """Write a plugin distribution (module + dist-info) under root; return the path to add."""
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{module}.py").write_text(source)
    info = root / f"{dist.replace('-', '_')}-1.2.3.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.2.3\n")
    lines = "".join(f"{name} = {target}\n" for name, target in entries.items())
    (info / "entry_points.txt").write_text(f"[arena.policies]\n{lines}")
    return root


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    """Test policies crash, badrange, badshape, interrupt and lazy, from a plugin package."""
    root = install_plugin(
        tmp_path / "site",
        "arena-test-plugins",
        "arena_test_plugins",
        PLUGIN_MODULE,
        {
            "crash": "arena_test_plugins:Crash",
            "badrange": "arena_test_plugins:BadRange",
            "badshape": "arena_test_plugins:BadShape",
            "interrupt": "arena_test_plugins:Interrupt",
            "lazy": "arena_test_plugins:Lazy",
            "slow": "arena_test_plugins:Slow",
            "broken": "arena_test_plugins_missing:Nothing",
        },
    )
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("ARENA_PLUGINS", "arena-test-plugins")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(root), *sys.path]))
    registry.entries(refresh=True)
    yield root
    sys.modules.pop("arena_test_plugins", None)
    monkeypatch.setenv("ARENA_PLUGINS", "")
    registry.entries(refresh=True)
