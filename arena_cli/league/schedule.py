"""Which blocks a league plays next. A round is chosen from the league as stored (never from
how fast its workers are), so the same league and seed give the same schedule:

1. **New entrants first.** A pairing of active entrants that has no spawn pair yet is played
   before any other, the newest entrant's pairings first (then by the other's age).
2. **Then the block that most narrows the ratings.** The Bradley-Terry fit of every stored
   match gives each pairing's expected score p; a spawn pair between a and b adds
   2 p (1 - p) (u u^T), u = e_a - e_b, to the fit's Fisher information. Of every pairing of
   active entrants, the one whose block would most shrink the sum of the active entrants'
   rating variances (the trace of the inverse information, by Sherman-Morrison) is played:
   an A-optimal design, one block at a time. The fit has one virtual drawn pair between
   every two entrants (PRIOR_PAIRS), so that an entrant that won every match does not draw
   every block to pin down a gap no result can.

Within a pairing, the block is on the map where it has the fewest pairs (then the first), at
the first pair not yet played or claimed. Blocks claimed by a process that is still at work
count as played; a dead process's are offered again where they were.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from arena_cli.league.store import Block, Entrant, StoredMatch
from arena_cli.stats.ratings import ELO_PER_NATURAL

Z95 = 1.959963984540054  # a 95% normal interval's half-width, in standard deviations
RIDGE = 1e-6  # information a rating has with no games: keeps the inverse finite
# virtual drawn spawn pairs between every two entrants, in the schedule's fit only: without
# them, a rating gap no result can pin down (an entrant that won every match) has a variance
# no block shrinks much, and such a pairing would take every block
PRIOR_PAIRS = 1.0


@dataclass
class Coverage:
    """The spawn pairs of each pairing on each map that are played, or being played."""

    taken: dict[tuple[int, int, int], list[tuple[int, int]]] = field(default_factory=dict)
    dead: dict[tuple[int, int, int], dict[int, int]] = field(default_factory=dict)

    def add(self, key: tuple[int, int, int], start: int, stop: int) -> None:
        self.taken.setdefault(key, []).append((start, stop))

    def pairs(self, key: tuple[int, int, int]) -> int:
        return sum(stop - start for start, stop in self.taken.get(key, ()))

    def next_block(self, key: tuple[int, int, int], size: int) -> Block:
        """The first pairs not taken, `size` of them (fewer up to the next taken range); a
        dead claim there is offered as it was."""
        start = 0
        ranges = sorted(self.taken.get(key, ()))
        for a, b in ranges:
            if a > start:
                break
            start = max(start, b)
        stop = start + size
        later = [a for a, _ in ranges if a > start]
        if later:
            stop = min(stop, min(later))
        stop = self.dead.get(key, {}).get(start, stop)
        return Block(key[0], key[1], key[2], start, stop)


def coverage(blocks: Sequence[tuple[Block, str, bool]]) -> Coverage:
    """From (block, state, owner gone) rows: done and live claims taken, dead claims offered."""
    cover = Coverage()
    for block, state, gone in blocks:
        key = (block.a, block.b, block.map)
        if state == "claimed" and gone:
            cover.dead.setdefault(key, {})[block.start] = block.stop
        else:
            cover.add(key, block.start, block.stop)
    return cover


def information(
    entrants: Sequence[Entrant], played: Sequence[StoredMatch]
) -> tuple[np.ndarray, np.ndarray]:
    """(ratings in natural log-odds, Fisher information) of the Bradley-Terry fit of every
    stored match, entrants in their order."""
    from arena_cli.jobs.standings import score_of
    from arena_cli.stats.ratings import bradley_terry

    n = len(entrants)
    at = {e.id: k for k, e in enumerate(entrants)}
    wins, games = np.zeros((n, n)), np.zeros((n, n))
    for r in played:
        a, b = at[r.a], at[r.b]
        s = score_of(r.outcome, "red" if r.swap else "blue")
        wins[a, b] += s
        wins[b, a] += 1.0 - s
        games[a, b] += 1
        games[b, a] += 1
    others = 1.0 - np.eye(n)
    wins += PRIOR_PAIRS * others  # a drawn pair: one point each way
    games += 2 * PRIOR_PAIRS * others
    theta = bradley_terry(n, wins) / ELO_PER_NATURAL if n > 1 else np.zeros(n)
    return theta, _fisher(theta, games)


def _fisher(theta: np.ndarray, games: np.ndarray) -> np.ndarray:
    p = 1.0 / (1.0 + np.exp(-(theta[:, None] - theta[None, :])))
    w = games * p * (1.0 - p)
    info = -w
    info[np.diag_indices_from(info)] = w.sum(axis=1)
    n = len(theta)
    # ratings are relative: the all-ones direction carries no information, and is pinned
    return info + np.ones((n, n)) / max(n, 1) + RIDGE * np.eye(n)


def widths(entrants: Sequence[Entrant], played: Sequence[StoredMatch]) -> dict[str, float]:
    """Each entrant's approximate 95% rating interval width in Elo (normal, from the fit's
    information): what `play --until` stops on."""
    if len(entrants) < 2:
        return {e.name: math.inf for e in entrants}
    _, info = information(entrants, played)
    cov = np.linalg.inv(info)
    return {
        e.name: float(2 * Z95 * math.sqrt(max(cov[k, k], 0.0)) * ELO_PER_NATURAL)
        for k, e in enumerate(entrants)
    }


def plan_round(
    entrants: Sequence[Entrant],
    played: Sequence[StoredMatch],
    cover: Coverage,
    n_maps: int,
    size: int,
    blocks: int,
) -> list[Block]:
    """Up to `blocks` blocks of `size` pairs, chosen one after another by the rules above
    (each counted as played when the next is chosen)."""
    active = [k for k, e in enumerate(entrants) if e.active]
    if len(active) < 2:
        return []
    ids = [e.id for e in entrants]
    theta, info = information(entrants, played)
    cov = np.linalg.inv(info)
    mask = np.zeros(len(entrants))
    mask[active] = 1.0
    pairings = list(combinations(active, 2))
    totals = {k: 0 for k in active}
    per_pairing = {}
    for i, j in pairings:
        n = sum(cover.pairs((ids[i], ids[j], m)) for m in range(n_maps))
        per_pairing[(i, j)] = n
        totals[i] += n
        totals[j] += n
    chosen: list[Block] = []
    for _ in range(blocks):
        fresh = [p for p in pairings if per_pairing[p] == 0]
        if fresh:
            i, j = min(fresh, key=lambda p: (-p[1], p[0]))
        else:
            # gains rounded before they are compared: machines that round the last bits
            # differently still break ties the same way (by the pairing's order)
            i, j = max(
                pairings,
                key=lambda p: (float(f"{_gain(cov, theta, mask, p, size):.9e}"), -p[0], -p[1]),
            )
        key = min(
            ((ids[i], ids[j], m) for m in range(n_maps)), key=lambda k: (cover.pairs(k), k[2])
        )
        block = cover.next_block(key, size)
        chosen.append(block)
        cover.add(key, block.start, block.stop)
        per_pairing[(i, j)] += block.pairs
        cov = _after(cov, theta, (i, j), block.pairs)
    return chosen


def _pull(theta: np.ndarray, pairing: tuple[int, int], pairs: int) -> tuple[np.ndarray, float]:
    i, j = pairing
    u = np.zeros(len(theta))
    u[i], u[j] = 1.0, -1.0
    p = 1.0 / (1.0 + math.exp(-(theta[i] - theta[j])))
    return u, 2.0 * pairs * p * (1.0 - p)


def _gain(
    cov: np.ndarray, theta: np.ndarray, mask: np.ndarray, pairing: tuple[int, int], pairs: int
) -> float:
    """How much a block of `pairs` pairs of `pairing` would shrink the active entrants'
    summed variance."""
    u, w = _pull(theta, pairing, pairs)
    cu = cov @ u
    return float(w * np.sum(mask * cu * cu) / (1.0 + w * (u @ cu)))


def _after(cov: np.ndarray, theta: np.ndarray, pairing: tuple[int, int], pairs: int) -> np.ndarray:
    u, w = _pull(theta, pairing, pairs)
    cu = cov @ u
    return cov - np.outer(cu, cu) * (w / (1.0 + w * (u @ cu)))
