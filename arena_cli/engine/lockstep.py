"""The batched match engine (docs/rules.md "A match"): many matches advance in lockstep.

`Lockstep` is the one implementation of a step: `play_batch`, the DQN trainer and the
Gymnasium and PettingZoo environments all drive it. Robots are always in the order blue1,
blue2, red1, red2. Positions are kept as cell ids, shape (matches, 4); `Arena.cells` turns
them into (x, y).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from arena_cli.base.codes import (
    ATTACK_PAIRS,
    N_ACTIONS,
    ROBOT_TEAMS,
    FirstTwoVsOne,
    Observability,
    Outcome,
    Team,
)
from arena_cli.base.errors import MapError
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.base.readonly import read_only
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import LazyGenerators, SeedChild, match_sequences
from arena_cli.engine import combat, guard
from arena_cli.engine.observers import make_observers
from arena_cli.engine.policy import Observation, Policy
from arena_cli.world.arena import Arena

MAX_SPAWN_TRIES = 10_000
_OFF_DIAGONAL = ~np.eye(4, dtype=bool)
# Up to this many matches a step checks first for no conflict at all (numpy's cost per call,
# not per element, dominates such small batches; a larger one almost always has a conflict)
_FEW_ROWS = 16


@dataclass
class BatchResult:
    """Outcomes of a batch of matches; `trace[t]` holds every match's cells after step t.

    Under combat rules also each robot's final health and the first 2 vs 1 (FirstTwoVsOne
    codes, and its step: 0 for none), and with a trace each step's health."""

    outcome: np.ndarray  # (B,) Outcome codes
    steps: np.ndarray  # (B,) steps played
    blue_success: np.ndarray  # (B,) bool: blue had 2 vs 1 at the final step (combat: won)
    red_success: np.ndarray
    trace: np.ndarray | None  # (T + 1, B, 4) cell ids, or None
    health: np.ndarray | None = None  # (B, 4) int at the end; None under stag-hunt
    first_2v1: np.ndarray | None = None  # (B,) FirstTwoVsOne codes
    first_2v1_step: np.ndarray | None = None  # (B,) int
    health_trace: np.ndarray | None = None  # (T + 1, B, 4) int

    def positions(self, arena: Arena, row: int) -> np.ndarray:
        """(steps + 1, 4, 2) cells of one match, spawn first."""
        assert self.trace is not None
        return arena.cells[self.trace[: self.steps[row] + 1, row]]

    def healths(self, row: int) -> np.ndarray:
        """(steps + 1, 4) health of one match's robots, the spawn first (combat, traced)."""
        assert self.health_trace is not None
        return self.health_trace[: self.steps[row] + 1, row]


class PolicyCrash(Exception):
    """A policy raised, hung or returned bad actions; carries the matches finished before."""

    def __init__(self, team: str, row: int, detail: str, finished: BatchResult, done: np.ndarray):
        super().__init__(detail)
        self.team, self.row, self.detail = team, row, detail
        self.finished, self.done = finished, done


@functools.cache
def _pair_index(n_cells: int) -> np.ndarray:
    """(4, 4): `cells @ it` gives the flat indices of the pairs b1r1 b1r2 b2r1 b2r2 in an
    n_cells x n_cells table."""
    index = np.zeros((4, 4), dtype=np.int64)
    for k, (b, r) in enumerate(ATTACK_PAIRS):
        index[b, k] += n_cells
        index[r, k] += 1
    return index


def _pattern_table(rule: Callable[[int, int, int, int], bool]) -> np.ndarray:
    """(16,) bool: `rule(b1r1, b1r2, b2r1, b2r2)` for every pattern (bit k: pair k)."""
    return np.array([rule(*(p >> k & 1 for k in range(4))) for p in range(16)], dtype=bool)


_PAIR_BITS = np.array([1, 2, 4, 8], dtype=np.int64)
_BLUE_2V1 = _pattern_table(lambda b1r1, b1r2, b2r1, b2r2: (b1r1 & b2r1) | (b1r2 & b2r2))
_RED_2V1 = _pattern_table(lambda b1r1, b1r2, b2r1, b2r2: (b1r1 & b1r2) | (b2r1 & b2r2))


def two_vs_one(attack: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(blue has 2 vs 1, red has 2 vs 1) for positions shaped (B, 4)."""
    # one gather of the four attack pairs and one lookup of their pattern: a third of the
    # numpy calls of indexing pair by pair, which is what a small batch's step pays for
    att = attack.reshape(-1)[cells @ _pair_index(attack.shape[1])]  # b1r1 b1r2 b2r1 b2r2
    pattern = att @ _PAIR_BITS
    return _BLUE_2V1[pattern], _RED_2V1[pattern]


def caught(attack: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(B, 4) bool for cells (B, 4): [b, e] robot e is under a 2 vs 1, both its enemies
    attacking it. The engine's rule answers (lockstep.two_vs_one): asked with e's ally moved
    onto e's cell, the other team has its 2 vs 1 exactly when it has it on e."""
    cells = np.asarray(cells, dtype=np.int64)
    out = np.zeros(cells.shape, dtype=bool)
    for robot, team in enumerate(ROBOT_TEAMS):
        first, second = team.members
        ally = second if robot == first else first
        alone = cells.copy()
        alone[:, ally] = cells[:, robot]
        blue, red = two_vs_one(attack, alone)
        out[:, robot] = red if team is Team.BLUE else blue
    return out


def resolve_moves(move: np.ndarray, cells: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Simultaneous moves with the conflict rule, for (B, 4) cells and actions."""
    target = move[cells, actions]
    if len(cells) <= _FEW_ROWS and _apart(target, cells):
        # each robot goes where it aims (its own cell if blocked by a wall), as the rule
        # below gives, without its dozen numpy calls
        return target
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


def _apart(target: np.ndarray, cells: np.ndarray) -> bool:
    """No robot aims at another robot's cell or at another's target, in any row: then no
    conflict can arise. (Cells repeated within a row, which the engine never has, only make
    it answer False: the rule itself then decides.)"""
    for aims, now in zip(target.tolist(), cells.tolist(), strict=True):
        if len(set(aims)) < len(aims):
            return False
        for robot, cell in enumerate(aims):
            if cell in now and now.index(cell) != robot:
                return False
    return True


def spawn(arena: Arena, rng: np.random.Generator) -> np.ndarray:
    """Four distinct cells from the teams' spawn zones, redrawn until nobody has 2 vs 1."""
    blue = arena.ids(arena.spec.blue_spawn)
    red = arena.ids(arena.spec.red_spawn)
    attack = arena.attack
    for _ in range(MAX_SPAWN_TRIES):
        cells = np.array([*_pair(blue, rng), *_pair(red, rng)], dtype=np.int64)
        if len(set(cells.tolist())) < 4:
            continue
        blue_2v1, red_2v1 = two_vs_one(attack, cells[None])
        if not (blue_2v1[0] or red_2v1[0]):
            return cells
    raise MapError(
        f"map {arena.spec.name}: no spawn without a 2 vs 1 found in {MAX_SPAWN_TRIES} draws; "
        "enlarge the spawn zones or lower attack_range"
    )


def match_spawn(arena: Arena, seed: int, sequences: list | None = None) -> np.ndarray:
    """The spawn of the match with this seed (its first SeedSequence child draws it)."""
    sequences = match_sequences(seed) if sequences is None else sequences
    return spawn(arena, np.random.default_rng(sequences[SeedChild.SPAWN]))


def _pair(zone: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
    """Two distinct cells of a zone, every ordered pair equally likely."""
    first, second = rng.integers(len(zone)), rng.integers(len(zone) - 1)
    second += second >= first
    return zone[first], zone[second]


class BadActions(Exception):
    """A policy's answer broke the protocol; `row` is the first match it concerns."""

    def __init__(self, row: int, detail: str) -> None:
        super().__init__(detail)
        self.row, self.detail = row, detail


def _first(active: np.ndarray) -> int:
    """The first match still being played (the one a failure report names)."""
    return int(np.flatnonzero(active)[0]) if active.any() else 0


def checked_actions(policy: Policy, obs: Observation, timeout: float | None) -> np.ndarray:
    """Call a policy's `act` (guarded) and check its answer; raise BadActions if it fails."""
    n, active = obs.batch, obs.active
    try:
        acts = guard.call(lambda: np.asarray(policy.act(obs)), timeout=timeout)
    except guard.PolicyCallError as exc:
        raise BadActions(_first(active), exc.detail) from None
    if acts.shape != (n, 2):
        raise BadActions(
            _first(active), f"returned actions of shape {acts.shape}, expected ({n}, 2)"
        )
    if acts.dtype.kind not in "iu":
        raise BadActions(
            _first(active), f"returned actions of type {acts.dtype}, expected integers 0-4"
        )
    if n and _out_of_range(acts):
        # out of range somewhere: an error only where the match is still being played
        bad = active[:, None] & ((acts < 0) | (acts >= N_ACTIONS))
        if bad.any():
            row = int(np.flatnonzero(bad.any(axis=1))[0])
            raise BadActions(row, f"returned action {int(acts[bad][0])}, expected integers 0-4")
        acts = np.where(active[:, None], acts, 0)
    return acts.astype(np.int64, copy=False)


def _out_of_range(acts: np.ndarray) -> bool:
    """Some action is not 0-4 (in any row: the caller sorts out the ended ones)."""
    if acts.size <= 2 * _FEW_ROWS:  # Python's min and max beat two numpy reductions here
        values = acts.ravel().tolist()
        return min(values) < 0 or max(values) >= N_ACTIONS
    return bool(acts.min() < 0 or acts.max() >= N_ACTIONS)


@dataclass(frozen=True)
class StepResult:
    """What one step did, per row: `ended` by a 2 vs 1 (combat: a team out), `timed_out` at
    max_steps; under combat also which team won a match that finished this step."""

    blue_2v1: np.ndarray
    red_2v1: np.ndarray
    ended: np.ndarray
    timed_out: np.ndarray
    blue_won: np.ndarray | None = None
    red_won: np.ndarray | None = None


class Lockstep:
    """B matches advancing together: their cells, clocks, outcomes and both teams' knowledge.

    `observe(team)` gives a team's Observation; `step(actions)` applies one joint move (the
    rules' conflict rule), checks both teams for 2 vs 1 and ends matches; `restart(rows,
    cells)` begins new matches in some rows (environments that reset one episode at a time).
    """

    def __init__(
        self,
        arena: Arena,
        cells: np.ndarray,
        *,
        max_steps: int,
        observability: Observability | str = Observability.FULL,
        trace: bool = False,
        seeds: np.ndarray | None = None,
        rules: Rules = STAG_HUNT,
    ) -> None:
        """`seeds` (B,): the match seeds, which `lidar` observability draws its noise from
        (and combat its hits, when they may miss)."""
        n = len(cells)
        self.arena, self.max_steps = arena, int(max_steps)
        self.cells = np.array(cells, dtype=np.int64).reshape(n, 4)
        self.t = np.zeros(n, dtype=np.int64)  # steps played in each row's match
        self.clock = 0  # steps since the batch began: Observation.step
        self.active = np.ones(n, dtype=bool)
        self.outcome = np.full(n, Outcome.TIMEOUT, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.blue_success = np.zeros(n, dtype=bool)
        self.red_success = np.zeros(n, dtype=bool)
        self.observers = make_observers(observability, arena, n, seeds)
        self.history: list[np.ndarray] | None = [self.cells] if trace else None
        self.rules = rules
        self.health: np.ndarray | None = None
        if rules.combat:
            self.health = np.full((n, 4), rules.health, dtype=np.int64)
            self.first_2v1 = np.zeros(n, dtype=np.int64)  # FirstTwoVsOne.NONE
            self.first_2v1_step = np.zeros(n, dtype=np.int64)
            self.rolls = combat.HitRolls(rules, seeds, n)
            self.health_history = [self.health] if trace else None
        self._changed(active=True)

    @property
    def n(self) -> int:
        return len(self.cells)

    @property
    def everyone_plays(self) -> bool:
        """Every row's match is still being played (a mask by `active` would change nothing)."""
        return self._everyone_plays

    def _changed(self, active: bool) -> None:
        """The cells (and, if `active`, the rows still playing) changed: the read-only copies
        handed to policies are made again when next asked for, once for both teams."""
        self._shown_cells: np.ndarray | None = None
        self._shown_left: np.ndarray | None = None
        self._shown_health: np.ndarray | None = None
        if active:
            self._shown_active: np.ndarray | None = None
            self._everyone_plays = bool(self.active.all())

    def known_enemies(self, team: Team | str) -> tuple[np.ndarray, ...]:
        """(enemy cells as `team` knows them, visible or None, known or None), for arena's
        own use (the environments' features): not copied, so not to be handed to a policy."""
        return self.observers[Team(team)].observe(self.cells, self.t, self.active)

    def observe(self, team: Team | str) -> Observation:
        team = Team(team)
        if self._shown_cells is None:
            # both teams' (B, 2) halves, each C-contiguous, in one immutable copy: its views
            # are read-only, and no policy can make them writable
            halves = self.cells.reshape(len(self.cells), 2, 2).transpose(1, 0, 2)
            self._shown_cells = read_only(halves)
        if self._shown_active is None:
            self._shown_active = read_only(self.active)
        if self._shown_left is None:  # once a step, for both teams
            self._shown_left = read_only(self.max_steps - self.t)
        if self._shown_health is None and self.health is not None:
            halves = self.health.reshape(len(self.health), 2, 2).transpose(1, 0, 2)
            self._shown_health = read_only(halves)
        own, other = (0, 1) if team is Team.BLUE else (1, 0)
        observer = self.observers[team]
        if observer.exact:
            enemy_cells, visible, known = self._shown_cells[other], None, None
        else:
            enemy_cells, visible, known = observer.observe(self.cells, self.t, self.active)
            enemy_cells = read_only(enemy_cells)
        return Observation(
            self.clock,
            team.value,
            self._shown_cells[own],
            enemy_cells,
            self._shown_active,
            self.arena,
            None if visible is None else read_only(visible),
            None if known is None else read_only(known),
            self._shown_left,
            None if self._shown_health is None else self._shown_health[own],
            None if self._shown_health is None else self._shown_health[other],
            None if self.health is None else self.rules.health,
        )

    def step(self, actions: np.ndarray) -> StepResult:
        """Advance every active match by one joint move, (B, 4) actions; end matches."""
        if self.health is not None:
            return self._combat_step(actions)
        moved = resolve_moves(self.arena.move, self.cells, actions)
        everyone = self._everyone_plays  # then the masks by `active` below change nothing
        self.cells = moved if everyone else np.where(self.active[:, None], moved, self.cells)
        self.t += self.active
        self.clock += 1
        blue, red = two_vs_one(self.arena.attack, self.cells)
        ended = (blue | red) if everyone else self.active & (blue | red)
        late = (self.t >= self.max_steps) if everyone else self.active & (self.t >= self.max_steps)
        finished = ended | late
        some_finished = bool(finished.any())
        timed_out = late  # all False, unless some match finished
        if some_finished:  # else every update below would change nothing
            timed_out = late & ~ended
            code = np.where(blue & red, Outcome.DRAW, np.where(blue, Outcome.BLUE, Outcome.RED))
            self.outcome[ended] = code[ended]
            self.blue_success |= ended & blue
            self.red_success |= ended & red
            self.steps[finished] = self.t[finished]
            self.active &= ~finished
        self._changed(active=some_finished)
        if self.history is not None:
            self.history.append(self.cells)
        return StepResult(blue, red, ended, timed_out)

    def _combat_step(self, actions: np.ndarray) -> StepResult:
        """One step under combat (docs/rules.md section 12): an out robot stands still, a 2 vs
        1 is noted, every robot in shoots, and a team out or the last step ends the match."""
        assert self.health is not None
        health, active = self.health, self.active
        alive = health > 0
        actions = np.where(alive, actions, 0)  # an out robot stays where it is, a wreck
        moved = resolve_moves(self.arena.move, self.cells, actions)
        self.cells = np.where(active[:, None], moved, self.cells)
        self.t += active
        self.clock += 1
        live = combat.live_attacks(combat.pair_attacks(self.arena.attack, self.cells), health)
        blue = active & ((live[:, 0, 2] & live[:, 1, 2]) | (live[:, 0, 3] & live[:, 1, 3]))
        red = active & ((live[:, 2, 0] & live[:, 3, 0]) | (live[:, 2, 1] & live[:, 3, 1]))
        first = (self.first_2v1 == FirstTwoVsOne.NONE) & (blue | red)
        self.first_2v1[first] = (blue * FirstTwoVsOne.BLUE + red * FirstTwoVsOne.RED)[first]
        self.first_2v1_step[first] = self.t[first]
        shots = combat.targets(live, health)
        lost = combat.damage(shots, self.rolls.draw(active), self.rules.damage)
        health = np.where(active[:, None], np.maximum(health - lost, 0), health)
        self.health = health
        blue_out, red_out = (health[:, :2] == 0).all(axis=1), (health[:, 2:] == 0).all(axis=1)
        ended = active & (blue_out | red_out)
        late = active & (self.t >= self.max_steps)
        finished = ended | late
        blue_won = red_won = np.zeros(len(finished), dtype=bool)
        if finished.any():
            code = combat.verdict(health)
            blue_won, red_won = finished & (code == Outcome.BLUE), finished & (code == Outcome.RED)
            self.outcome[finished] = code[finished]
            self.blue_success |= blue_won
            self.red_success |= red_won
            self.steps[finished] = self.t[finished]
            self.active &= ~finished
        self._changed(active=bool(finished.any()))
        if self.history is not None:
            self.history.append(self.cells)
            self.health_history.append(health)
        return StepResult(blue, red, ended, late & ~ended, blue_won, red_won)

    def restart(self, rows: np.ndarray, cells: np.ndarray, seeds: np.ndarray | None = None) -> None:
        """Begin new matches in `rows` from (len(rows), 4) spawn cells (and their seeds)."""
        self.cells = self.cells.copy()
        self.cells[rows] = cells
        self.t[rows] = 0
        self.active[rows] = True
        self.outcome[rows] = Outcome.TIMEOUT
        self.steps[rows] = 0
        self.blue_success[rows] = self.red_success[rows] = False
        for observer in self.observers.values():
            observer.restart(rows, cells, seeds)
        if self.health is not None:
            self.health = self.health.copy()
            self.health[rows] = self.rules.health
            self.first_2v1[rows] = FirstTwoVsOne.NONE
            self.first_2v1_step[rows] = 0
            self.rolls.restart(rows, seeds)
        self._changed(active=True)

    def result(self) -> BatchResult:
        trace = np.stack(self.history) if self.history is not None else None
        result = BatchResult(
            self.outcome.copy(),
            self.steps.copy(),
            self.blue_success.copy(),
            self.red_success.copy(),
            trace,
        )
        if self.health is not None:
            result.health = self.health.copy()
            result.first_2v1 = self.first_2v1.copy()
            result.first_2v1_step = self.first_2v1_step.copy()
            if self.history is not None:
                result.health_trace = np.stack(self.health_history)
        return result


def play_batch(
    arena: Arena,
    blue: Policy,
    red: Policy,
    seeds: Sequence[int],
    *,
    observability: Observability | str = Observability.FULL,
    max_steps: int | None = None,
    trace: bool = False,
    spawns: np.ndarray | None = None,
    on_step: Callable[[int], None] | None = None,
    timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
    rules: Rules = STAG_HUNT,
) -> BatchResult:
    """Play one match per seed, all in lockstep, and return their outcomes.

    `spawns` (B, 4) cell ids replaces the seeded spawn draw (for plots of a chosen spawn);
    `on_step(finished)` is told after each step how many matches have ended; `timeout` bounds
    every call into a policy (seconds; None: no limit). A policy that fails raises
    PolicyCrash, which carries the matches finished before it.
    """
    max_steps = arena.spec.max_steps if max_steps is None else max_steps
    n = len(seeds)
    seqs = [match_sequences(int(s)) for s in seeds]
    if spawns is None:
        cells = np.zeros((n, 4), dtype=np.int64)
        for row, (seed, seq) in enumerate(zip(seeds, seqs, strict=True)):
            cells[row] = match_spawn(arena, int(seed), seq)
    else:
        cells = np.asarray(spawns, dtype=np.int64).reshape(n, 4)
    batch = Lockstep(
        arena,
        cells,
        max_steps=max_steps,
        observability=observability,
        trace=trace,
        seeds=np.asarray(seeds, dtype=np.uint64),
        rules=rules,
    )
    policies = ((Team.BLUE, blue), (Team.RED, red))
    with guard.interrupt_handlers(only_default=True):
        for (team, policy), k in zip(policies, (SeedChild.BLUE, SeedChild.RED), strict=True):
            try:
                guard.call(
                    policy.reset,
                    arena.view(),  # its own: what it forces onto it reaches nobody else
                    team.value,
                    LazyGenerators([s[k] for s in seqs]),
                    timeout=timeout,
                )
            except guard.PolicyCallError as exc:
                raise PolicyCrash(
                    team.value, 0, f"in reset {exc.detail}", batch.result(), np.zeros(n, dtype=bool)
                ) from None
        while batch.active.any():
            guard.raise_if_stopped()
            actions = []
            for team, policy in policies:
                try:
                    actions.append(checked_actions(policy, batch.observe(team), timeout))
                except BadActions as bad:
                    raise PolicyCrash(
                        team.value,
                        bad.row,
                        f"at step {batch.clock} {bad.detail}",
                        batch.result(),
                        ~batch.active,
                    ) from None
            batch.step(np.concatenate(actions, axis=1))
            if on_step is not None:
                on_step(int(n - batch.active.sum()))
    return batch.result()
