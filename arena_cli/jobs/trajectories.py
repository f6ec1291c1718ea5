"""Trajectories: the paths that policies take from one spawn, played here and drawn by
`arena_cli.output.plots` (`arena plot-paths`)."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arena_cli.base.codes import ROBOTS, Observability, Outcome, Team
from arena_cli.base.errors import PolicyFailure, UsageError
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import PolicyCrash, match_spawn, play_batch, two_vs_one
from arena_cli.engine.registry import make_policy
from arena_cli.world.arena import Arena
from arena_cli.world.exposure import Exposure, hare_exposure


@dataclass(frozen=True)
class Trajectory:
    spec: str  # the blue policy's spec, as given
    positions: np.ndarray  # (steps + 1, 4, 2) int (x, y)
    outcome: str
    steps: int
    exposure: Exposure  # blue's robot-steps in the hare's range
    colour: str | None = None  # as asked for with SPEC@COLOUR; None: the palette's next
    combat: bool = False  # played under combat rules: the match went on after its 2 vs 1


def split_colour(text: str, is_colour: Callable[[str], bool]) -> tuple[str, str | None]:
    """(spec, colour) from "SPEC@COLOUR"; a spec without one (or a file whose name holds an
    @) comes back whole. `is_colour` says what the figure's library can draw."""
    spec, at, colour = text.rpartition("@")
    if not at or not spec:
        return text, None
    if is_colour(colour):
        return spec, colour
    files = [text, text.partition(":")[2]]  # the spec, or its argument, names a file a@b.pt
    if any(name and Path(name).is_file() for name in files):
        return text, None
    raise UsageError(
        f"--blue {text}: {colour!r} is not a colour; give a name (green, gold, red) or "
        "#rrggbb after the @"
    )


def parse_spawn(arena: Arena, text: str) -> np.ndarray:
    """Cell ids of a spawn written "x,y x,y x,y x,y" (blue1 blue2 red1 red2)."""
    pairs = text.split()
    if len(pairs) != 4 or not all(re.fullmatch(r"-?\d+,-?\d+", p) for p in pairs):
        raise UsageError(
            f'--spawn {text!r}: give four cells as "x,y x,y x,y x,y" (blue1 blue2 red1 red2)'
        )
    ids = []
    for robot, pair in zip(ROBOTS, pairs, strict=True):
        x, y = (int(v) for v in pair.split(","))
        if not (0 <= x < arena.width and 0 <= y < arena.height):
            raise UsageError(
                f"--spawn: {robot} at ({x}, {y}) is outside the {arena.width} x {arena.height} map"
            )
        if arena.cell_id[y, x] < 0:
            raise UsageError(f"--spawn: {robot} at ({x}, {y}) is on a wall cell")
        ids.append(int(arena.cell_id[y, x]))
    if len(set(ids)) < 4:
        raise UsageError("--spawn: two robots on one cell; every robot needs its own cell")
    blue, red = two_vs_one(arena.attack, np.array([ids]))
    if blue[0] or red[0]:
        team = "blue" if blue[0] else "red"
        raise UsageError(f"--spawn: {team} already has 2 vs 1 at step 0; choose another spawn")
    return np.array(ids, dtype=np.int64)


def seeded_spawn(arena: Arena, seed: int) -> tuple[int, np.ndarray]:
    """The spawn of `arena run --seed S`'s first match (round 0, match 0)."""
    s = match_seed(seed, 0, 0)
    return s, match_spawn(arena, s)


def play_trajectories(
    arena: Arena,
    blue_specs: list[str],
    red_spec: str,
    cells: np.ndarray,
    seed: int,
    steps: int | None,
    observability: Observability | str = Observability.FULL,
    timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
    colours: list[str | None] | None = None,
    rules: Rules = STAG_HUNT,
) -> list[Trajectory]:
    """One match per blue policy, all from the same spawn and the same match seed."""
    runs = []
    for spec in blue_specs:
        blue, red = make_policy(spec, timeout), make_policy(red_spec, timeout)
        try:
            result = play_batch(
                arena,
                blue,
                red,
                [seed],
                spawns=cells[None, :],
                trace=True,
                max_steps=steps,
                observability=observability,
                timeout=timeout,
                rules=rules,
            )
        except PolicyCrash as crash:
            who = spec if crash.team == "blue" else red_spec
            raise PolicyFailure(
                f"policy {who} ({crash.team}) {crash.detail} in the match of "
                f"{spec} against {red_spec} (seed {seed})"
            ) from None
        outcome = Outcome(int(result.outcome[0])).label
        # under combat the stag hunt is the match up to its first 2 vs 1: its exposure too
        upto = result.steps
        if result.first_2v1_step is not None and result.first_2v1_step[0] > 0:
            upto = result.first_2v1_step
        exposure = hare_exposure(arena, result.trace, upto, Team.BLUE)
        colour = colours[len(runs)] if colours else None
        positions = result.positions(arena, 0)
        steps, combat = int(result.steps[0]), result.health is not None
        runs.append(Trajectory(spec, positions, outcome, steps, exposure, colour, combat))
    return runs


def trajectory_rows(runs: list[Trajectory]) -> list[list]:
    """CSV rows policy, robot, step, x, y (step 0 the spawn)."""
    rows = []
    for run in runs:
        for r, robot in enumerate(ROBOTS):
            for step, (x, y) in enumerate(run.positions[:, r].tolist()):
                rows.append([run.spec, robot, step, x, y])
    return rows
