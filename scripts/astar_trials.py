"""Trials of `astar`'s tactics that were measured and not kept, replayed: each trial adds a key
to the ranking of `arena_cli.engine.tactics.keys`, and the counts come from loss_shapes.py.

    python scripts/astar_trials.py search:depth=1 --trial traps --maps 1020..1029

The trials (`--trial a,b` runs several together; `shipped` is astar as it is):

- `forced`: after a 2 vs 1 whatever they do, a move that wins in two: whatever the reply, the
  match is ours at once or we have a move then that wins whatever they do next.
- `traps`: after safety, a move that more replies turn into a position where the enemy has no
  safe move (`minimax.trapped`, seen from its side).
- `no-draw`: after safety, a move that fewer replies turn into a 2 vs 1 both ways.
- `spacing`: after safety, a move that keeps our robots closer together (`minimax.apart`,
  against the worst reply), and the tactics run wherever a 2 vs 1 is 8 race steps away or
  less, not only one step away.

The opponent is any policy spec, or `literal`: the one-ply minimax team as the issue that asked
for a robust astar wrote it (each of its 25 joint moves judged by the worst of the 25 replies,
a win 1, a loss -1, anything else 0; ties to the move that brings both robots nearest the
enemy they are nearer to), a sparer one-ply team than `search:depth=1`, which judges what is
left by the race.

After loss_shapes.py's counts it prints how many positions near contact the tactics judged,
and in how many a trial's key had something to offer (a win in two; a safe move that can trap
the enemy). They exist to back the figures in docs/maps.md (the astar trials): measure them on
the training suite (gen:1000..1999) only.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter

import numpy as np
from arena_cli.policies import astar as astar_module

from arena_cli.base.actions import split_joint
from arena_cli.engine import registry, tactics
from arena_cli.engine.lockstep import two_vs_one
from arena_cli.engine.minimax import apart, contact_in, near, trapped
from arena_cli.engine.policy import BasePolicy, Observation
from arena_cli.world.arena import Arena

PAIRS = split_joint(np.arange(25))  # (25, 2): a team's joint moves
# positions the tactics judged, and those where a trial's key had something to offer (a win
# in two; a safe move after which some reply leaves the enemy no safe move)
FOUND: Counter[str] = Counter()


def wins_in_two(arena: Arena, success: np.ndarray, kids: np.ndarray) -> np.ndarray:
    """(M, 25) True where every reply either gives us the 2 vs 1 now or leaves a position with
    a move of ours that gives it whatever they do next."""
    ours, theirs = two_vs_one(arena.attack, kids.reshape(-1, 4))
    ended = (ours | theirs).reshape(kids.shape[:3])
    # a certain 2 vs 1 next step needs both our robots one step from attacking one enemy
    a = arena.attack_in_one[kids[..., :2, None], kids[..., None, 2:]]  # (M, 25, 25, 2, 2)
    can = (a[..., 0, :] & a[..., 1, :]).any(axis=-1)
    out = np.zeros(kids.shape[:2], dtype=bool)
    rows, moves = np.nonzero((success | (~ended & can)).all(axis=2))
    if len(rows):
        later = kids[rows, moves]  # (C, 25, 4)
        need = ~success[rows, moves]
        certain = np.ones(need.shape, dtype=bool)
        if need.any():
            s = later[need]
            nxt, _, _ = tactics.outcomes(arena, s[:, :2], s[:, 2:])
            certain[need] = nxt.all(axis=2).any(axis=1)
        out[rows, moves] = certain.all(axis=1)
    return out


def trial_keys(trials: set[str], arena: Arena, own: np.ndarray, enemies: np.ndarray):
    """The keys the trials add, each (name, after, (M, 25) values)."""
    success, loss, kids = tactics.outcomes(arena, own, enemies)
    safe = ~loss.any(axis=2)
    ours, theirs = two_vs_one(arena.attack, kids.reshape(-1, 4))
    ended = (ours | theirs).reshape(kids.shape[:3])
    added = []
    FOUND["positions near contact"] += len(own)
    if "forced" in trials:
        forced = wins_in_two(arena, success, kids)
        FOUND["with a win in two"] += int(forced.any(axis=1).sum())
        added.append(("unforced", "uncertain", ~forced))
    if "no-draw" in trials:
        added.append(("draws", "risk", (ours & theirs).reshape(kids.shape[:3]).sum(axis=2)))
    if "traps" in trials:
        trap = np.zeros(kids.shape[:3], dtype=bool)
        where = np.nonzero(safe[:, :, None] & ~ended)
        if len(where[0]):
            s = kids[where]
            trap[where] = trapped(arena, np.concatenate([s[:, 2:], s[:, :2]], axis=1))
        FOUND["with a safe move that can trap the enemy"] += int(trap.any(axis=(1, 2)).sum())
        added.append(("traps", "risk", -trap.sum(axis=2)))
    if "spacing" in trials:
        added.append(("apart", "risk", apart(arena, kids).max(axis=2)))
    return added


def patch(trials: set[str]) -> None:
    """astar's tactics with the trials' keys."""

    def keys(arena, own, enemies, *args):
        ranked = tactics.keys(arena, own, enemies, *args)
        for name, after, values in trial_keys(trials, arena, own, enemies):
            items = list(ranked.items())
            at = [k for k, _ in items].index(after) + 1
            ranked = dict(items[:at] + [(name, values)] + items[at:])
        return ranked

    astar_module.keys = keys
    if "spacing" in trials:

        def wider(arena, own, enemies):
            states = np.concatenate([own, enemies], axis=1)
            return near(arena, own, enemies) | (contact_in(arena, states) <= 8)

        astar_module.near = wider


class Literal(BasePolicy):
    """The issue's one-ply minimax team (`literal`)."""

    def act(self, obs: Observation) -> np.ndarray:
        arena = self.arena
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if not len(rows):
            return actions
        own, enemies = obs.own_cells[rows], obs.enemy_cells[rows]
        success, loss, _ = tactics.outcomes(arena, own, enemies)
        worst = (success.astype(int) - loss.astype(int)).min(axis=2)  # (M, 25)
        m = np.arange(len(rows))
        steps = arena.path[own[:, :, None], enemies[:, None, :]].sum(axis=1)  # (M, 2)
        target = enemies[m, steps.argmin(axis=1)]
        after = arena.move[own[:, None, :], PAIRS[None, :, :]]  # (M, 25, 2)
        nearer = arena.path[after, target[:, None, None]].sum(axis=2)
        actions[rows] = PAIRS[np.lexsort((nearer, -worst), axis=-1)[:, 0]]
        return actions


def make_policy(spec: str, *args, **kwargs):
    return Literal(None) if spec == "literal" else registry.make_policy(spec, *args, **kwargs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("opponent")
    parser.add_argument("--trial", default="shipped", help="forced, traps, no-draw, spacing")
    parser.add_argument("--maps", default="1020..1029", help="generated map seeds, A..B")
    parser.add_argument("--pairs", type=int, default=10, help="spawn seeds a map and colour")
    args = parser.parse_args()
    trials = set(args.trial.split(",")) - {"shipped"}
    unknown = trials - {"forced", "traps", "no-draw", "spacing"}
    if unknown:
        parser.error(f"unknown trial {sorted(unknown)[0]!r}")
    patch(trials)
    print(f"astar with trial {args.trial}:")
    sys.argv = ["loss_shapes.py", "astar", args.opponent, "--maps", args.maps]
    sys.argv += ["--pairs", str(args.pairs)]
    # scripts/ is on the path when this one runs
    import loss_shapes

    loss_shapes.make_policy = make_policy
    loss_shapes.main()
    for what, n in FOUND.items():
        print(f"  {n:6d}  {what}")


if __name__ == "__main__":
    main()
