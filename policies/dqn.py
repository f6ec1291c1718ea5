"""`dqn:PATH`: plays a trained checkpoint (Models 1-3) greedily, one forward pass per step.

PATH is a checkpoint file, or the name of a shipped one (`dqn:model1.pt`). This module is a
thin adapter: loading lives in `arena_cli.learn.dqn.checkpoint`, play in
`arena_cli.learn.dqn.greedy` (imported on first use, so listing the policies does not import
torch).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from arena_cli.base.errors import ArenaWarning, CheckpointError, SpecError
from arena_cli.engine.policy import Observation


def shipped_checkpoints() -> dict[str, Path]:
    root = resources.files("arena_cli.policies") / "checkpoints"
    if not root.is_dir():
        return {}
    return {e.name: Path(str(e)) for e in root.iterdir() if e.name.endswith(".pt")}


def resolve_checkpoint(arg: str, door: str = "dqn") -> Path:
    """A shipped checkpoint's name (`model1.pt` or `model1`) or a path to a checkpoint file.

    A shipped name always means the shipped file, even when a file of that name lies in the
    working directory (a warning says how to choose the file: `./NAME`).
    """
    # a door finds its own shipped files only: ppo- names are PPO checkpoints
    shipped = {
        k: v for k, v in shipped_checkpoints().items() if k.startswith("ppo-") == (door == "ppo")
    }
    name = arg if arg in shipped else f"{arg}.pt" if f"{arg}.pt" in shipped else None
    if name is not None:
        if Path(arg).exists():
            warnings.warn(
                f"{door}:{arg}: using the shipped checkpoint {name}; write ./{arg} for "
                "the file in this folder",
                ArenaWarning,
                stacklevel=2,
            )
        return shipped[name]
    path = Path(arg)
    if path.is_file():
        return path
    names = ", ".join(sorted(shipped)) or "none"
    raise CheckpointError(f"checkpoint {arg} not found (shipped checkpoints: {names})")


class DQNPolicy:
    """a trained Deep Q Network (dqn:FILE.pt or a shipped dqn:model1.pt), played greedily"""

    help = "trained Deep Q Network, greedy: dqn:FILE.pt or shipped dqn:model1.pt"

    def __init__(self, arg: str | None = None) -> None:
        if not arg:
            raise SpecError("policy dqn needs a checkpoint: dqn:FILE.pt or dqn:model1.pt")
        import torch

        from arena_cli.learn.dqn import checkpoint
        from arena_cli.learn.dqn.greedy import GreedyNetwork

        # One thread: the nets are small, and a fixed thread count keeps every worker's floats,
        # and so its greedy actions, identical to the single-process run's.
        torch.set_num_threads(1)
        self.arg = arg
        self.path = resolve_checkpoint(arg)
        meta, network, self.sha256 = checkpoint.load_cached(self.path)
        self.player = GreedyNetwork(network, meta)
        self.meta = meta

    def reset(self, arena: Any, team: str, rngs: Sequence[np.random.Generator]) -> None:
        self.player.reset(arena, team, rngs)

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        self.player.reset_rows(rows, rngs)

    def act(self, obs: Observation) -> np.ndarray:
        return self.player.act(obs)

    def describe(self) -> dict[str, Any]:
        keys = ("model", "reward", "map_name", "map_sha256", "steps_trained", "seed")
        return {
            "checkpoint": str(self.path.resolve()),
            "sha256": self.sha256,
            **{k: self.meta.get(k) for k in keys},
        }
