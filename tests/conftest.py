"""Shared fixtures: hand-drawn arenas, and throwaway plugin packages found through entry points."""

from __future__ import annotations

import os
import signal
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

# Keep a developer's own installed plugins out of the tests (arena's built-ins always load).
os.environ["ARENA_PLUGINS"] = ""

from arena_cli.engine import registry
from arena_cli.world.arena import Arena
from arena_cli.world.mapfile import parse_map


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-golden",
        action="store_true",
        help="rewrite tests/golden/ from what this code writes (a reviewed, deliberate change)",
    )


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
from arena_cli.engine.policy import BasePolicy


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


_BATCHES = [0]  # batches started in this process, across policy objects


class Interrupt(BasePolicy):
    """presses Ctrl-C (a real SIGINT to its own process) on the Nth batch of the process"""

    def reset(self, arena, team, rngs):
        import os
        import signal
        import time

        super().reset(arena, team, rngs)
        _BATCHES[0] += 1
        if _BATCHES[0] == int(self.arg or 3):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)  # the signal lands here, inside the policy

    def act(self, obs):
        return np.zeros((obs.batch, 2), dtype=np.int64)


class SelfExit(BasePolicy):
    """calls sys.exit(0) on its first move"""

    def act(self, obs):
        import sys
        sys.exit(0)


class HardExit(BasePolicy):
    """calls os._exit(0) on its first move: the whole process would end with exit 0"""

    def act(self, obs):
        import os
        os._exit(0)


def _nap():
    import time
    time.sleep(0.5)


class ForkHelper(BasePolicy):
    """forks a helper process in reset and leaves it to end by itself (os._exit(0) there)"""

    def reset(self, arena, team, rngs):
        import multiprocessing
        super().reset(arena, team, rngs)
        multiprocessing.get_context("fork").Process(target=_nap).start()

    def act(self, obs):
        return np.zeros((obs.batch, 2), dtype=np.int64)


class ThreadExit(BasePolicy):
    """calls os._exit(0) from a thread of its own on its first move"""

    def act(self, obs):
        import os, threading, time
        threading.Thread(target=os._exit, args=(0,)).start()
        time.sleep(2)
        return np.zeros((obs.batch, 2), dtype=np.int64)


class AtExit(BasePolicy):
    """registers os._exit(0) to run at exit, then crashes"""

    def act(self, obs):
        import atexit, os
        atexit.register(os._exit, 0)
        raise RuntimeError("crashed after planting an atexit hook")


class Exec(BasePolicy):
    """replaces the process with /bin/true on its first move"""

    def act(self, obs):
        import os
        os.execv("/bin/true", ["true"])


class SlowChild(BasePolicy):
    """plays at once here, but takes 0.5 s a step in a child process (check-policy's fresh one)"""

    def act(self, obs):
        import multiprocessing, time
        if multiprocessing.parent_process() is not None:
            time.sleep(0.5)
        return np.zeros((obs.batch, 2), dtype=np.int64)


_FIRST = []  # this process's direction, set by the first match it sees


class FirstSeed(BasePolicy):
    """picks one direction per process, from the first match it plays: module-level state"""

    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        if not _FIRST:
            _FIRST.append(int(rngs[0].integers(1, 5)))

    def act(self, obs):
        return np.full((obs.batch, 2), _FIRST[0], dtype=np.int64)


class OwnInterrupt(BasePolicy):
    """raises KeyboardInterrupt itself on its first move (no signal: a policy's bug)"""

    def act(self, obs):
        raise KeyboardInterrupt


class ResetCrash(BasePolicy):
    """raises in reset"""

    def reset(self, arena, team, rngs):
        raise ValueError("no reset for you")

    def act(self, obs):
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Hang(BasePolicy):
    """hangs on its Nth move (default 1): sleeps for an hour"""

    def act(self, obs):
        import time
        if obs.step + 1 >= int(self.arg or 1):
            time.sleep(3600)
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Chatty(BasePolicy):
    """stands still, and prints when made, reset and every step"""

    def __init__(self, arg=None):
        super().__init__(arg)
        print("chatty: made")

    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        print("chatty: reset")

    def act(self, obs):
        print("chatty: step", obs.step)
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Garble(BasePolicy):
    """raises on its first move with a message that would clear and recolour a terminal"""

    def act(self, obs):
        raise ValueError("evil\x1b[2J\x1b[31m\x07 red")


class Spin(BasePolicy):
    """hangs in a busy loop that swallows every exception, on its first move"""

    def act(self, obs):
        while True:
            try:
                x = 0
                while True:
                    x += 1
            except BaseException:
                pass


class Vandal(BasePolicy):
    """stands still and tries to rewrite the rules: attack and paths tables, its observation"""

    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        self.failed = []
        for attempt in (lambda: arena.attack.__setitem__(slice(None), False),
                        lambda: arena.path.__setitem__(slice(None), 0),
                        lambda: setattr(arena, "attack", np.zeros_like(arena.attack)),
                        lambda: setattr(arena.attack.flags, "writeable", True),
                        # past the arena's own __setattr__: reaches only its own view
                        lambda: object.__setattr__(arena, "attack", np.zeros_like(arena.attack)),
                        lambda: object.__setattr__(arena, "move", np.zeros_like(arena.move))):
            try:
                attempt()
            except (ValueError, AttributeError):
                self.failed.append(True)

    def act(self, obs):
        try:
            obs.enemy_cells[:] = 0
        except ValueError:
            pass
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Grudge(BasePolicy):
    """random, but its generator carries over from one batch to the next (state kept across
    reset): its matches depend on how chunks are shared among workers"""

    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        if not hasattr(self, "rng"):
            self.rng = np.random.default_rng(0)

    def act(self, obs):
        return self.rng.integers(0, 5, size=(obs.batch, 2))


class Counter(BasePolicy):
    """stands still for a number of steps that grows with every batch the process plays"""

    def reset(self, arena, team, rngs):
        super().reset(arena, team, rngs)
        _BATCHES[0] += 1
        self.wait = _BATCHES[0] % 7

    def act(self, obs):
        if obs.step < self.wait:
            return np.zeros((obs.batch, 2), dtype=np.int64)
        return np.full((obs.batch, 2), 4, dtype=np.int64)


class Slow(BasePolicy):
    """never moves, and takes 2 ms a step: a run long enough to interrupt"""

    def act(self, obs):
        import time
        time.sleep(0.002)
        return np.zeros((obs.batch, 2), dtype=np.int64)


class Eraser(BasePolicy):
    """stands still; on the Nth batch of the process (default 3) deletes every chunk file of
    the run folder $ARENA_TEST_ERASE, as a user cleaning up too early would"""

    def reset(self, arena, team, rngs):
        import os
        from pathlib import Path
        super().reset(arena, team, rngs)
        _BATCHES[0] += 1
        if _BATCHES[0] == int(self.arg or 3):
            for p in Path(os.environ["ARENA_TEST_ERASE"]).glob(".chunks/*.json"):
                p.unlink()

    def act(self, obs):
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


_HANDLED = tuple(
    getattr(signal, name)
    for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGALRM")
    if hasattr(signal, name)
)


@pytest.fixture(autouse=True)
def _signal_handlers_as_found():
    """Every test starts with the signal handlers the one before found: a test that leaves
    one changed (seen once in CI: after some test, a real Ctrl-C no longer stopped an
    in-process run) must not decide what a later test in the same worker sees."""
    before = {s: signal.getsignal(s) for s in _HANDLED}
    # and with Python's own Ctrl-C handler, as every `arena` process starts: arena takes
    # SIGINT only from that handler, and a test that cuts a run with a real Ctrl-C needs it
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    for s, handler in before.items():
        if signal.getsignal(s) is not handler:
            signal.signal(s, signal.SIG_DFL if handler is None else handler)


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
            "eraser": "arena_test_plugins:Eraser",
            "slow": "arena_test_plugins:Slow",
            "selfexit": "arena_test_plugins:SelfExit",
            "hardexit": "arena_test_plugins:HardExit",
            "firstseed": "arena_test_plugins:FirstSeed",
            "forkhelper": "arena_test_plugins:ForkHelper",
            "slowchild": "arena_test_plugins:SlowChild",
            "threadexit": "arena_test_plugins:ThreadExit",
            "atexit": "arena_test_plugins:AtExit",
            "exec": "arena_test_plugins:Exec",
            "owninterrupt": "arena_test_plugins:OwnInterrupt",
            "resetcrash": "arena_test_plugins:ResetCrash",
            "hang": "arena_test_plugins:Hang",
            "spin": "arena_test_plugins:Spin",
            "chatty": "arena_test_plugins:Chatty",
            "garble": "arena_test_plugins:Garble",
            "vandal": "arena_test_plugins:Vandal",
            "grudge": "arena_test_plugins:Grudge",
            "counter": "arena_test_plugins:Counter",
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
