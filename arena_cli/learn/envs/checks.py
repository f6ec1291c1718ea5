"""The environments' constructor arguments, checked before anything is built: a bad one is
one ValueError that names the argument and what it may be (a negative `max_steps` or a NaN
timeout would otherwise fail deep in the engine, or never)."""

from __future__ import annotations

import math
from collections.abc import Iterable

from arena_cli.base.codes import Observability, Team
from arena_cli.base.limits import (
    MAX_ENVS,
    MAX_POLICY_TIMEOUT_S,
    MAX_STEPS,
    MIN_POLICY_TIMEOUT_S,
)
from arena_cli.base.rules import Rules, parse_rules
from arena_cli.learn.dqn import Reward
from arena_cli.learn.views import View

RENDER_MODES = ("human", "rgb_array", "ansi")


def _is_int(value: object) -> bool:
    # a bool is an int to Python, never a count to a user; numpy integers are ints here
    return not isinstance(value, bool) and hasattr(value, "__index__")


def count(name: str, value: object, high: int) -> int:
    """`value` as an int from 1 to `high`."""
    if not _is_int(value) or not 1 <= int(value) <= high:  # type: ignore[call-overload]
        raise ValueError(f"{name} must be an integer from 1 to {high:,}, got {value!r}")
    return int(value)  # type: ignore[call-overload]


def num_envs(value: object) -> int:
    return count("num_envs", value, MAX_ENVS)


def max_steps(value: object, default: int) -> int:
    """A match's length: from 1 to MAX_STEPS, or None for `default` (the map's)."""
    if value is None:
        return default
    if not _is_int(value) or not 1 <= int(value) <= MAX_STEPS:  # type: ignore[call-overload]
        raise ValueError(
            f"max_steps must be an integer from 1 to {MAX_STEPS:,} (or None: the map's), "
            f"got {value!r}"
        )
    return int(value)  # type: ignore[call-overload]


def policy_timeout(value: object) -> float | None:
    """Seconds one call into the opponent may take, as `--policy-timeout`; None: no limit."""
    if value is None:
        return None
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or math.isnan(value) or not MIN_POLICY_TIMEOUT_S <= value <= MAX_POLICY_TIMEOUT_S:  # type: ignore[arg-type]
        raise ValueError(
            f"policy_timeout must be None (no limit) or a number of seconds from "
            f"{MIN_POLICY_TIMEOUT_S:g} to {MAX_POLICY_TIMEOUT_S:,g}, got {value!r}"
        )
    return float(value)  # type: ignore[arg-type]


def choice(name: str, value: object, allowed: Iterable[str]) -> str:
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
    return str(value)


def render_mode(value: object) -> str | None:
    if value is not None and value not in RENDER_MODES:
        raise ValueError(
            f"render_mode must be one of None, {', '.join(RENDER_MODES)}, got {value!r}"
        )
    return value  # type: ignore[return-value]


def game(observability: object, reward: object) -> tuple[Observability, Reward]:
    """What every environment takes: the observability and the reward."""
    seen = choice("observability", observability, (o.value for o in Observability))
    return Observability(seen), Reward(choice("reward", reward, (r.value for r in Reward)))


def team_side(team: object, actions: object) -> tuple[Team, str]:
    """What the team environments take besides: the learner's team and its action space."""
    side = Team(choice("team", team, (t.value for t in Team)))
    return side, choice("actions", actions, ("pair", "joint"))


def rules(value: object) -> Rules:
    """The rules an environment plays: `stag-hunt` (the default) or `combat[:...]`."""
    return parse_rules(value, "rules")


def observation(value: object) -> View:
    """The view a learner is given: `positions`, `tactical`, `grid` or `grid:K`."""
    if not isinstance(value, str | View):
        raise ValueError(f"observation must be a string such as 'tactical', got {value!r}")
    return View.parse(value)
