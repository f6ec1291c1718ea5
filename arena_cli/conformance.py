"""Checks a plugin author runs on a policy: `arena check-policy SPEC` or `check_policy(spec)`.

1. it is created from its spec and plays whole matches (no crash, actions of shape (B, 2) and
   values 0-4, which the engine checks every step);
2. the same seeds give the same matches (determinism under a seed);
3. a match played alone equals the same match played inside a batch (one generator per
   match, no state shared across rows), which is what makes results identical for any
   number of workers;
4. its speed, in milliseconds per step for a batch of matches (reported, not judged).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from arena_cli.arena import build_arena
from arena_cli.engine import PolicyCrash, play_batch
from arena_cli.mapfile import load_map
from arena_cli.registry import make_policy
from arena_cli.seeds import match_seed


@dataclass
class PolicyReport:
    spec: str
    problems: list[str] = field(default_factory=list)
    ms_per_step: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems


def check_policy(spec: str, map_name: str = "icra2019", matches: int = 16, seed: int = 0,
                 opponent: str = "random") -> PolicyReport:  # fmt: skip
    """Run the conformance checks on one policy spec (as blue, against `opponent`)."""
    report = PolicyReport(spec)
    arena = build_arena(load_map(map_name))
    seeds = [match_seed(seed, 0, m) for m in range(matches)]

    def play(rows: list[int]):
        return play_batch(arena, make_policy(spec), make_policy(opponent),
                          [seeds[r] for r in rows], trace=True)  # fmt: skip

    everyone = list(range(matches))
    try:
        first = play(everyone)  # also builds the tables a policy asks for once per map
        start = time.perf_counter()
        again = play(everyone)
        elapsed = time.perf_counter() - start
        alone = [play([r]) for r in (0, matches // 2, matches - 1)]
    except PolicyCrash as crash:
        report.problems.append(f"a match stopped: the policy {crash.detail}")
        return report
    report.ms_per_step = 1e3 * elapsed / max(1, int(again.trace.shape[0] - 1))
    if not (np.array_equal(first.trace, again.trace) and
            np.array_equal(first.outcome, again.outcome)):  # fmt: skip
        report.problems.append("not deterministic: the same seeds gave different matches")
    for result, row in zip(alone, (0, matches // 2, matches - 1), strict=True):
        if not np.array_equal(result.positions(arena, 0), first.positions(arena, row)):
            report.problems.append(
                f"match {row} played alone differs from the same match in a batch: draw from "
                "rngs[row] (one generator per match) and keep no state shared across rows"
            )
            break
    return report
