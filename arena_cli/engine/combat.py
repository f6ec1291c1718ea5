"""The combat rules' step (docs/rules.md section 12): who each robot shoots, whether it hits,
and the health it takes; batched over matches.

Robots are in the order blue1, blue2, red1, red2; health is (B, 4) integers, 0 for a robot
that is out. An out robot neither attacks nor is attacked.
"""

from __future__ import annotations

import numpy as np

from arena_cli.base.codes import Outcome
from arena_cli.base.rules import Rules
from arena_cli.base.seeds import SeedChild, child_sequence

# each robot's two enemies, robot 1 first: a tie in health goes to the first
_ENEMIES = ((2, 3), (2, 3), (0, 1), (0, 1))


def pair_attacks(attack: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(B, 4, 4) bool: [b, i, j] robot i attacks robot j (of the other team)."""
    cells = np.asarray(cells, dtype=np.int64)
    out = np.zeros((len(cells), 4, 4), dtype=bool)
    for i in (0, 1):
        for j in (2, 3):
            out[:, i, j] = out[:, j, i] = attack[cells[:, i], cells[:, j]]
    return out


def live_attacks(attacks: np.ndarray, health: np.ndarray) -> np.ndarray:
    """(B, 4, 4) bool: `pair_attacks` between robots that are both still in."""
    alive = health > 0
    return attacks & alive[:, :, None] & alive[:, None, :]


def targets(live: np.ndarray, health: np.ndarray) -> np.ndarray:
    """(B, 4) int: the enemy each robot shoots (the one it attacks with the lowest health,
    then the lower robot number), or -1 where it attacks no enemy that is still in; `live`
    from `live_attacks`."""
    out = np.full(health.shape, -1, dtype=np.int64)
    for robot, (first, second) in enumerate(_ENEMIES):
        a, b = live[:, robot, first], live[:, robot, second]
        second_first = b & (~a | (health[:, second] < health[:, first]))
        out[:, robot] = np.where(second_first, second, np.where(a, first, -1))
    return out


def damage(shoots: np.ndarray, hits: np.ndarray, damage_per_hit: int) -> np.ndarray:
    """(B, 4) int: the health each robot loses this step, from every robot's target
    (`targets`) and whether its shot hits, (B, 4) bool."""
    lost = np.zeros(shoots.shape, dtype=np.int64)
    for robot in range(4):
        target = shoots[:, robot]
        rows = np.flatnonzero((target >= 0) & hits[:, robot])
        np.add.at(lost, (rows, target[rows]), damage_per_hit)
    return lost


# the end's rule, by the sign of blue's total health less red's: the team with more health
# left wins, an equal total is a draw (so a team that is out loses to one that is not, and
# two teams out draw)
_BY_SIGN = np.array([Outcome.RED, Outcome.DRAW, Outcome.BLUE], dtype=np.int64)


def verdict(health: np.ndarray) -> np.ndarray:
    """(B,) Outcome codes for (B, 4) health at a combat match's end (_BY_SIGN)."""
    blue, red = health[:, :2].sum(axis=1), health[:, 2:].sum(axis=1)
    return _BY_SIGN[np.sign(blue - red) + 1]


def verdict_of(health: list[int]) -> Outcome:
    """`verdict` of one match's four healths, without arrays (a record read back)."""
    blue, red = health[0] + health[1], health[2] + health[3]
    return Outcome(int(_BY_SIGN[(blue > red) - (blue < red) + 1]))


HIT_BLOCK = 16  # steps of hits drawn at once per match: one generator call every 16 steps


class HitRolls:
    """Each match's hits, drawn from the COMBAT child of its seed: four uniforms a step (one a
    robot, in robot order, whether or not it shoots), so a match's draws depend on nothing but
    its seed and its steps. They are drawn HIT_BLOCK steps at a time (the same numbers as one
    draw a step) and kept as hits, so a step costs a few array operations. With `hit` 1
    nothing is drawn."""

    def __init__(self, rules: Rules, seeds: np.ndarray | None, n: int) -> None:
        self.p, self.sure = rules.hit, rules.hits_for_sure
        self.seeds = None if seeds is None else np.asarray(seeds, dtype=np.uint64).copy()
        self.generators: list[np.random.Generator | None] = [None] * n
        self.block = np.zeros((n, HIT_BLOCK, 4), dtype=bool)
        self.offset = np.full(n, HIT_BLOCK, dtype=np.int64)  # HIT_BLOCK: draw the next block

    def restart(self, rows: np.ndarray, seeds: np.ndarray | None) -> None:
        if seeds is not None and self.seeds is not None:
            self.seeds[rows] = seeds
        for row in np.asarray(rows).tolist():
            self.generators[row] = None
        self.offset[rows] = HIT_BLOCK

    def draw(self, active: np.ndarray) -> np.ndarray:
        """(B, 4) bool: which robots hit this step (rows not active draw nothing)."""
        n = len(active)
        if self.sure:
            return np.ones((n, 4), dtype=bool)
        if self.seeds is None:
            raise ValueError("combat with hit below 1 needs the match seeds")
        for row in np.flatnonzero(active & (self.offset >= HIT_BLOCK)).tolist():
            rng = self.generators[row]
            if rng is None:
                rng = np.random.default_rng(child_sequence(int(self.seeds[row]), SeedChild.COMBAT))
                self.generators[row] = rng
            self.block[row] = rng.random((HIT_BLOCK, 4)) < self.p
            self.offset[row] = 0
        rows = np.arange(n)
        out = self.block[rows, np.minimum(self.offset, HIT_BLOCK - 1)] & active[:, None]
        self.offset += active
        return out
