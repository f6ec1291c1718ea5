"""The policy protocol that built-in and third-party policies implement: `Factory(arg)`,
`reset(arena, team, rngs)` once per batch (one Generator per match), `act(observation)` every
step ((matches, 2) integers 0-4), and optionally `reset_rows(rows, rngs)`.

Contract and why: docs/rules.md#4-policies; writing one: docs/policies.md#writing-a-policy
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from arena_cli.base.codes import TEAMS

if TYPE_CHECKING:
    from arena_cli.world.arena import Arena

__all__ = ["TEAMS", "BasePolicy", "Observation", "Policy", "parse_options"]


@dataclass(frozen=True)
class Observation:
    """What one team may know at one step, for every match of the batch (read-only arrays).

    Cells are the arena's cell ids; `own`, `enemies` give the same positions as (x, y).
    Enemies are given as the team knows them under the match's observability: where
    `enemy_known` is False the team has never located that enemy, and `enemy_cells` holds a
    placeholder there, the arena's `centre_cell` (never a cell the team has not seen it on).
    """

    step: int  # steps played since the batch started: 0 before the first move
    team: str  # "blue" or "red"
    own_cells: np.ndarray  # (B, 2) int: our robot 1 and robot 2
    enemy_cells: np.ndarray  # (B, 2) int: the enemies' known cells (placeholder if unknown)
    active: np.ndarray  # (B,) bool: matches still being played (others' actions are ignored)
    arena: Arena
    visible: np.ndarray | None = None  # (B, 2) bool, when the engine computed it already
    known: np.ndarray | None = None  # (B, 2) bool; None: every enemy is known
    # (B,) int: steps each match has left before it times out (max_steps minus its steps
    # played; a real match's clock is in sight of both teams); None: not given
    steps_left: np.ndarray | None = None
    # (B, 2) int: each robot's health under combat rules (0: out, a wreck that stays on its
    # cell); known to both teams, as a referee system shows it; None under stag-hunt
    own_health: np.ndarray | None = None
    enemy_health: np.ndarray | None = None
    max_health: int | None = None  # the health a robot starts with (combat rules)

    @property
    def batch(self) -> int:
        return len(self.active)

    @property
    def own(self) -> np.ndarray:
        """(B, 2, 2) int (x, y) of our two robots."""
        return self.arena.cells[self.own_cells]

    @property
    def enemies(self) -> np.ndarray:
        """(B, 2, 2) int (x, y) of the enemies as known."""
        return self.arena.cells[self.enemy_cells]

    @property
    def own_out(self) -> np.ndarray:
        """(B, 2) bool: our robot is out (combat rules; never under stag-hunt)."""
        if self.own_health is None:
            return np.zeros(self.own_cells.shape, dtype=bool)
        return self.own_health <= 0

    @property
    def enemy_out(self) -> np.ndarray:
        """(B, 2) bool: that enemy is out (combat rules; never under stag-hunt)."""
        if self.enemy_health is None:
            return np.zeros(self.enemy_cells.shape, dtype=bool)
        return self.enemy_health <= 0

    @property
    def enemy_known(self) -> np.ndarray:
        """(B, 2) bool: the team knows where this enemy is (or was last seen)."""
        if self.known is None:
            return np.ones(self.enemy_cells.shape, dtype=bool)
        return self.known

    @property
    def enemy_visible(self) -> np.ndarray:
        """(B, 2) bool: enemy seen by either of our robots right now."""
        if self.visible is not None:
            return self.visible
        return self.arena.vision[self.own_cells[:, :, None], self.enemy_cells[:, None, :]].any(1)


@runtime_checkable
class Policy(Protocol):
    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None: ...

    def act(self, obs: Observation) -> np.ndarray: ...


class BasePolicy:
    """Convenience base: stores what reset receives; subclasses implement `act`."""

    #: one line of help, shown by `arena policies`
    help = ""

    def __init__(self, arg: str | None = None) -> None:
        self.arg = arg

    def reset(self, arena: Arena, team: str, rngs: Sequence[np.random.Generator]) -> None:
        self.arena, self.team, self.rngs = arena, team, rngs

    def act(self, obs: Observation) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """Metadata for run.json (a checkpoint's sha256, resolved options)."""
        return {}


def parse_options(arg: str | None, allowed: dict[str, type], policy: str) -> dict[str, Any]:
    """Parse `key=value,key=value` policy options; unknown or malformed ones raise SpecError."""
    from arena_cli.base.errors import SpecError

    out: dict[str, Any] = {}
    if not arg:
        return out
    for part in arg.split(","):
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SpecError(
                f"policy {policy}: option {part!r} is not key=value (options: {', '.join(allowed)})"
            )
        if key not in allowed:
            raise SpecError(
                f"policy {policy}: unknown option {key!r} (options: {', '.join(allowed)})"
            )
        if key in out:  # which one was meant? Neither is taken silently
            raise SpecError(f"policy {policy}: option {key} is given twice; give it once")
        kind = allowed[key]
        try:
            out[key] = kind(value.strip())
        except ValueError:
            if isinstance(kind, type) and issubclass(kind, Enum):
                choices = ", ".join(str(c.value) for c in kind)
                raise SpecError(
                    f"policy {policy}: option {key}={value!r} is not one of {choices}"
                ) from None
            raise SpecError(
                f"policy {policy}: option {key}={value!r} is not a valid {kind.__name__}"
            ) from None
    return out
