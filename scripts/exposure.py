"""Time in the hare's range, per blue policy: the measure behind the paper's path figure.

For each blue policy, the matches of `arena run --blue SPEC --red RED --map MAP --seed SEED
--rounds R --matches 100`, traced: blue's success rate and the share of blue robot-steps in
the hare's attack range (`arena_cli.world.exposure`). Writes a CSV and prints it.

    python scripts/exposure.py --blue dqn:model1-terminal.pt --blue dqn:model1-terminal-r2.pt \\
        --blue astar --red stop --out results/paper/exposure.csv
"""

from __future__ import annotations

import argparse
import csv
import sys

from arena_cli.base.codes import Team
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.stats.intervals import wilson
from arena_cli.world.exposure import Exposure, hare_exposure


def measure(spec: str, red: str, map_name: str, seed: int, rounds: int) -> list:
    arena = read_map(map_name).arena()
    total, wins, matches = Exposure(0, 0), 0, 0
    for r in range(rounds):
        seeds = [match_seed(seed, r, m) for m in range(100)]
        result = play_batch(arena, make_policy(spec), make_policy(red), seeds, trace=True)
        total = total + hare_exposure(arena, result.trace, result.steps, Team.BLUE)
        wins += int(result.blue_success.sum())
        matches += len(seeds)
    low, high = wilson(wins, matches)
    return [
        spec,
        red,
        map_name,
        matches,
        f"{wins / matches:.4f}",
        f"{low:.4f}",
        f"{high:.4f}",
        total.exposed,
        total.robot_steps,
        f"{total.share:.4f}",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blue", action="append", required=True)
    ap.add_argument("--red", default="stop")
    ap.add_argument("--map", default="icra2019")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    header = [
        "blue",
        "red",
        "map",
        "matches",
        "blue_success_rate",
        "ci_low",
        "ci_high",
        "exposed_robot_steps",
        "robot_steps",
        "hare_exposure",
    ]
    rows = [measure(b, args.red, args.map, args.seed, args.rounds) for b in args.blue]
    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    if args.out:
        with open(args.out, "w", newline="") as handle:
            csv.writer(handle, lineterminator="\n").writerows([header, *rows])


if __name__ == "__main__":
    main()
