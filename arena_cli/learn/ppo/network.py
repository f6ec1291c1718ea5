"""PPO's actor-critic: two tanh MLPs on the flat team view, the actor's output two heads of 5
logits (robot 1's moves, robot 2's), the critic's one value; orthogonal initialisation, as
in CleanRL's PPO."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

ROBOTS, MOVES = 2, 5


def parameter_shapes(obs_dim: int, hidden: tuple[int, ...]) -> dict[str, tuple[int, ...]]:
    """The state dict's shapes ActorCritic(...) would have, computed without building it."""
    shapes: dict[str, tuple[int, ...]] = {}
    for net, out in (("actor", ROBOTS * MOVES), ("critic", 1)):
        width = obs_dim
        for i, size in enumerate((*hidden, out)):
            shapes[f"{net}.{2 * i}.weight"], shapes[f"{net}.{2 * i}.bias"] = (size, width), (size,)
            width = size
    return shapes


def _mlp(obs_dim: int, hidden: tuple[int, ...], out: int, last_gain: float) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = obs_dim
    for size in hidden:
        layers += [_init(nn.Linear(width, size), np.sqrt(2)), nn.Tanh()]
        width = size
    layers.append(_init(nn.Linear(width, out), last_gain))
    return nn.Sequential(*layers)


def _init(layer: nn.Linear, gain: float) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


class ActorCritic(nn.Module):
    def __init__(self, obs_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.actor = _mlp(obs_dim, hidden, ROBOTS * MOVES, 0.01)
        self.critic = _mlp(obs_dim, hidden, 1, 1.0)

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """(B, 2, 5): each robot's move logits."""
        return self.actor(obs).view(-1, ROBOTS, MOVES)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs).squeeze(-1)

    def evaluate(
        self, obs: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(log-probability of the (B, 2) actions, entropy, value), each (B,)."""
        logp = torch.log_softmax(self.logits(obs), dim=-1)
        chosen = logp.gather(2, actions[..., None]).squeeze(-1).sum(dim=1)
        entropy = -(logp.exp() * logp).sum(dim=-1).sum(dim=1)
        return chosen, entropy, self.value(obs)


def sample(logits: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, 2) actions drawn from (B, 2, 5) logits with `generator`, and their (B,) summed
    log-probabilities: one uniform draw a robot (inverse CDF), so a seed draws the same."""
    logp = torch.log_softmax(logits, dim=-1)
    cdf = logp.exp().cumsum(dim=-1)
    # in (0, 1]: a move of probability 0 is never drawn
    u = 1.0 - torch.rand(cdf.shape[:-1], generator=generator, dtype=cdf.dtype)[..., None]
    actions = (cdf < u * cdf[..., -1:]).sum(dim=-1).clamp_(max=MOVES - 1)
    return actions, logp.gather(2, actions[..., None]).squeeze(-1).sum(dim=1)


def drawn(network: ActorCritic, obs: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """(B, 2) int64: each robot's move for (B, obs_dim) observations, drawn by inverse CDF
    with (B, 2) uniforms in [0, 1)."""
    with torch.inference_mode():
        p = torch.softmax(network.logits(torch.from_numpy(obs)), dim=-1).numpy()
    cdf = p.astype(np.float64).cumsum(axis=-1)
    u = 1.0 - uniforms[..., None]  # in (0, 1]: a move of probability 0 is never drawn
    chosen = (cdf < u * cdf[..., -1:]).sum(axis=-1)
    return np.minimum(chosen, MOVES - 1).astype(np.int64)
