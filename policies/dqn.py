"""`dqn:PATH`: plays a trained checkpoint (Models 1-3) greedily, one forward pass per step.

PATH is a checkpoint file, or the name of a shipped one (`dqn:model1.pt`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from arena_cli.errors import CheckpointError, SpecError
from arena_cli.policy import BasePolicy, Observation


def shipped_checkpoints() -> dict[str, Path]:
    root = resources.files("arena_cli.policies") / "checkpoints"
    if not root.is_dir():
        return {}
    return {e.name: Path(str(e)) for e in root.iterdir() if e.name.endswith(".pt")}


def resolve_checkpoint(arg: str) -> Path:
    path = Path(arg)
    if path.is_file():
        return path
    shipped = shipped_checkpoints()
    if arg in shipped:
        return shipped[arg]
    if f"{arg}.pt" in shipped:
        return shipped[f"{arg}.pt"]
    names = ", ".join(sorted(shipped)) or "none"
    raise CheckpointError(f"checkpoint {arg} not found (shipped checkpoints: {names})")


class DQNPolicy(BasePolicy):
    """a trained Deep Q Network (dqn:FILE.pt or a shipped dqn:model1.pt), played greedily"""

    help = "trained Deep Q Network, greedy: dqn:FILE.pt or shipped dqn:model1.pt"

    def __init__(self, arg: str | None = None, *, network: Any = None, meta: dict | None = None):
        super().__init__(arg)
        import torch

        from arena_cli.dqn import checkpoint

        self.torch = torch
        if network is not None:  # a network in training, evaluated without a file
            self.meta, self.network, self.path, self.sha256 = meta or {}, network, None, None
            return
        if not arg:
            raise SpecError("policy dqn needs a checkpoint: dqn:FILE.pt or dqn:model1.pt")
        # One thread: the nets are small, and a fixed thread count keeps every worker's floats,
        # and so its greedy actions, identical to the single-process run's.
        torch.set_num_threads(1)
        self.path = resolve_checkpoint(arg)
        self.meta, self.network, _ = checkpoint.load(self.path)
        self.sha256 = checkpoint.sha256_of(self.path)

    def describe(self) -> dict[str, Any]:
        keys = ("model", "reward", "map_name", "map_sha256", "steps_trained", "seed")
        return {"checkpoint": str(self.path), "sha256": self.sha256,
                **{k: self.meta.get(k) for k in keys}}  # fmt: skip

    def act(self, obs: Observation) -> np.ndarray:
        from arena_cli.dqn.features import observe

        model = self.meta["model"]
        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if len(rows) == 0:
            return actions
        x = observe(self.arena, obs.own_cells[rows], obs.enemy_cells[rows], model)
        with self.torch.inference_mode():
            q = self.network(self.torch.from_numpy(x.reshape(-1, x.shape[-1])))
        best = q.argmax(dim=1).numpy()
        if model == "model2":
            actions[rows, 0], actions[rows, 1] = best // 5, best % 5
        else:
            actions[rows] = best.reshape(len(rows), 2)
        return actions
