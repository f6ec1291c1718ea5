"""A Q-network played greedily: one forward pass a step, for the `dqn` policy and evaluation.

Model 2 chooses one of 25 joint actions, `a1 * 5 + a2`; `decode` turns network outputs into
the two robots' actions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from arena_cli.base.actions import split_joint
from arena_cli.base.codes import Observability
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.policy import BasePolicy, Observation
from arena_cli.engine.registry import make_policy
from arena_cli.learn.dqn import Model
from arena_cli.learn.dqn.checkpoint import view_of
from arena_cli.learn.dqn.features import agents
from arena_cli.learn.views import observed_views
from arena_cli.world.arena import Arena

EVAL_BASE_SEED = 1_000_003  # fixed evaluation spawns, apart from any run's seeds


def decode(choice: np.ndarray, model: Model | str) -> np.ndarray:
    """(M, 2) robot actions from (M, agents) action indices (Model 2: one joint index)."""
    if Model(model) is Model.MODEL2:
        return split_joint(choice[:, 0])
    return choice


def greedy_choice(network: torch.nn.Module, features: np.ndarray) -> np.ndarray:
    """(M, agents) argmax actions of the network for (M, agents, obs_dim) features."""
    with torch.inference_mode():
        q = network(torch.from_numpy(features.reshape(-1, features.shape[-1])))
    return q.argmax(dim=1).numpy().reshape(features.shape[0], features.shape[1])


class GreedyNetwork(BasePolicy):
    """A network in hand, played greedily on what the team observes."""

    def __init__(self, network: torch.nn.Module, meta: dict[str, Any]) -> None:
        super().__init__(None)
        self.network, self.meta = network, meta
        self.model = Model(meta["model"])
        self.view = view_of(meta)

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        pass  # it keeps nothing between steps

    def act(self, obs: Observation) -> np.ndarray:
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if len(rows):
            x = agents(observed_views(self.view, obs, rows), self.model, self.view)
            actions[rows] = decode(greedy_choice(self.network, x), self.model)
        return actions


def evaluate(
    arena: Arena,
    network: torch.nn.Module,
    meta: dict[str, Any],
    opponent: str,
    matches: int,
    max_steps: int | None = None,
    observability: Observability | str = Observability.FULL,
    timeout: float | None = None,
    rules: Rules = STAG_HUNT,
) -> float:
    """Blue's 2 vs 1 rate of the greedy network against `opponent` on fixed seeds.

    A crashing opponent raises engine.PolicyCrash.
    """
    seeds = [match_seed(EVAL_BASE_SEED, 0, i) for i in range(matches)]
    was_training = network.training
    network.eval()
    try:
        result = play_batch(
            arena,
            GreedyNetwork(network, meta),
            make_policy(opponent, timeout),
            seeds,
            max_steps=max_steps,
            observability=observability,
            timeout=timeout,
            rules=rules,
        )
    finally:
        network.train(was_training)
    return float(result.blue_success.mean())
