"""Stop signals held back while a job writes its final files.

A job's info file must describe exactly the files beside it. Its final write is therefore made
short (a stopped tournament skips its slow parts) and then shielded: within `held_back()`
Ctrl-C, SIGTERM and SIGHUP are noted instead of raised, and no deadline alarm (`guard`'s
SIGALRM, which repeats every second at a policy that ignores its timeout) can cut it short.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from arena_cli.engine.guard import STOP_SIGNALS


@contextmanager
def held_back() -> Iterator[list[int]]:
    """Within the block, stop signals and alarms are noted, not raised; yields those noted.

    Outside the main thread (where Python runs no signal handler) it changes nothing.
    """
    noted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return

    def note(signum: int, frame: FrameType | None) -> None:
        noted.append(signum)

    alarm = getattr(signal, "SIGALRM", None)
    timer = signal.setitimer(signal.ITIMER_REAL, 0) if alarm is not None else (0.0, 0.0)
    held = (*STOP_SIGNALS, *([alarm] if alarm is not None else []))
    previous = {s: signal.signal(s, note) for s in held}
    try:
        yield noted
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        if timer[0] > 0:  # a guarded call's deadline, still running around the block
            signal.setitimer(signal.ITIMER_REAL, *timer)
