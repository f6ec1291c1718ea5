"""arena: tournaments and benchmarks for multi-robot strategy (ICRA-DJI RoboMaster AI Challenge)."""

from typing import Any


def __getattr__(name: str) -> Any:
    # read from the installed metadata on first use: importlib.metadata costs `arena --help`
    # a tenth of its start-up, and only --version and the files a job writes need it
    if name != "__version__":
        raise AttributeError(f"module 'arena_cli' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("arena-cli")
    except PackageNotFoundError:  # running from a source tree that was never installed
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found
