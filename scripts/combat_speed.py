"""What the combat rules cost the engine: 100-match rounds on icra2019 under each rule set,
medians over repeats in one process (the same seeds every time), per round and per
match-step (a step of one match). random against random measures the engine, whose cost is
then most of a step; astar against scripted:focus a planner's match, which combat plays on
after its 2 vs 1.

    python scripts/combat_speed.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

from arena_cli.base.rules import parse_rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy

RULES = ("stag-hunt", "combat", "combat:hit=0.5")
PAIRINGS = (("random", "random"), ("astar", "scripted:focus"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    arena = read_map("icra2019").arena()
    seeds = [match_seed(0, 0, m) for m in range(100)]
    for blue, red in PAIRINGS:
        for text in RULES:
            rules, times = parse_rules(text), []
            for _ in range(args.repeats):
                start = time.perf_counter()
                result = play_batch(arena, make_policy(blue), make_policy(red), seeds, rules=rules)
                times.append(time.perf_counter() - start)
            median, steps = statistics.median(times), int(result.steps.sum())
            print(
                f"{blue} vs {red}, {text}: {median:.3f} s a round, {steps:,} match-steps, "
                f"{1e6 * median / steps:.1f} us a match-step"
            )


if __name__ == "__main__":
    main()
