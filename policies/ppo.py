"""`ppo:PATH`: plays an actor-critic trained by `arena train --algo ppo`, on the view its
checkpoint records: each robot's move drawn from the actor's probabilities with the match's
own generator (arena_cli.learn.ppo.actor), so a match replays the same. PATH is a checkpoint
file, or the name of a shipped one (policies/checkpoints/ppo-*.pt). Loading lives in
`arena_cli.learn.ppo.checkpoint` (imported on first use: listing policies imports no torch).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from arena_cli.policies.dqn import resolve_checkpoint

from arena_cli.base.errors import SpecError
from arena_cli.engine.policy import Observation


class PPOPolicy:
    """a PPO actor-critic from arena train --algo ppo (ppo:FILE.pt), its moves drawn"""

    help = "PPO actor-critic from arena train --algo ppo: ppo:FILE.pt"

    def __init__(self, arg: str | None = None) -> None:
        if not arg:
            raise SpecError("policy ppo needs a checkpoint: ppo:FILE.pt")
        import torch

        from arena_cli.learn.ppo.actor import Actor
        from arena_cli.learn.ppo.checkpoint import inputs_of, load_cached

        torch.set_num_threads(1)  # small nets; one thread keeps every worker's floats equal
        self.arg = arg
        self.path = resolve_checkpoint(arg, door="ppo")
        self.meta, network, self.sha256 = load_cached(self.path)
        self.player = Actor(network, inputs_of(self.meta))

    def reset(self, arena: Any, team: str, rngs: Sequence[np.random.Generator]) -> None:
        self.player.reset(arena, team, rngs)

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        self.player.reset_rows(rows, rngs)

    def act(self, obs: Observation) -> np.ndarray:
        return self.player.act(obs)

    def describe(self) -> dict[str, Any]:
        keys = (
            "observation",
            "frames",
            "still",
            "actor",
            "map",
            "opponents",
            "steps_trained",
            "seed",
        )
        return {
            "checkpoint": str(self.path.resolve()),
            "sha256": self.sha256,
            **{k: self.meta.get(k) for k in keys},
        }
