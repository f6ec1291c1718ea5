"""A league's settings, fixed when it is made and read back (untrusted) from its database,
and what identifies an entrant: its spec and the fingerprint of what that spec plays."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

from arena_cli.base.codes import Observability
from arena_cli.base.limits import MAX_BOOTSTRAP, MAX_SEED, MAX_STEPS
from arena_cli.base.rules import STAG_HUNT
from arena_cli.base.seeds import match_seed
from arena_cli.jobs.settings import (
    BOOTSTRAP,
    LIDAR_HELP,
    OBSERVABILITY_HELP,
    RULES_HELP,
    RulesField,
    Settings,
    setting,
)

PAIRS = 10  # spawn pairs a block: what one scheduling step plays of one pairing on one map
MAX_PAIRS = 10_000


@dataclass(frozen=True)
class LeagueSettings(Settings, RulesField):
    """Everything that decides a league's matches (the schedule decides which are played)."""

    maps: tuple[str, ...] = setting("The league's maps, as --map names them.", low=1)
    map_sha256: tuple[str, ...] = setting("Each map's layout sha256.", low=1)
    pairs: int = setting("Colour-swapped spawn pairs a block.", PAIRS, low=1, high=MAX_PAIRS)
    seed: int = setting("Base seed of the spawns.", 0, low=0, high=MAX_SEED)
    max_steps: int | None = setting(
        "Steps before a timeout [default: each map's].", None, low=1, high=MAX_STEPS
    )
    observability: Observability = setting(OBSERVABILITY_HELP, Observability.FULL)
    lidar: str = setting(LIDAR_HELP, "")
    bootstrap: int = setting(
        "Bootstrap resamples for the rating intervals.", BOOTSTRAP, low=1, high=MAX_BOOTSTRAP
    )
    # last, and left out of the JSON under stag-hunt: a league made before --rules reads back
    rules: str = setting(RULES_HELP, STAG_HUNT.text)

    def check_together(self) -> None:
        from arena_cli.base.errors import UsageError

        if len(self.maps) != len(self.map_sha256):
            raise UsageError("--map: a sha256 for every map")
        if not all(isinstance(m, str) for m in (*self.maps, *self.map_sha256)):
            raise UsageError("--map: maps are named by strings")

    def pair_seed(self, pair: int) -> int:
        """Spawn pair `pair`'s seed, the same for every pairing and map: a tournament's of
        the same seed (pair p is its round 0, match p), so their matches are the same."""
        return match_seed(self.seed, 0, pair)


def fingerprint(described: dict[str, Any], arena: str | None = None) -> str:
    """What an entrant plays, as one hash: its checkpoint's sha256 (if it has one), the
    package and version that provide its policy, and arena's version (this one's, or the
    one that played an imported tournament)."""
    from arena_cli import __version__

    key = {
        "package": described.get("package"),
        "version": described.get("version"),
        "sha256": described.get("sha256"),
        "arena": arena or __version__,
    }
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def free_name(spec: str, taken: list[str]) -> str:
    """An entrant's name: its spec, or spec#2, #3...: a spec added again (a changed checkpoint)."""
    if spec not in taken:
        return spec
    k = 2
    while f"{spec}#{k}" in taken:
        k += 1
    return f"{spec}#{k}"
