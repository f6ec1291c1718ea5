"""arena: tournaments and benchmarks for multi-robot strategy (ICRA-DJI RoboMaster AI Challenge)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("arena-cli")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"
