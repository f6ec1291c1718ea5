"""`--scheduler` that is not a usable Dask scheduler (docs/tournaments.md, Dask; docs/rules.md
section 9): a server that answers other bytes, one that never answers, one with no workers. Each is
refused within a few seconds with one line and exit 2, and nothing is written."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app
from tests.helpers import invoke, one_error_line

pytest.importorskip("dask.distributed")
runner = CliRunner()


@contextmanager
def local_server(on_accept: Callable[[socket.socket], None]) -> Iterator[str]:
    """A TCP server on 127.0.0.1 that hands every connection to `on_accept`."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.2)
    kept: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            kept.append(conn)  # held open, so a silent server stays silent, not closed
            on_accept(conn)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(2)
        for conn in kept:
            conn.close()
        server.close()


def junk(conn: socket.socket) -> None:
    conn.sendall(b"SSH-2.0-OpenSSH_9.6\r\n" + b"\xff" * 64)


def silent(conn: socket.socket) -> None:
    pass


def run_on(scheduler: str, tmp_path) -> tuple[object, float]:
    out = tmp_path / "o"
    args = ["run", "--blue", "stop", "--red", "stop", "--matches", "2", "--quiet"]
    start = time.monotonic()
    result = runner.invoke(
        app, [*args, "--out", str(out), "--backend", "dask", "--scheduler", scheduler]
    )
    took = time.monotonic() - start
    assert not out.exists(), "nothing is written"
    assert "Traceback" not in result.output, result.output
    errors = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(errors) == 1, result.output
    return result, took


def test_a_server_that_answers_other_bytes_is_refused_at_once(tmp_path, monkeypatch):
    monkeypatch.setattr("arena_cli.jobs.backends.SCHEDULER_TIMEOUT_S", 1.0)
    with local_server(junk) as address:
        result, took = run_on(address, tmp_path)
    assert result.exit_code == 2, result.output
    assert "not a Dask scheduler" in result.output and address in result.output
    assert took < 3


def test_a_server_that_never_answers_is_refused_after_the_timeout(tmp_path, monkeypatch):
    monkeypatch.setattr("arena_cli.jobs.backends.SCHEDULER_TIMEOUT_S", 1.0)
    with local_server(silent) as address:
        result, took = run_on(address, tmp_path)
    assert result.exit_code == 2, result.output
    assert "did not answer within 1 s" in result.output and address in result.output
    assert took < 4


@contextmanager
def scheduler() -> Iterator[str]:
    """A real Dask scheduler on 127.0.0.1, with no workers, on its own thread's event loop."""
    import asyncio

    from distributed import Scheduler

    started, done = threading.Event(), threading.Event()
    address: list[str] = []

    async def main() -> None:
        async with Scheduler(host="127.0.0.1", port=0, dashboard_address="127.0.0.1:0") as s:
            address.append(s.address)
            started.set()
            while not done.is_set():
                await asyncio.sleep(0.05)

    thread = threading.Thread(target=lambda: asyncio.run(main()), daemon=True)
    thread.start()
    assert started.wait(10)
    try:
        yield address[0]
    finally:
        done.set()
        thread.join(5)


def test_a_scheduler_without_workers_is_refused_after_the_wait(tmp_path, monkeypatch):
    monkeypatch.setattr("arena_cli.jobs.backends.SCHEDULER_TIMEOUT_S", 2.0)
    monkeypatch.setenv("ARENA_DASK_WORKER_WAIT_S", "0.5")
    with scheduler() as address:
        result, took = run_on(address, tmp_path)
    assert result.exit_code == 2, result.output
    assert "has no workers" in result.output and "ARENA_DASK_WORKER_WAIT_S" in result.output
    assert took < 4


def test_a_bad_worker_wait_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("ARENA_DASK_WORKER_WAIT_S", "soon")
    with local_server(silent) as address:
        result, _ = run_on(address, tmp_path)
    assert result.exit_code == 2 and "ARENA_DASK_WORKER_WAIT_S" in result.output


def test_a_run_waits_for_the_first_worker_and_plays_on_it(tmp_path, monkeypatch):
    import subprocess
    import sys

    monkeypatch.setenv("ARENA_DASK_WORKER_WAIT_S", "60")
    out = tmp_path / "o"
    with scheduler() as address:
        worker = subprocess.Popen(  # joins while arena already waits
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1"]
            + ["--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            args = ["run", "--blue", "stop", "--red", "stop", "--matches", "2", "--quiet"]
            result = runner.invoke(
                app, [*args, "--out", str(out), "--backend", "dask", "--scheduler", address]
            )
        finally:
            worker.kill()
            worker.wait(10)
    assert result.exit_code == 0, result.output
    assert (out / "matches.csv").is_file()


@pytest.mark.parametrize("command", ["run", "tournament", "check"])
def test_a_dask_scheduler_that_does_not_answer_is_refused_before_anything_is_written(
    tmp_path, command, monkeypatch
):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr("arena_cli.jobs.backends.SCHEDULER_TIMEOUT_S", 0.5)  # the test's patience
    out = tmp_path / "o"
    dask = ["--backend", "dask", "--scheduler", "tcp://127.0.0.1:9"]
    if command == "run":
        args = ["run", "--blue", "stop", "--red", "stop", "--out", str(out), *dask]
    elif command == "tournament":
        args = ["tournament", "stop", "random", "--out", str(out), *dask]
    else:
        path = tmp_path / "base.yaml"
        path.write_text("matchups:\n- {name: a, blue: stop, red: stop, rounds: 1, matches: 5}\n")
        args = ["check", str(path), "--update", *dask]
    result = invoke(*args)
    assert result.exit_code == 2 and "cannot reach the Dask scheduler" in one_error_line(result)
    assert not out.exists() and not (tmp_path / "base.a.csv").exists()
