"""Guarded calls into policies (docs/rules.md "Failures"): deadlines, and the program's own
signal handlers left as they were."""

from __future__ import annotations

import signal
import time

import pytest

from arena_cli.engine import guard


def _busy(seconds: float) -> str:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass
    return "done"


@pytest.mark.skipif(not hasattr(signal, "SIGALRM"), reason="no SIGALRM here")
def test_a_programs_own_alarm_handler_and_timer_are_left_alone():
    fired = []

    def mine(signum, frame):
        fired.append(signum)

    previous = signal.signal(signal.SIGALRM, mine)
    signal.setitimer(signal.ITIMER_REAL, 100.0)
    try:
        with pytest.raises(guard.PolicyCallError, match="took longer than 0.2 s"):
            guard.call(_busy, 5.0, timeout=0.2)  # the watchdog still ends it
        assert guard.call(_busy, 0.01, timeout=5) == "done"
        assert signal.getsignal(signal.SIGALRM) is mine
        remaining, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 90 < remaining <= 100 and not fired
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.skipif(not hasattr(signal, "SIGALRM"), reason="no SIGALRM here")
def test_a_deadline_interrupts_a_sleeping_policy_when_the_alarm_is_free():
    start = time.monotonic()
    with pytest.raises(guard.PolicyCallError, match="took longer than 0.2 s"):
        guard.call(time.sleep, 30, timeout=0.2)
    assert time.monotonic() - start < 5


def test_whatever_a_policy_raises_is_one_line():
    def bad() -> None:
        raise SystemExit("bye\nnow")

    with pytest.raises(guard.PolicyCallError) as info:
        guard.call(bad)
    assert info.value.detail == "raised SystemExit: bye now"


def test_a_stop_whose_interrupt_was_lost_in_a_finalizer_still_ends_the_loops():
    """A signal handled while Python runs a `__del__` has its KeyboardInterrupt printed and
    dropped; the step loops look at arena's record of the stop too."""
    from arena_cli.engine.lockstep import play_batch
    from arena_cli.engine.registry import make_policy
    from arena_cli.world.arena import Arena
    from arena_cli.world.mapfile import load_map

    arena = Arena(load_map("open"))
    with guard.interrupt_handlers():
        guard._received.append(signal.SIGINT)  # what the handler records before it raises
        with pytest.raises(KeyboardInterrupt):
            play_batch(arena, make_policy("random"), make_policy("random"), [1, 2])
    assert not guard.stop_requested()  # handled: nothing left for a later loop
