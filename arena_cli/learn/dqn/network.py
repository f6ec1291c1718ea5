"""The Q-network: fully connected ReLU layers, with an optional dueling head."""

from __future__ import annotations

import torch
from torch import nn


def parameter_shapes(
    obs_dim: int, n_actions: int, hidden: tuple[int, ...], dueling: bool
) -> dict[str, tuple[int, ...]]:
    """The state dict's shapes QNetwork(...) would have, computed without building it (a
    checkpoint's claimed sizes are checked against its stored weights before any memory)."""
    shapes: dict[str, tuple[int, ...]] = {}
    width = obs_dim
    for i, size in enumerate(hidden):
        shapes[f"body.{2 * i}.weight"], shapes[f"body.{2 * i}.bias"] = (size, width), (size,)
        width = size
    heads = {"value": 1, "advantage": n_actions} if dueling else {"head": n_actions}
    for name, out in heads.items():
        shapes[f"{name}.weight"], shapes[f"{name}.bias"] = (out, width), (out,)
    return shapes


class QNetwork(nn.Module):
    def __init__(
        self, obs_dim: int, n_actions: int, hidden: tuple[int, ...], dueling: bool
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = obs_dim
        for size in hidden:
            layers += [nn.Linear(width, size), nn.ReLU()]
            width = size
        self.body = nn.Sequential(*layers)
        self.dueling = dueling
        if dueling:
            self.value = nn.Linear(width, 1)
            self.advantage = nn.Linear(width, n_actions)
        else:
            self.head = nn.Linear(width, n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        z = self.body(obs)
        if not self.dueling:
            return self.head(z)
        a = self.advantage(z)
        return self.value(z) + a - a.mean(dim=-1, keepdim=True)
