"""The probes behind figures in docs/ppo.md and results/paper/training/ppo-experiments/ that
no training log holds, on training-suite maps only (the test suite is for published figures).

    python scripts/ppo_probes.py greedy         # a fixed rule on the tactical view vs stop
    python scripts/ppo_probes.py temperature [FILE]   # a learner with its logits halved vs stop
    python scripts/ppo_probes.py timeouts RUN   # the shape of the timeouts in a --trace run
    python scripts/ppo_probes.py heldout FILE   # a learner vs stop, focus, astar, unseen maps

`greedy`: each robot takes the move that brings it closest to a free cell of the enemy the
team reaches sooner (ties: the one closer to that enemy), never a move that the view says
both enemies attack; with the view's
free distances, and with its plain path distances instead (the view before them), on the
held-out gen:1980..1999, 10 spawns a map, both colours. `temperature`: a learner (FILE, or
the shipped one) as it is and with its logits halved on gen:1000..1019, 10 spawns a map,
both colours. `heldout`: a learner's points against stop, scripted:focus and astar on the
training suite's gen:1900..1979, which no training learns on (5 colour-swapped pairs a map,
800 matches a pairing): the figures the shipped learner was chosen by.
`timeouts`: for each timed-out match of RUN (`arena run ... --trace`), the team's race to a
2 vs 1 at the start, the middle and the end, and the share of the last 50 steps it moved.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.minimax import free_fields, races
from arena_cli.engine.policy import BasePolicy, Observation
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.learn.ppo.actor import Actor, learner_points
from arena_cli.learn.views import MOVES, View, observed_views

TACTICAL = View.parse("tactical")


class Greedy(BasePolicy):
    """The rule above; `free`: by the free distances, else by the path distances."""

    def __init__(self, free: bool) -> None:
        super().__init__(None)
        self.free = free

    def act(self, obs: Observation) -> np.ndarray:
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        x = observed_views(TACTICAL, obs, rows)
        per_move = x[:, :, : MOVES * 4].reshape(-1, 2, MOVES, 4)
        steps = x[:, :, 26:].reshape(-1, 2, MOVES, 2) if self.free else per_move[..., :2]
        stag = steps[:, :, 0, :].max(axis=1).argmin(axis=1)  # the enemy the team reaches sooner
        toward = steps[np.arange(len(rows)), :, :, stag]  # (rows, 2 robots, 5 moves)
        path = per_move[np.arange(len(rows)), :, :, stag]  # ties: the nearer to the stag
        both = (per_move[..., 2] > 0) & (per_move[..., 3] > 0)
        actions[rows] = (toward + 1e-3 * path + 10.0 * both).argmin(axis=2)
        return actions


class Tempered:
    """A network whose logits are divided by `temperature`, as `Actor` reads them."""

    def __init__(self, network, temperature: float) -> None:
        self.network, self.temperature = network, temperature
        self.training = False

    def logits(self, obs):
        return self.network.logits(obs) / self.temperature

    def eval(self):
        return self

    def train(self, mode: bool = True):
        return self


def points(make, maps: range, spawns: int = 10) -> float:
    """The mean points of `make()`'s policy against `stop` on `maps`, both colours."""
    scores = []
    for m in maps:
        arena = read_map(f"gen:{m}").arena()
        seeds = [match_seed(7, m, k) for k in range(spawns)]
        for blue in (True, False):
            me, them = make(), make_policy("stop")
            result = play_batch(arena, *((me, them) if blue else (them, me)), seeds)
            scores += learner_points(result.outcome, blue).tolist()
    return float(np.mean(scores))


def timeouts(run: Path) -> None:
    arenas = {}
    for line in (run / "trace.jsonl").read_text().splitlines():
        match = json.loads(line)
        if match["outcome"] != "timeout":
            continue
        name = match["map"].replace("gen-", "gen:")
        arena = arenas.setdefault(name, read_map(name).arena())
        positions = np.array(match["positions"])
        cells = np.array([arena.ids(p) for p in positions])
        ours = races(arena, cells)[0]
        field = free_fields(arena, cells[-1:])[0]
        free = [int(max(field[e, cells[-1, 0]], field[e, cells[-1, 1]])) for e in range(2)]
        moved = (np.abs(np.diff(positions[:, :2], axis=0)).sum(axis=(1, 2)) > 0)[-50:].mean()
        print(
            f"{name} match {match['match']}: race {ours[0]} / {ours[len(ours) // 2]} / "
            f"{ours[-1]}, steps to a free 2 vs 1 {free}, moved {moved:.2f}"
        )


def heldout(checkpoint: Path) -> None:
    """The gauntlet tournament behind the choice, through the real CLI; points by opponent."""
    import csv
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "t"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "arena_cli",
                "tournament",
                f"ppo:{checkpoint}",
                "stop",
                "scripted:focus",
                "astar",
                "--format",
                "gauntlet",
                "--map",
                "gen:1900..1979",
                "--pairs",
                "5",
                "--bootstrap",
                "100",
                "--workers",
                "2",
                "--out",
                str(out),
                "--quiet",
            ],  # fmt: skip
            check=True,
        )
        totals: dict[str, list[float]] = {}
        with open(out / "pairings.csv") as handle:
            for row in csv.DictReader(handle):
                points, matches = totals.setdefault(row["b"], [0.0, 0.0])
                totals[row["b"]] = [points + float(row["a_score"]), matches + int(row["matches"])]
    for opponent, (points, matches) in totals.items():
        print(f"{opponent}: {points / matches:.1%} of the points in {matches:.0f} matches")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("probe", choices=("greedy", "temperature", "timeouts", "heldout"))
    parser.add_argument(
        "run",
        nargs="?",
        type=Path,
        help="timeouts: a run folder with --trace; temperature and heldout: a PPO checkpoint",
    )
    args = parser.parse_args()
    if args.probe == "greedy":
        held_out = range(1980, 2000)
        print(f"free distances: {points(lambda: Greedy(True), held_out):.4f}")
        print(f"path distances: {points(lambda: Greedy(False), held_out):.4f}")
    elif args.probe == "temperature":
        import torch
        from arena_cli.policies.dqn import resolve_checkpoint

        from arena_cli.learn.ppo.checkpoint import inputs_of, load_cached

        torch.set_num_threads(1)
        where = args.run or resolve_checkpoint("ppo-league.pt", door="ppo")
        meta, network, _ = load_cached(where)
        training = range(1000, 1020)
        for t in (1.0, 0.5):
            player = Tempered(network, t)
            score = points(lambda p=player: Actor(p, inputs_of(meta)), training)
            print(f"temperature {t:g}: {score:.4f}")
    elif args.probe == "heldout":
        if args.run is None:
            parser.error("heldout needs a PPO checkpoint")
        heldout(args.run)
    else:
        if args.run is None:
            parser.error("timeouts needs a run folder")
        timeouts(args.run)


if __name__ == "__main__":
    main()
