"""Where chunks are played: in this process, in local worker processes, or on a Dask cluster.

Every backend yields chunk outcomes in plan order, with a bounded number of chunks in flight,
so the caller saves, stops or decides (SPRT) at the same chunk boundaries whatever the
backend and the number of workers: the files are identical, bit for bit.

Worker processes are started with `spawn`, ignore Ctrl-C (the main process stops the run and
keeps what is finished), die with the main process, and are killed at once when a run stops
early, however busy they are.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import multiprocessing
import os
import signal
import socket
import struct
import sys
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Protocol

from arena_cli.base.errors import ArenaError, ArenaWarning, UsageError
from arena_cli.engine import guard
from arena_cli.jobs.chunks import Chunk, ChunkOutcome, Job, play_chunk
from arena_cli.jobs.settings import Backend, Execution

OnStep = Callable[[Chunk, int], None]  # (chunk, matches of it finished so far)

#: How long `--scheduler` may take to answer before arena gives up on it.
SCHEDULER_TIMEOUT_S = 5.0
#: How long arena waits for a scheduler's first worker; the environment variable overrides it.
WORKER_WAIT_S = 10.0
WORKER_WAIT_ENV = "ARENA_DASK_WORKER_WAIT_S"
# A Dask message over TCP starts with its length in 8 bytes, and a scheduler's first message
# (its handshake) is a few hundred bytes: a larger length is another protocol's bytes (an
# HTTP or SSH banner reads as exabytes), refused before Dask would try to allocate it.
MAX_HANDSHAKE_BYTES = 64 * 1024


Run = Callable[[Iterable[Chunk]], Iterator[ChunkOutcome]]


class ChunkPlayer(Protocol):
    """What plays a job's chunks: this process, local workers or a Dask cluster (the three
    below), each chosen by `backend_for` from the Execution's `Backend`. `session(job)`
    keeps the workers for several batches of one job's chunks (a league's rounds), each
    played by the `Run` it gives as `play` plays them."""

    def play(
        self, job: Job, chunks: Iterable[Chunk], on_step: OnStep | None = None
    ) -> Iterator[ChunkOutcome]: ...

    def session(self, job: Job) -> contextlib.AbstractContextManager[Run]: ...


class InProcess:
    """Chunks one after another in this process (progress is reported step by step)."""

    current: Chunk | None = None  # the chunk being played, for a report if a policy gets stuck

    def play(
        self, job: Job, chunks: Iterable[Chunk], on_step: OnStep | None = None
    ) -> Iterator[ChunkOutcome]:
        for chunk in chunks:
            told = None if on_step is None else (lambda k, c=chunk: on_step(c, k))
            self.current = chunk
            outcome = play_chunk(job, chunk, told)
            self.current = None
            yield outcome

    @contextlib.contextmanager
    def session(self, job: Job) -> Iterator[Run]:
        yield lambda chunks: self.play(job, chunks)


class LocalProcesses:
    """Chunks in `workers` spawned processes on this machine."""

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def play(
        self, job: Job, chunks: Iterable[Chunk], on_step: OnStep | None = None
    ) -> Iterator[ChunkOutcome]:
        with self.session(job) as run:
            yield from run(chunks)

    @contextlib.contextmanager
    def session(self, job: Job) -> Iterator[Run]:
        # spawn, not fork: safe beside torch's threads, and the same on every platform
        pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=start_worker,
            initargs=(job, os.getpid()),
        )
        finished, early = False, []

        def run(chunks: Iterable[Chunk]) -> Iterator[ChunkOutcome]:
            # each worker holds the job from its start: a chunk travels alone (a league's
            # job, every pairing on every map, is megabytes)
            whole = False
            try:
                yield from in_order(
                    lambda c: pool.submit(play_worker_chunk, c), chunks, 2 * self.workers, job
                )
                whole = True
            finally:
                if not whole:  # its caller stopped early: chunks may still be running
                    early.append(True)

        try:
            yield run
            finished = True
        finally:
            if finished and not early:
                pool.shutdown(wait=True)
            else:  # Ctrl-C, a failure, or a caller that stopped early: do not wait for anyone
                kill_pool(pool)


class DaskCluster:
    """Chunks on a Dask cluster: the scheduler at `scheduler`, or a LocalCluster of `workers`
    processes (one thread each). `Client.get_executor()` gives concurrent.futures futures, so
    the same in-order loop serves; only the `dask` extra is imported, and only here."""

    def __init__(self, workers: int, scheduler: str | None) -> None:
        self.workers, self.scheduler = workers, scheduler

    def play(
        self, job: Job, chunks: Iterable[Chunk], on_step: OnStep | None = None
    ) -> Iterator[ChunkOutcome]:
        with self.session(job) as run:
            yield from run(chunks)

    @contextlib.contextmanager
    def session(self, job: Job) -> Iterator[Run]:
        client, cluster = self._connect()
        try:
            executor = client.get_executor(pure=False)
            live = len(client.scheduler_info().get("workers", {})) or self.workers
            shared = client.scatter(job, broadcast=True)  # sent once, not with every chunk
            yield lambda chunks: in_order(
                lambda c: executor.submit(play_chunk_on_dask, shared, c), chunks, 2 * live, job
            )
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    def _connect(self, local: bool = True):  # (Client | None, LocalCluster | None)
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise UsageError(
                "--backend dask needs the dask extra: pip install 'arena-cli[dask]'"
            ) from None
        if self.scheduler is not None:
            # Dask's own handshake has no deadline and trusts the length a server sends
            probe_scheduler(self.scheduler)
            try:
                return Client(self.scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s"), None
            except (OSError, TimeoutError, ValueError) as exc:
                raise UsageError(
                    f"--scheduler {self.scheduler}: cannot reach the Dask "
                    f"scheduler ({type(exc).__name__}: {exc})"
                ) from None
        if not local:
            return None, None
        import dask

        try:
            # a worker a stuck policy ended is not retried: its chunk would only hang again
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
        except Exception as exc:
            raise ArenaError(
                f"--backend dask: the local Dask cluster did not start "
                f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})"
            ) from None
        return Client(cluster), cluster


def chunk_where(job: Job | None, chunk: Chunk) -> str:
    """A chunk as a failure names it: a tournament's pairing and pairs, or a run's round."""
    m = None if job is None else job.matchups[chunk.matchup]
    span = f"{chunk.start}-{chunk.stop - 1}"
    if m is not None and m.label:
        return f"{m.label}, {'pairs' if m.paired else 'matches'} {span}"
    return f"round {chunk.round}, matches {span}"


def in_order(
    submit: Callable[[Chunk], Future],
    chunks: Iterable[Chunk],
    window: int,
    job: Job | None = None,
) -> Iterator[ChunkOutcome]:
    """Keep up to `window` chunks in flight; yield their outcomes in plan order (a failure
    names its chunk by the `job`'s matchup)."""
    todo = iter(chunks)
    pending: deque[tuple[Chunk, Future]] = deque()

    def top_up() -> None:
        while len(pending) < window:
            chunk = next(todo, None)
            if chunk is None:
                return
            pending.append((chunk, submit(chunk)))

    top_up()
    while pending:
        chunk, future = pending.popleft()
        try:
            outcome = future.result()
        except (KeyboardInterrupt, GeneratorExit):
            raise
        except Exception as exc:
            # a process pool's worker, or a Dask worker, that died with the chunk
            if not isinstance(exc, BrokenProcessPool) and type(exc).__name__ != "KilledWorker":
                yield ChunkOutcome(
                    chunk,
                    [],
                    f"the backend failed while playing {chunk_where(job, chunk)} "
                    f"({type(exc).__name__}: {exc})",
                )
                return
            yield ChunkOutcome(
                chunk,
                [],
                f"a worker process ended while playing {chunk_where(job, chunk)}: a "
                "policy that ignored its --policy-timeout, ended its own process "
                "or ran out of memory",
            )
            return
        top_up()
        yield outcome


def kill_pool(pool: Executor) -> None:
    processes = list(getattr(pool, "_processes", None) or {})
    handles = getattr(pool, "_processes", None) or {}
    for pid in processes:
        process = handles.get(pid)
        if process is not None and process.is_alive():
            process.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for pid in processes:
        process = handles.get(pid)
        if process is not None:
            process.join(timeout=5)


def _end_silently(detail: str, interrupted: bool) -> str:
    return ""  # the main process reports the chunk


def play_chunk_on_dask(job: Job, chunk: Chunk) -> ChunkOutcome:
    """play_chunk in a Dask worker, where a policy stuck past its grace period ends the
    worker process (its thread cannot be unwound), as it ends a local worker."""
    if _end_silently not in guard._stuck:
        guard._stuck.append(_end_silently)
    return play_chunk(job, chunk)


_WORKER_JOB: list[Job] = []  # a local worker's job, from its start


def play_worker_chunk(chunk: Chunk) -> ChunkOutcome:
    """play_chunk in a local worker, of the job it was started with."""
    return play_chunk(_WORKER_JOB[0], chunk)


def start_worker(job: Job, parent: int) -> None:
    """A worker's start: leave signals to the main process, die with it, build the arenas."""
    _WORKER_JOB[:] = [job]
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warnings.simplefilter("ignore", ArenaWarning)  # the main process already said it
    sys.stdout = sys.stderr  # a policy's prints: the main process's stdout carries its tables
    guard._stuck.append(_end_silently)  # a stuck policy ends this worker
    _die_with_parent(parent)
    job.warm()


def _die_with_parent(parent: int) -> None:
    if sys.platform.startswith("linux"):
        # the kernel kills this process when its parent dies (PR_SET_PDEATHSIG = 1)
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before we could ask
        guard.exit_now(1)

    def watch() -> None:  # elsewhere, and as a second line of defence: poll
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                guard.exit_now(1)

    threading.Thread(target=watch, name="arena-parent-watch", daemon=True).start()


def check_backend(execution: Execution) -> None:
    """Refuse, before anything is written, a backend that cannot be had: the dask extra
    missing, or a scheduler that does not answer, is not one, or has no workers."""
    if Backend(execution.backend) is not Backend.DASK:
        return
    DaskCluster(execution.workers, None)._connect(local=False)  # the extra is installed
    if execution.scheduler is not None:
        probe_scheduler(execution.scheduler)


def probe_scheduler(address: str) -> int:
    """The number of workers of the Dask scheduler at `address`, or UsageError with one line:
    unreachable, silent for SCHEDULER_TIMEOUT_S, not Dask, or no worker within the wait."""
    wait = worker_wait_s()
    where = f"--scheduler {address}"
    try:
        _sniff(address, SCHEDULER_TIMEOUT_S, where)
        import asyncio  # here: the local backend, and `arena --help`, never need it

        workers = asyncio.run(_wait_for_workers(address, SCHEDULER_TIMEOUT_S, wait))
    except UsageError:
        raise
    except TimeoutError:
        raise UsageError(_silent(where)) from None
    except MemoryError:  # a length that passed the sniff, then other bytes: still not Dask
        raise UsageError(_not_dask(where)) from None
    except Exception as exc:  # refused, unknown host, closed, a message Dask cannot decode
        reason = " ".join(str(exc).split())[:200]
        raise UsageError(
            f"{where}: cannot reach the Dask scheduler ({type(exc).__name__}: {reason}); "
            "check the address that `dask scheduler` printed"
        ) from None
    if workers == 0:
        raise UsageError(
            f"{where}: the Dask scheduler has no workers after {wait:g} s; start one there "
            f"(dask worker {address}) or wait longer with {WORKER_WAIT_ENV}=SECONDS"
        )
    return workers


def worker_wait_s() -> float:
    """How long to wait for a scheduler's first worker: WORKER_WAIT_S, or the environment's."""
    text = os.environ.get(WORKER_WAIT_ENV, "").strip()
    if not text:
        return WORKER_WAIT_S
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value <= 86_400:
        raise UsageError(
            f"{WORKER_WAIT_ENV}={text[:40]!r}: must be a number of seconds from 0 to 86,400"
        )
    return value


def _silent(where: str) -> str:
    return (
        f"{where}: the server did not answer within {SCHEDULER_TIMEOUT_S:g} s as a Dask "
        "scheduler would; check the address and that `dask scheduler` runs there"
    )


def _not_dask(where: str, how: str = "it answered with other bytes") -> str:
    return (
        f"{where}: not a Dask scheduler ({how}); give the address "
        "that `dask scheduler` printed (tcp://HOST:8786)"
    )


def _sniff(address: str, timeout: float, where: str) -> None:
    """Over TCP, read the length that starts the server's first message, with a deadline and
    without allocating it: silence and other protocols are refused before Dask reads."""
    from distributed.comm.addressing import parse_address, parse_host_port

    scheme, loc = parse_address(address)
    if scheme != "tcp":
        return  # TLS and the rest: asyncio's deadline below still bounds the wait
    host, port = parse_host_port(loc)
    deadline = time.monotonic() + timeout
    with socket.create_connection((host, port), timeout=timeout) as conn:
        head = b""
        while len(head) < 8:
            conn.settimeout(max(deadline - time.monotonic(), 0.001))
            try:
                part = conn.recv(8 - len(head))
            except TimeoutError:
                raise UsageError(_silent(where)) from None
            if not part:
                raise UsageError(_not_dask(where, "it closed the connection without a word"))
            head += part
    (length,) = struct.unpack("Q", head)  # Dask's framing: native byte order
    if length > MAX_HANDSHAKE_BYTES:
        raise UsageError(_not_dask(where))


async def _wait_for_workers(address: str, timeout: float, wait: float) -> int:
    """Ask the scheduler for its workers (each ask within `timeout`) until one has joined or
    `wait` seconds have passed."""
    import asyncio

    from distributed.core import rpc

    give_up = time.monotonic() + wait
    async with rpc(address, timeout=timeout) as scheduler:
        while True:
            info = await asyncio.wait_for(scheduler.identity(), timeout)
            workers = len(info.get("workers", {})) if isinstance(info, dict) else 0
            if workers or time.monotonic() >= give_up:
                return workers
            await asyncio.sleep(min(0.2, max(give_up - time.monotonic(), 0)))


def backend_for(execution: Execution, n_chunks: int) -> ChunkPlayer:
    """The backend an execution asks for (one chunk, or one worker: this process)."""
    if Backend(execution.backend) is Backend.DASK:
        return DaskCluster(execution.workers, execution.scheduler)
    if execution.workers == 1 or n_chunks <= 1:
        return InProcess()
    return LocalProcesses(execution.workers)
