"""Which rules a match is played under (docs/rules.md sections 3 and 12): `stag-hunt`, the
paper's game that ends at the first 2 vs 1, or `combat`, health and damage played to the end.

A rule set is named on the command line like a policy, `NAME` or `NAME:key=value,...`:
`combat`, `combat:hit=0.8`, `combat:health=1000,damage=100`. Nothing here imports numpy: the
commands read it while `arena --help` starts.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from enum import StrEnum

# A robot's health at the start, and what one hit takes: the 2019 AI Challenge's figures (each
# robot starts with 2,000 health points; a 17 mm projectile on an armour plate takes 50)
HEALTH = 2000
DAMAGE = 50
HIT = 1.0  # the chance that a robot which attacks hits, each step
MAX_HEALTH = 1_000_000


class RuleSet(StrEnum):
    STAG_HUNT = "stag-hunt"
    COMBAT = "combat"


@dataclass(frozen=True)
class Rules:
    """A rule set and, for combat, its figures."""

    kind: RuleSet = RuleSet.STAG_HUNT
    health: int = HEALTH
    damage: int = DAMAGE
    hit: float = HIT

    @property
    def combat(self) -> bool:
        return self.kind is RuleSet.COMBAT

    @property
    def text(self) -> str:
        """The one spelling of these rules: the name, then the options that differ from their
        defaults, sorted (so equal rules give equal fingerprints)."""
        if not self.combat:
            return self.kind.value
        options = [
            f"{key}={value!r}" if isinstance(value, float) else f"{key}={value}"
            for key, value, default in (
                ("damage", self.damage, DAMAGE),
                ("health", self.health, HEALTH),
                ("hit", self.hit, HIT),
            )
            if value != default
        ]
        return self.kind.value + (":" + ",".join(options) if options else "")

    @property
    def hits_for_sure(self) -> bool:
        return self.hit >= 1.0


STAG_HUNT = Rules()
COMBAT = Rules(RuleSet.COMBAT)


def parse_rules(text: object, option: str = "--rules") -> Rules:
    """Rules from their spelling; ValueError with one line (what, and how to fix) if bad."""
    if not isinstance(text, str):
        raise ValueError(f"{option} must be a text such as combat, got a {type(text).__name__}")
    name, _, arg = text.strip().partition(":")
    try:
        kind = RuleSet(name.strip())
    except ValueError:
        shown = text if len(text) <= 40 else text[:40] + "…"
        raise ValueError(
            f"{option} {shown!r}: unknown rules; give stag-hunt or combat "
            "(combat:health=N,damage=N,hit=P)"
        ) from None
    if kind is RuleSet.STAG_HUNT:
        if arg:
            raise ValueError(f"{option}: stag-hunt takes no options, got {arg[:40]!r}")
        return STAG_HUNT
    rules = COMBAT
    seen: set[str] = set()
    for part in arg.split(",") if arg else ():
        key, sep, value = (s.strip() for s in part.partition("="))
        if not sep or key not in ("health", "damage", "hit"):
            raise ValueError(
                f"{option}: combat option {part[:40]!r} is not health=N, damage=N or hit=P"
            )
        if key in seen:
            raise ValueError(f"{option}: combat option {key} is given twice; give it once")
        seen.add(key)
        rules = replace(rules, **{key: _number(option, key, value)})
    return rules


def _number(option: str, key: str, value: str) -> int | float:
    if key == "hit":
        try:
            hit = float(value)
        except ValueError:
            hit = math.nan
        if not 0 < hit <= 1:
            raise ValueError(
                f"{option}: hit must be a probability above 0 and at most 1, got {value[:40]!r}"
            )
        return hit
    if not re.fullmatch(r"[0-9]{1,7}", value) or not 1 <= int(value) <= MAX_HEALTH:
        raise ValueError(
            f"{option}: {key} must be a whole number from 1 to {MAX_HEALTH:,}, got {value[:40]!r}"
        )
    return int(value)


def canonical_rules(value: object) -> object:
    """Rules text in its one spelling; text that does not parse is left for the check."""
    try:
        return parse_rules(value).text
    except ValueError:
        return value
