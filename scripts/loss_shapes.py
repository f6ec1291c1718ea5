"""How policy A loses to policy B over a range of generated maps: the shape of each loss.

    python scripts/loss_shapes.py astar search:depth=1 --maps 1000..1019 --pairs 10

It first counts A's wins, losses, draws and timeouts (each spawn seed 0 to pairs - 1 played
with A as blue and as red). For every match A lost (B made its 2 vs 1), each of A's last three
positions is classed by whether A had a *safe* joint move there (one that no reply of B's turns
into B's 2 vs 1), and how long each robot of B had stood still before the last step. A loss
with no safe move one step before but one two steps before is a trap a one-step lookahead
cannot see; a loss with a safe move one step before, after B stood still a long time, is an
ambush of a belief that a still team stays. It also gives how far apart (path steps) each
team's robots stood one step before the end, the loser's, the winner's and a draw's (the
median), and whether A's robots were more than `minimax.TOGETHER` apart in each loss: a robot
its ally cannot cover is where most 2 vs 1s against a careful team come from. Use it on the
training suite (gen:1000..1999) only: the figures it gives are for tuning, not for publishing
(docs/maps.md#the-suites).
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from arena_cli.base.codes import Outcome
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.minimax import TOGETHER, apart
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.engine.tactics import outcomes


def has_safe_move(arena, cells: np.ndarray) -> bool:
    """Whether our side (cells' first two) has a joint move no reply turns into a loss."""
    _, loss, _ = outcomes(arena, cells[None, :2], cells[None, 2:])
    return bool((~loss[0].any(axis=1)).any())


def still_for(view, end: int, robot: int) -> int:
    """Steps robot `robot` (of 4, A's first) had not moved before step `end`."""
    t = end
    while t > 0 and view(t - 1)[robot] == view(end)[robot]:
        t -= 1
    return end - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--maps", default="1000..1019", help="generated map seeds, A..B")
    parser.add_argument("--pairs", type=int, default=10, help="spawn seeds a map and colour")
    args = parser.parse_args()
    first, last = (int(x) for x in args.maps.split(".."))
    shapes: Counter[str] = Counter()
    spread: Counter[str] = Counter()
    gaps: dict[str, list[int]] = {"loser": [], "winner": [], "draw": []}
    tally: Counter[str] = Counter()  # A's results
    for g in range(first, last + 1):
        arena = read_map(f"gen:{g}").arena()
        for a_blue in (True, False):
            blue, red = (args.a, args.b) if a_blue else (args.b, args.a)
            seeds = list(range(args.pairs))
            r = play_batch(arena, make_policy(blue), make_policy(red), seeds, trace=True)
            for row, code in enumerate(r.outcome.tolist()):
                end = int(r.steps[row])

                def view(t: int, row: int = row, r=r, a_blue: bool = a_blue) -> np.ndarray:
                    c = r.trace[t, row]  # A's robots first
                    return c if a_blue else np.concatenate([c[2:], c[:2]])

                before = view(max(end - 1, 0))
                ours, theirs = (int(arena.path[before[i], before[i + 1]]) for i in (0, 2))
                outcome = Outcome(code)
                if outcome in (Outcome.BLUE, Outcome.RED):
                    won = (outcome is Outcome.BLUE) == a_blue
                    tally["wins" if won else "losses"] += 1
                else:
                    tally[outcome.label + "s"] += 1
                if outcome is Outcome.DRAW:
                    gaps["draw"] += [ours, theirs]
                if outcome not in (Outcome.BLUE, Outcome.RED):
                    continue
                a_lost = outcome is (Outcome.RED if a_blue else Outcome.BLUE)
                gaps["loser"].append(ours if a_lost else theirs)
                gaps["winner"].append(theirs if a_lost else ours)
                if not a_lost:
                    continue
                safe = [has_safe_move(arena, view(end - k)) for k in (1, 2, 3) if end - k >= 0]
                lone = apart(arena, before) > 0
                spread["robots apart" if lone else "robots together"] += 1
                if safe[:2] == [False, True]:
                    shapes["trap: no safe move 1 step before, one 2 steps before"] += 1
                elif safe and safe[0]:
                    still = min(still_for(view, end - 1, robot) for robot in (2, 3))
                    kind = "after B stood still 8+ steps" if still >= 8 else "B was moving"
                    shapes[f"safe move 1 step before, {kind}"] += 1
                else:
                    shapes["no safe move 2 steps before"] += 1
    total = sum(shapes.values())
    played = sum(tally.values())
    points = tally["wins"] + (tally["draws"] + tally["timeouts"]) / 2
    print(
        f"{args.a} against {args.b}, {played} matches: {tally['wins']} wins, "
        f"{tally['losses']} losses, {tally['draws']} draws, {tally['timeouts']} timeouts, "
        f"{points / max(played, 1):.2%} of the points"
    )
    print(f"{args.a} lost {total} matches to {args.b} on gen:{args.maps} x {args.pairs} pairs")
    for shape, n in shapes.most_common():
        print(f"  {n:4d}  {shape}")
    print(f"A's losses, one step before the end, more than {TOGETHER} steps apart or not:")
    for shape, n in spread.most_common():
        print(f"  {n:4d}  {shape}")
    print("path steps between a team's robots one step before the end (median, teams):")
    for side, values in gaps.items():
        if values:
            print(f"  {side:6s}  {float(np.median(values)):5.1f}  ({len(values)})")


if __name__ == "__main__":
    main()
