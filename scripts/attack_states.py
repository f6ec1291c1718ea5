"""What blue's robots attack at the end of each match of a traced run (docs/paper.md).

    arena run --blue dqn:model1.pt --red stop --trace --out results/tmp/m1 --quiet
    python scripts/attack_states.py results/tmp/m1

Counts, over the matches that timed out, how many ended with blue attacking the hare only
(the stag hunt's safe payoff, paid every step), the stag only, or nothing.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from arena_cli.learn.dqn.rewards import HARE, NONE, STAG, targets
from arena_cli.world.arena import build_arena
from arena_cli.world.goals import choose_stag
from arena_cli.world.mapfile import load_map


def main(run: Path) -> None:
    info = json.loads((run / "run.json").read_text())
    arena = build_arena(load_map(info["settings"]["map"]))
    names = {NONE: "nothing", HARE: "hare", STAG: "stag"}
    tally: Counter[str] = Counter()
    steps_attacking = []
    timeouts = 0
    for line in (run / "trace.jsonl").read_text().splitlines():
        match = json.loads(line)
        pos = arena.ids(np.array(match["positions"]))  # (T + 1, 4)
        own, enemies = pos[:, :2], pos[:, 2:]
        index = choose_stag(arena, own, enemies)
        rows = np.arange(len(pos))
        t = targets(arena, own, enemies[rows, index], enemies[rows, 1 - index])
        if match["outcome"] != "timeout":
            continue
        timeouts += 1
        a, b = sorted(names[x] for x in t[-1])
        tally[f"{a} + {b}"] += 1
        steps_attacking.append(float((t != NONE).any(axis=1).mean()))
    print(f"{run}: {timeouts} timeouts; what blue's two robots attack at the end:")
    for key, count in tally.most_common():
        print(f"  {key:18s} {count:4d}  ({count / max(timeouts, 1):.0%})")
    if steps_attacking:
        print(f"  share of steps with a blue robot attacking: {np.mean(steps_attacking):.0%}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
