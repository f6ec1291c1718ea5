"""Calling into a policy: each call has a deadline, and every way it can fail becomes one line.

`call` makes one guarded call; `interrupt_handlers` installs arena's own stop-signal handler.
Rules: docs/rules.md#9-failures-and-exit-codes; design: docs/architecture.md#calling-into-a-policy
"""

from __future__ import annotations

import _signal
import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, TypeVar

T = TypeVar("T")

STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class PolicyCallError(Exception):
    """A call into a policy failed; `detail` is one line: "raised X: ..." or "took longer..."."""

    def __init__(self, detail: str) -> None:
        super().__init__(detail)
        self.detail = detail


class ExitCalled(BaseException):
    """Raised instead of ending the process when a policy calls `os._exit` inside a guarded
    call, or an exec function (a BaseException, so that `except Exception` cannot swallow
    it)."""

    def __init__(self, code: object) -> None:
        what = "os.execv, which would replace arena" if code == "exec" else f"os._exit({code!r})"
        super().__init__(f"called {what}")


_REAL_EXIT = os._exit  # arena's own hard exits; what a policy reaches is `_exit_unless_inside`
_REAL_EXEC = (os.execv, os.execve)
_OWNER: list[int] = []  # the process whose exits are guarded (not a child a policy forks)
_KEEP_CODE: list[int] = []  # the exit code arena decided, once its command has ended


def exit_now(code: int) -> None:
    """End the process at once (no cleanup), as arena itself decides to."""
    _REAL_EXIT(code)


def keep_exit_code(code: int) -> None:
    """The command ended with `code`: an `os._exit` at interpreter exit (a plugin's atexit
    hook) cannot turn it into another."""
    _KEEP_CODE[:] = [code]


def _exit_unless_inside(code: int) -> None:
    """`os._exit` while arena plays: inside a policy's call it is the policy's failure (else
    a plugin's `os._exit(0)` would end a run with exit 0 and no output: a pass to CI).
    Elsewhere in arena's process (a policy's own thread, a destructor, an atexit hook) the
    process ends, but never with exit 0 unless arena decided 0; in a child process that a
    policy forked, it exits as asked."""
    if not _OWNER or _OWNER[0] != os.getpid():
        _REAL_EXIT(code)
    if threading.get_ident() in _inside:
        raise ExitCalled(code)
    if _KEEP_CODE:
        _REAL_EXIT(_KEEP_CODE[0])
    if code != 0:  # a failure already, which is what CI must see
        _REAL_EXIT(code)
    with contextlib.suppress(BaseException):
        sys.stderr.write(
            f"error: os._exit({code!r}) was called outside arena's calls into "
            "a policy (by a policy's thread or destructor?); arena stops with exit 1\n"
        )
        sys.stderr.flush()
    _REAL_EXIT(1)


def _no_exec(*args: object) -> None:
    """`os.execv`/`os.execve` in arena's process would replace arena, exit code included."""
    if _OWNER and _OWNER[0] == os.getpid():
        raise ExitCalled("exec")
    if len(args) == 2:
        _REAL_EXEC[0](*args)  # type: ignore[arg-type]
    else:
        _REAL_EXEC[1](*args)  # type: ignore[arg-type]


def _catch_exits() -> None:
    """Route `os._exit` (and `posix._exit`, the same function) through `_exit_unless_inside`
    and refuse `os.execv`/`os.execve` in this process, once; a child process (a worker, or
    one a policy forks) exits and execs as before."""
    import posix

    _OWNER[:] = [os.getpid()]
    os._exit = posix._exit = _exit_unless_inside  # type: ignore[assignment]
    os.execv = posix.execv = os.execve = posix.execve = _no_exec  # type: ignore[assignment]


class _Deadline(BaseException):
    """Raised into a policy's call when its time is up (a BaseException, so that a policy's
    `except Exception` cannot swallow it)."""


_received: list[int] = []  # signals arena's handler received; non-empty means "stop"
_inside: dict[int, list[bool]] = {}  # thread ident -> its guarded call's "timed out" flag
_timed: dict[int, tuple[float, float]] = {}  # thread ident -> (its call's timeout, deadline)


def stop_requested() -> bool:
    return bool(_received)


def raise_if_stopped() -> None:
    """Raise arena's stop in a loop that the handler's own KeyboardInterrupt may have missed:
    a signal handled while Python ran a finalizer (a `__del__`, a weakref callback) has its
    exception printed and dropped, and the loop would go on for ever."""
    if _received:
        raise KeyboardInterrupt


GRACE_S = 3.0  # how long a call may ignore its deadline before arena gives up on the process
STUCK_EXIT = 1
INTERRUPTED_EXIT = 130
_REPEAT_S = 0.2  # how often Ctrl-C is raised again into a policy that swallowed it
_stuck: list[Callable[[str, bool], str]] = []  # hooks: tidy up, return the one line to print
_stop_since: list[float] = []  # when arena's stop signal reached a guarded call


@contextmanager
def when_stuck(hook: Callable[[str, bool], str]) -> Iterator[None]:
    """Within the block, a policy that ignores its deadline (or Ctrl-C) for GRACE_S ends the
    process; `hook(detail, interrupted)` runs first (keep what is finished, with status
    "interrupted" when `interrupted`) and returns the line to print."""
    _stuck.append(hook)
    try:
        yield
    finally:
        _stuck.remove(hook)


def _give_up(detail: str, interrupted: bool = False) -> None:
    message = detail
    for hook in reversed(_stuck):
        with contextlib.suppress(BaseException):  # the process ends next, whatever it did
            message = hook(message, interrupted)
    if message:  # a worker's hook returns "": its main process reports the chunk
        sys.stderr.write(f"error: {message}\n")
        sys.stderr.flush()
    exit_now(INTERRUPTED_EXIT if interrupted else STUCK_EXIT)


def _on_stop_signal(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    if threading.get_ident() in _inside and _alarm_is_free() and not _stop_since:
        # inside a policy, which may swallow it: raise it again until the call ends
        _stop_since.append(time.monotonic())
        if _raw_handler() is not _on_alarm:
            signal.signal(signal.SIGALRM, _on_alarm)
        signal.setitimer(signal.ITIMER_REAL, _REPEAT_S, _REPEAT_S)
    raise KeyboardInterrupt


@contextmanager
def interrupt_handlers(
    signals: tuple[int, ...] = STOP_SIGNALS, only_default: bool = False
) -> Iterator[None]:
    """Within the block, these signals stop arena (as KeyboardInterrupt) and are told apart
    from a policy that raises KeyboardInterrupt itself. Outside the main thread: no-op.

    `only_default`: take over only Ctrl-C, and only while Python's own handler has it (a
    library call such as `play_batch` leaves a program's own handlers alone).
    """
    if only_default:
        signals = tuple(
            s for s in (signal.SIGINT,) if signal.getsignal(s) is signal.default_int_handler
        )
    if not signals or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _on_stop_signal) for s in signals}
    _received.clear()
    _stop_since.clear()
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        _received.clear()  # handled: a later loop in this process must not stop for it


def describe_exception(exc: BaseException) -> str:
    """`raised Type: message` on one line, cut to 200 characters."""
    text = " ".join(str(exc).split())
    text = text if len(text) <= 200 else text[:197] + "..."
    return f"raised {type(exc).__name__}" + (f": {text}" if text else "")


def call(
    fn: Callable[..., T],
    *args: Any,
    timeout: float | None = None,
    passthrough: tuple[type[BaseException], ...] = (),
) -> T:
    """fn(*args), a policy's method or factory; raise PolicyCallError on any failure.

    Exceptions of the `passthrough` types (arena's own one-line errors, which a plugin may
    raise for a bad option) propagate unchanged.
    """
    ident = threading.get_ident()
    if ident in _inside:  # a guarded call inside another: the outer one's deadline covers it
        return fn(*args)
    if os._exit is _REAL_EXIT:
        _catch_exits()
    fired = [False]
    armed = bool(timeout and timeout > 0)
    main_thread = ident == threading.main_thread().ident
    in_main = main_thread and _alarm_is_free()
    _inside[ident] = fired
    # what a policy prints goes to stderr: stdout carries the command's own tables (--json
    # and --csv must parse); only in the main thread, as sys.stdout is one for every thread
    stdout = sys.stdout
    try:
        try:
            if armed:
                _arm(ident, timeout, fired, in_main)  # type: ignore[arg-type]
            if main_thread:
                sys.stdout = sys.stderr
            result = fn(*args)
        finally:
            if main_thread:
                sys.stdout = stdout
            _leave(ident, fired, armed, in_main)
    except BaseException as exc:
        # tidy up again: an alarm may have cut the first tidy-up short (none can come now)
        if main_thread:
            sys.stdout = stdout
        _leave(ident, fired, armed, in_main)
        if isinstance(exc, _Deadline):
            fired[0] = True
        elif isinstance(exc, ExitCalled):
            raise PolicyCallError(str(exc)) from None
        elif isinstance(exc, KeyboardInterrupt) and stop_requested():
            raise  # arena's own Ctrl-C or SIGTERM, which reached us inside the policy
        elif isinstance(exc, passthrough) and not fired[0]:
            raise
        elif not fired[0]:
            raise PolicyCallError(describe_exception(exc)) from None
    if fired[0]:  # timed out; or it caught the timeout and went on, or ended just in time
        raise PolicyCallError(_late(timeout))
    return result


def _alarm_is_free() -> bool:
    """SIGALRM may carry deadlines: it exists, and the program has no handler or timer of its
    own on it (then the watchdog thread raises them, as in other threads)."""
    if not hasattr(signal, "SIGALRM"):
        return False
    handler = _raw_handler()
    if handler is _on_alarm:
        return True
    return handler in (signal.SIG_DFL, None) and signal.getitimer(signal.ITIMER_REAL)[0] == 0


def _raw_handler() -> Any:
    """SIGALRM's handler as the interpreter holds it: `signal.getsignal` wraps the defaults in
    an enum on every call, which cost a tenth of a random-vs-random step."""
    return _signal.getsignal(signal.SIGALRM)


def _leave(ident: int, fired: list[bool], armed: bool, in_main: bool) -> None:
    """Unregister the call; an alarm already on its way then finds nothing armed."""
    _timed.pop(ident, None)
    _inside.pop(ident, None)
    if armed:
        _disarm(ident, fired, in_main)
    elif _stop_since and in_main:
        signal.setitimer(signal.ITIMER_REAL, 0)  # the repeated Ctrl-C, if no deadline was


def _late(timeout: float | None) -> str:
    return f"took longer than {timeout:g} s (the --policy-timeout)"


def _arm(ident: int, timeout: float, fired: list[bool], in_main: bool) -> None:
    _timed[ident] = (timeout, time.monotonic() + timeout)
    if in_main:
        if _raw_handler() is not _on_alarm:
            signal.signal(signal.SIGALRM, _on_alarm)  # once per process; idle when unarmed
        signal.setitimer(signal.ITIMER_REAL, timeout, 1.0)  # then every second, if ignored
    else:
        _watchdog().arm(ident, timeout, fired)


def _disarm(ident: int, fired: list[bool], in_main: bool) -> None:
    if in_main:
        signal.setitimer(signal.ITIMER_REAL, 0)
    else:
        _watchdog().disarm(ident, fired)


def _on_alarm(signum: int, frame: FrameType | None) -> None:
    ident = threading.get_ident()
    if _stop_since and ident in _inside:
        if _stuck and time.monotonic() > _stop_since[0] + GRACE_S:
            _give_up(f"a policy went on for {GRACE_S:g} s after Ctrl-C, ignoring it", True)
        raise KeyboardInterrupt
    _overdue(ident)


def _overdue(ident: int) -> None:
    """The call in this thread is past its deadline: raise into it, or give the process up."""
    fired = _inside.get(ident)
    timing = _timed.get(ident)
    if fired is None or timing is None:
        return  # a late alarm after the call ended
    fired[0] = True
    timeout, deadline = timing
    if _stuck and time.monotonic() > deadline + GRACE_S:
        _give_up(
            f"a policy took longer than {timeout:g} s (the --policy-timeout) and went on "
            f"for {GRACE_S:g} s more, ignoring it"
        )
    raise _Deadline


class _Watchdog(threading.Thread):
    """Raises _Deadline into threads whose call is overdue (polled every 50 ms)."""

    def __init__(self) -> None:
        super().__init__(name="arena-policy-watchdog", daemon=True)
        self.lock = threading.Lock()
        self.due: dict[int, tuple[float, list[bool]]] = {}

    def arm(self, ident: int, timeout: float, fired: list[bool]) -> None:
        with self.lock:
            self.due[ident] = (time.monotonic() + timeout, fired)

    def disarm(self, ident: int, fired: list[bool]) -> None:
        with self.lock:
            self.due.pop(ident, None)
            if fired[0]:  # a timeout raised too late to land in the call: withdraw it
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(ident), None)

    def run(self) -> None:
        while True:
            time.sleep(0.05)
            now = time.monotonic()
            with self.lock:
                for ident, (when, fired) in list(self.due.items()):
                    if now >= when:
                        fired[0] = True
                        self.due[ident] = (now + 1.0, fired)  # again in a second, if ignored
                        timing = _timed.get(ident)
                        if _stuck and timing is not None and now > timing[1] + GRACE_S:
                            _give_up(
                                f"a policy took longer than {timing[0]:g} s (the "
                                f"--policy-timeout) and went on for {GRACE_S:g} s more, "
                                "ignoring it"
                            )
                        ctypes.pythonapi.PyThreadState_SetAsyncExc(
                            ctypes.c_ulong(ident), ctypes.py_object(_Deadline)
                        )


_dog: list[_Watchdog] = []
_dog_lock = threading.Lock()


def _watchdog() -> _Watchdog:
    with _dog_lock:
        if not _dog:
            _dog.append(_Watchdog())
            _dog[0].start()
        return _dog[0]
