"""A throwaway PostgreSQL server for the league's tests, started from the machine's
PostgreSQL programs (Debian's `postgresql` package) in a folder of its own, listening on a
Unix socket only. `.ci/run` starts one with `python -m tests.postgres_server` (it prints the
server's URL, for ARENA_TEST_POSTGRES_URL); without that, the tests start their own."""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path


class Unavailable(Exception):
    """No server can be started here: why."""


def _program(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    versions = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return versions[-1] if versions else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start() -> tuple[str, Callable[[], None]]:
    """(the server's URL, without a database; a function that stops it and removes it)."""
    initdb, pg_ctl = _program("initdb"), _program("pg_ctl")
    if initdb is None or pg_ctl is None:
        raise Unavailable("PostgreSQL's programs are not installed (apt-get install postgresql)")
    root = Path(tempfile.mkdtemp(prefix="arena-pg-", dir="/tmp"))  # a short socket path
    prefix: list[str] = []
    if os.geteuid() == 0:  # PostgreSQL refuses to run as root: as its own user
        import pwd

        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            raise Unavailable("running as root, and there is no postgres user") from None
        os.chown(root, user.pw_uid, user.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    data, port = root / "data", _free_port()
    made = subprocess.run(
        [*prefix, initdb, "-D", str(data), "-A", "trust", "-U", "arena", "--no-sync"],
        capture_output=True,
        text=True,
    )
    if made.returncode != 0:
        shutil.rmtree(root, ignore_errors=True)
        raise Unavailable(f"initdb failed: {made.stderr.strip()[-200:]}")
    options = f"-p {port} -k {root} -c listen_addresses='' -c fsync=off"
    started = subprocess.run(
        [*prefix, pg_ctl, "-D", str(data), "-o", options, "-l", str(root / "log"), "-w", "start"],
        capture_output=True,
        text=True,
    )
    if started.returncode != 0:
        shutil.rmtree(root, ignore_errors=True)
        raise Unavailable(f"the server did not start: {started.stderr.strip()[-200:]}")

    def stop() -> None:
        subprocess.run([*prefix, pg_ctl, "-D", str(data), "-m", "immediate", "stop"])
        shutil.rmtree(root, ignore_errors=True)

    return f"postgresql://arena@/?host={root}&port={port}", stop


if __name__ == "__main__":
    try:
        url, _ = start()
    except Unavailable as exc:
        print(f"no PostgreSQL server for the tests: {exc}", file=sys.stderr)
        sys.exit(1)
    print(url)
