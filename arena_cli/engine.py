"""The batched match engine (SPEC section 3): many matches advance in lockstep as numpy arrays.

Robots are always in the order blue1, blue2, red1, red2. Positions are kept as cell ids,
shape (matches, 4); `Arena.cells` turns them into (x, y).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from arena_cli.arena import Arena
from arena_cli.errors import MapError
from arena_cli.policy import Observation, Policy
from arena_cli.seeds import LazyGenerators, match_sequences

OUTCOMES = ("blue", "red", "draw", "timeout")
OBSERVABILITY = ("full", "fused")
MAX_SPAWN_TRIES = 10_000
_OFF_DIAGONAL = ~np.eye(4, dtype=bool)


@dataclass
class BatchResult:
    """Outcomes of a batch of matches; `trace[t]` holds every match's cells after step t."""

    outcome: np.ndarray  # (B,) index into OUTCOMES
    steps: np.ndarray  # (B,) steps played
    blue_success: np.ndarray  # (B,) bool: blue had 2 vs 1 at the final step
    red_success: np.ndarray
    trace: np.ndarray | None  # (T + 1, B, 4) cell ids, or None

    def positions(self, arena: Arena, row: int) -> np.ndarray:
        """(steps + 1, 4, 2) cells of one match, spawn first."""
        assert self.trace is not None
        return arena.cells[self.trace[: self.steps[row] + 1, row]]


class PolicyCrash(Exception):
    """A policy raised or returned bad actions; carries the matches finished before it."""

    def __init__(self, team: str, row: int, detail: str, finished: BatchResult, done: np.ndarray):
        super().__init__(detail)
        self.team, self.row, self.detail = team, row, detail
        self.finished, self.done = finished, done


_BLUE_ROBOTS, _RED_ROBOTS = np.array([0, 0, 1, 1]), np.array([2, 3, 2, 3])


def two_vs_one(attack: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(blue has 2 vs 1, red has 2 vs 1) for positions shaped (B, 4)."""
    att = attack[cells[:, _BLUE_ROBOTS], cells[:, _RED_ROBOTS]]  # b1r1 b1r2 b2r1 b2r2
    blue = (att[:, 0] & att[:, 2]) | (att[:, 1] & att[:, 3])
    red = (att[:, 0] & att[:, 1]) | (att[:, 2] & att[:, 3])
    return blue, red


def resolve_moves(move: np.ndarray, cells: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Simultaneous moves with the SPEC's conflict rule, for (B, 4) cells and actions."""
    target = move[cells, actions]
    onto = target[:, :, None] == cells[:, None, :]  # [b, i, j]: i's target is j's cell
    swap = (onto & onto.transpose(0, 2, 1)).any(axis=2)
    same = ((target[:, :, None] == target[:, None, :]) & _OFF_DIAGONAL).any(axis=2)
    stay = (target == cells) | swap | same
    for _ in range(4):  # each pass adds a stayer, so four passes settle it
        # the target is the cell of a robot that stays (i itself only when it stays anyway)
        now = stay | (onto & stay[:, None, :]).any(axis=2)
        if not (now ^ stay).any():
            break
        stay = now
    return np.where(stay, cells, target)


def spawn(arena: Arena, rng: np.random.Generator) -> np.ndarray:
    """Four distinct cells from the teams' spawn zones, redrawn until nobody has 2 vs 1."""
    blue = arena.ids(arena.spec.blue_spawn)
    red = arena.ids(arena.spec.red_spawn)
    attack = arena.attack
    for _ in range(MAX_SPAWN_TRIES):
        b1, b2, r1, r2 = (int(c) for c in (*_pair(blue, rng), *_pair(red, rng)))
        if len({b1, b2, r1, r2}) < 4:
            continue
        blue_2v1 = (attack[b1, r1] and attack[b2, r1]) or (attack[b1, r2] and attack[b2, r2])
        red_2v1 = (attack[r1, b1] and attack[r2, b1]) or (attack[r1, b2] and attack[r2, b2])
        if not (blue_2v1 or red_2v1):
            return np.array([b1, b2, r1, r2], dtype=np.int64)
    raise MapError(
        f"map {arena.spec.name}: no spawn without a 2 vs 1 found in {MAX_SPAWN_TRIES} draws; "
        "enlarge the spawn zones or lower attack_range"
    )


def match_spawn(arena: Arena, seed: int, sequences: list | None = None) -> np.ndarray:
    """The spawn of the match with this seed (its first SeedSequence child draws it)."""
    sequences = match_sequences(seed) if sequences is None else sequences
    return spawn(arena, np.random.default_rng(sequences[0]))


def _pair(zone: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
    """Two distinct cells of a zone, every ordered pair equally likely."""
    first, second = rng.integers(len(zone)), rng.integers(len(zone) - 1)
    second += second >= first
    return zone[first], zone[second]


def play_batch(
    arena: Arena,
    blue: Policy,
    red: Policy,
    seeds: Sequence[int],
    *,
    observability: str = "full",
    max_steps: int | None = None,
    trace: bool = False,
    spawns: np.ndarray | None = None,
    on_step: Callable[[int], None] | None = None,
) -> BatchResult:
    """Play one match per seed, all in lockstep, and return their outcomes.

    `spawns` (B, 4) cell ids replaces the seeded spawn draw (for plots of a chosen spawn);
    `on_step(finished)` is told after each step how many matches have ended.
    """
    if observability not in OBSERVABILITY:
        raise ValueError(f"observability must be one of {OBSERVABILITY}")
    max_steps = arena.spec.max_steps if max_steps is None else max_steps
    n = len(seeds)
    seqs = [match_sequences(int(s)) for s in seeds]
    if spawns is None:
        cells = np.zeros((n, 4), dtype=np.int64)
        for row, (seed, seq) in enumerate(zip(seeds, seqs, strict=True)):
            cells[row] = match_spawn(arena, int(seed), seq)
    else:
        cells = np.asarray(spawns, dtype=np.int64).reshape(n, 4)
    blue.reset(arena, "blue", LazyGenerators([s[1] for s in seqs]))
    red.reset(arena, "red", LazyGenerators([s[2] for s in seqs]))

    outcome = np.full(n, OUTCOMES.index("timeout"), dtype=np.int64)
    steps = np.full(n, max_steps, dtype=np.int64)
    blue_ok = np.zeros(n, dtype=bool)
    red_ok = np.zeros(n, dtype=bool)
    active = np.ones(n, dtype=bool)
    known = {"blue": cells[:, 2:].copy(), "red": cells[:, :2].copy()}
    history = [cells] if trace else []

    for step in range(max_steps):
        if not active.any():
            break
        acts = []
        for team, policy, own, enemy in (
            ("blue", blue, slice(0, 2), slice(2, 4)),
            ("red", red, slice(2, 4), slice(0, 2)),
        ):
            # copies: a policy that writes into its observation must not move the robots
            if observability == "full":
                known[team], seen = cells[:, enemy].copy(), None  # seen only if a policy asks
            else:
                seen = arena.vision[cells[:, own][:, :, None], cells[:, enemy][:, None, :]].any(1)
                known[team] = np.where(seen, cells[:, enemy], known[team])
            obs = Observation(step, team, cells[:, own].copy(), known[team].copy(), active.copy(),
                              arena, seen)  # fmt: skip
            try:
                acts.append(_checked_actions(policy, obs, active))
            except _BadActions as bad:
                finished = BatchResult(
                    outcome.copy(),
                    steps.copy(),
                    blue_ok.copy(),
                    red_ok.copy(),
                    np.stack(history) if history else None,
                )
                raise PolicyCrash(team, bad.row, f"at step {step} {bad.detail}", finished,
                                  ~active) from None  # fmt: skip
        actions = np.concatenate(acts, axis=1)
        moved = resolve_moves(arena.move, cells, actions)
        cells = np.where(active[:, None], moved, cells)
        blue_2v1, red_2v1 = two_vs_one(arena.attack, cells)
        ended = active & (blue_2v1 | red_2v1)
        code = np.where(blue_2v1 & red_2v1, 2, np.where(blue_2v1, 0, 1))
        outcome[ended] = code[ended]
        steps[ended] = step + 1
        blue_ok |= ended & blue_2v1
        red_ok |= ended & red_2v1
        active &= ~ended
        if trace:
            history.append(cells)
        if on_step is not None:
            on_step(int(n - active.sum()))
    return BatchResult(outcome, steps, blue_ok, red_ok, np.stack(history) if trace else None)


class _BadActions(Exception):
    def __init__(self, row: int, detail: str) -> None:
        super().__init__(detail)
        self.row, self.detail = row, detail


def _checked_actions(policy: Policy, obs: Observation, active: np.ndarray) -> np.ndarray:
    """Call a policy and check its answer; raise _BadActions naming the first bad match."""
    n = obs.batch
    detail, row = None, None
    try:
        acts = np.asarray(policy.act(obs))
        if acts.shape != (n, 2):
            detail = f"returned actions of shape {acts.shape}, expected ({n}, 2)"
        elif acts.dtype.kind not in "iu":
            detail = f"returned actions of type {acts.dtype}, expected integers 0-4"
        elif n and (acts.min() < 0 or acts.max() > 4):
            # out of range somewhere: an error only where the match is still being played
            bad = active[:, None] & ((acts < 0) | (acts > 4))
            if bad.any():
                row = int(np.flatnonzero(bad.any(axis=1))[0])
                detail = f"returned action {int(acts[bad][0])}, expected integers 0-4"
            acts = np.where(active[:, None], acts, 0)
    except Exception as exc:  # a plugin's bug must not take the finished matches with it
        text = " ".join(str(exc).split())  # one line, whatever the plugin's message
        text = text if len(text) <= 200 else text[:197] + "..."
        detail = f"raised {type(exc).__name__}: {text}"
    if detail is not None:
        raise _BadActions(int(np.flatnonzero(active)[0]) if row is None else row, detail)
    return acts.astype(np.int64, copy=False)
