"""PPO's actor-critic: tanh MLPs on the flat team view, as in CleanRL's PPO (orthogonal
initialisation, the actor's last layer scaled by 0.01). The critic's output is one value.
The actor gives each robot 5 move logits, in one of two ways:

- `mlp`: the torso's last layer maps to the 10 logits (any view);
- `moves` (views with per-move numbers: tactical): every move is scored by one shared
  function of its own numbers, the torso's summary of the whole view and which robot it is.
  A move is then judged by what it does, not by its label: a team that learnt to go down and
  right from one corner knows to go up and left from the other.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from arena_cli.learn.ppo.memory import Inputs
from arena_cli.learn.views import move_features

ROBOTS, MOVES = 2, 5
EMBED = 16  # a move's embedding, in the `moves` actor


def build(inputs: Inputs, hidden: tuple[int, ...], scored: bool) -> ActorCritic:
    """The actor-critic reading `inputs`: the `moves` actor if `scored`."""
    return ActorCritic(inputs.width, hidden, move_index(inputs) if scored else None)


def move_index(inputs: Inputs) -> np.ndarray:
    """(2, 5, k) indices of each move's own numbers in the input (in its last view, this
    step's), for a view with per-move numbers."""
    moves = move_features(inputs.view)
    assert moves is not None
    return moves + (inputs.frames - 1) * inputs.view_size


def parameter_shapes(
    obs_dim: int, hidden: tuple[int, ...], move_width: int = 0
) -> dict[str, tuple[int, ...]]:
    """The state dict's shapes ActorCritic(...) would have, computed without building it."""
    shapes: dict[str, tuple[int, ...]] = {}
    actor = hidden if move_width else (*hidden, ROBOTS * MOVES)  # moves: the torso alone
    for net, sizes in (("actor", actor), ("critic", (*hidden, 1))):
        width = obs_dim
        for i, size in enumerate(sizes):
            shapes[f"{net}.{2 * i}.weight"], shapes[f"{net}.{2 * i}.bias"] = (size, width), (size,)
            width = size
    if move_width:
        shapes["move_in.weight"], shapes["move_in.bias"] = (EMBED, move_width), (EMBED,)
        shapes["weights.weight"] = (ROBOTS * EMBED, hidden[-1])
        shapes["weights.bias"] = (ROBOTS * EMBED,)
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
    """`moves`: (2, 5, k) indices into the flat view (its last frame) of each move's own
    numbers, for the `moves` actor; None: the `mlp` actor."""

    def __init__(
        self, obs_dim: int, hidden: tuple[int, ...], moves: np.ndarray | None = None
    ) -> None:
        super().__init__()
        self.critic = _mlp(obs_dim, hidden, 1, 1.0)
        self.scored = moves is not None
        if moves is None:
            self.actor = _mlp(obs_dim, hidden, ROBOTS * MOVES, 0.01)
            return
        # each move's numbers embedded by one function, scored by their dot product with
        # a robot's weights read from the torso's summary of the whole view: a bilinear
        # scorer, 10 small embeddings a sample instead of 10 passes of a wide layer
        self.actor = nn.Sequential(*_mlp(obs_dim, hidden[:-1], hidden[-1], np.sqrt(2)), nn.Tanh())
        self.move_in = _init(nn.Linear(moves.shape[2], EMBED), np.sqrt(2))
        self.weights = _init(nn.Linear(hidden[-1], ROBOTS * EMBED), 0.01)
        self.register_buffer("moves", torch.as_tensor(moves, dtype=torch.long), persistent=False)

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """(B, 2, 5): each robot's move logits."""
        if not self.scored:
            return self.actor(obs).view(-1, ROBOTS, MOVES)
        weights = self.weights(self.actor(obs)).view(-1, ROBOTS, 1, EMBED)
        embedded = torch.tanh(self.move_in(obs[:, self.moves]))  # (B, 2, 5, EMBED)
        return (embedded * weights).sum(dim=-1)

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
