"""How far the enemy cells a team is given are from the truth, per observability.

Plays `arena run`'s matches (rounds x 100 from --seed, on the engine itself, with the same
seeds) of BLUE against RED and counts, over every
step and enemy the team has located (`enemy_known`): the share given on a wrong cell, and on a
cell more than one step from the truth. The team cannot tell its two enemies apart by sight, so
each step compares the given pair with the true pair in whichever order fits better; `order
changes` counts the steps at which that order changed within a match (a track swap).

    python scripts/estimate_errors.py --blue astar --red scripted:focus --rounds 2
"""

from __future__ import annotations

import argparse

import numpy as np

from arena_cli.base.codes import Team
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy


class Told:
    """A policy that also keeps what it was told each step (the engine plays it as it is)."""

    def __init__(self, policy) -> None:  # any policy
        self.policy, self.told = policy, []

    def reset(self, arena, team, rngs) -> None:
        self.policy.reset(arena, team, rngs)

    def act(self, obs):
        known = np.ones_like(obs.enemy_cells, bool) if obs.enemy_known is None else obs.enemy_known
        self.told.append((obs.enemy_cells.copy(), known.copy(), obs.active.copy()))
        return self.policy.act(obs)


def measure(blue: str, red: str, map_name: str, observability: str, seed: int, rounds: int):
    arena = read_map(map_name).arena()
    seeds = [match_seed(seed, r, m) for r in range(rounds) for m in range(100)]
    policies = {Team.BLUE: Told(make_policy(blue)), Team.RED: Told(make_policy(red))}
    result = play_batch(
        arena,
        policies[Team.BLUE],
        policies[Team.RED],
        seeds,
        observability=observability,
        trace=True,
    )
    counts = {team: np.zeros(4, dtype=np.int64) for team in Team}  # located, wrong, far, swaps
    for team, policy in policies.items():
        order = np.full(len(seeds), -1)
        for t, (given, known, active) in enumerate(policy.told):
            cells = result.trace[t]  # the true cells the team was told about at step t
            truth = cells[:, 2:] if team is Team.BLUE else cells[:, :2]
            same = arena.path[given, truth]
            crossed = arena.path[given[:, ::-1], truth][:, ::-1]
            both = known.all(axis=1) & active
            swap = both & (crossed.sum(axis=1) < same.sum(axis=1))
            steps = np.where(swap[:, None], crossed, same)
            live = known & active[:, None]
            decided = both & (crossed.sum(axis=1) != same.sum(axis=1))
            now = swap.astype(int)
            changed = decided & (order >= 0) & (order != now)
            order = np.where(decided, now, order)
            counts[team] += [
                live.sum(),
                (live & (steps > 0)).sum(),
                (live & (steps > 1)).sum(),
                changed.sum(),
            ]
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blue", default="astar")
    ap.add_argument("--red", default="scripted:focus")
    ap.add_argument("--map", default="icra2019")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--observability", nargs="+", default=["fused", "lidar", "camera"])
    args = ap.parse_args()
    print("observability,team,located_enemy_steps,wrong_cell,more_than_one_step_off,order_changes")
    for kind in args.observability:
        counts = measure(args.blue, args.red, args.map, kind, args.seed, args.rounds)
        for team, (located, wrong, far, swaps) in counts.items():
            print(
                f"{kind},{team.value},{located},{wrong / max(located, 1):.3f},"
                f"{far / max(located, 1):.3f},{swaps}"
            )


if __name__ == "__main__":
    main()
