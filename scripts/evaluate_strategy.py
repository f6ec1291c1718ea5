"""Pooled success rates of a blue policy against red policies, over several seeds and maps.

Each (map, red, seed) cell is exactly `arena run --blue BLUE --red RED --map MAP --seed SEED
--rounds R --matches 100` (the same match seeds, the same chunks), so every figure can be
checked with that command. Prints one line a (map, red): blue's and red's pooled success rate
with its 95% Wilson interval, the per-seed blue rates, timeouts and seconds a 100-match round.

    python scripts/evaluate_strategy.py --blue astar --red dqn:model1.pt --red scripted:focus \\
        --red astar:safe=0 --red stop --map icra2019 --map maze --seeds 0 1 2 --rounds 5
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.stats.intervals import wilson


def cell(args: tuple[str, str, str, int, int]) -> tuple[str, str, int, int, int, int, int, float]:
    """(map, red, seed, matches, blue successes, red successes, timeouts, seconds a round)."""
    blue, red, map_name, seed, rounds = args
    arena = read_map(map_name).arena()
    n = b = r = t = 0
    spent = 0.0
    for rnd in range(rounds):
        seeds = [match_seed(seed, rnd, m) for m in range(100)]
        start = time.perf_counter()
        res = play_batch(arena, make_policy(blue), make_policy(red), seeds)
        spent += time.perf_counter() - start
        n += len(seeds)
        b += int(res.blue_success.sum())
        r += int(res.red_success.sum())
        t += int((res.outcome == 3).sum())
    return map_name, red, seed, n, b, r, t, spent / rounds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blue", default="astar")
    parser.add_argument("--red", action="append", required=True)
    parser.add_argument("--map", action="append", default=None)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    maps = args.map or ["icra2019"]
    jobs = [
        (args.blue, red, m, s, args.rounds) for m in maps for red in args.red for s in args.seeds
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(cell, jobs))
    for m in maps:
        for red in args.red:
            rows = [x for x in results if x[0] == m and x[1] == red]
            n, b, r, t = (sum(x[k] for x in rows) for k in (3, 4, 5, 6))
            lo, hi = wilson(b, n)
            rlo, rhi = wilson(r, n)
            per_seed = " ".join(f"{100 * x[4] / x[3]:.1f}" for x in rows)
            speed = max(x[7] for x in rows)
            print(
                f"{m:9} {args.blue} vs {red:16} blue {100 * b / n:5.1f}% [{100 * lo:.1f}, "
                f"{100 * hi:.1f}]  red {100 * r / n:5.1f}% [{100 * rlo:.1f}, {100 * rhi:.1f}]"
                f"  timeouts {t:3}  seeds {per_seed}  {speed:.2f} s/round  (n={n})"
            )


if __name__ == "__main__":
    main()
