"""The training configuration: its field docs are the only source of defaults and help.

`arena train` builds one option per field from this dataclass, so a new hyperparameter is a
new field here and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any


def param(default: Any, help: str) -> Any:  # noqa: A002 - the CLI's word
    return field(default=default, metadata={"help": help})


@dataclass(frozen=True)
class TrainConfig:
    model: str = param(
        "model1",
        "model1 (shared net, 5 actions, dense), model2 (team net, 25 "
        "joint actions, dense) or model3 (model1 with the sparse reward)",
    )
    reward: str = param("", "r1, r2, r2-printed or sparse [default: r2; sparse for model3]")
    map: str = param("icra2019", "Map name or file to train on.")
    opponent: str = param("stop", "Policy spec of the enemies (stop: static, as in the paper).")
    steps: int = param(1_200_000, "Environment steps to train for (in total, with --resume).")
    seed: int = param(0, "Seed of spawns, exploration, replay and the network's weights.")
    envs: int = param(128, "Episodes played in lockstep.")
    max_steps: int = param(0, "Steps before an episode is cut [default 0: the map's].")
    gamma: float = param(0.9, "Discount factor.")
    lr: float = param(1e-3, "Adam learning rate.")
    batch_size: int = param(256, "Transitions per gradient update.")
    train_every: int = param(1, "Lockstep steps between gradient updates.")
    learning_starts: int = param(20_000, "Environment steps before the first update.")
    buffer_size: int = param(300_000, "Replay capacity in transitions.")
    target_update: int = param(4_000, "Environment steps between target-network copies.")
    alpha: float = param(0.6, "Prioritized replay exponent alpha.")
    beta_start: float = param(0.4, "Importance-sampling exponent at the start (annealed to 1).")
    eps_start: float = param(1.0, "Exploration rate at the start.")
    eps_end: float = param(0.05, "Exploration rate at the end of the schedule.")
    eps_fraction: float = param(0.25, "Fraction of the steps over which epsilon falls linearly.")
    hidden: str = param("128,128,128", "Hidden layer sizes (fully connected, ReLU).")
    double: bool = param(True, "Double DQN targets.")
    dueling: bool = param(False, "Dueling value/advantage head.")
    grad_clip: float = param(10.0, "Gradient norm clip.")
    threads: int = param(1, "torch threads (1 is fastest for these small nets on 2 cores).")
    log_every: int = param(100_000, "Environment steps between CSV log rows and evaluations.")
    eval_matches: int = param(200, "Matches of the greedy evaluation on fixed seeds.")

    def hidden_sizes(self) -> tuple[int, ...]:
        return tuple(int(h) for h in self.hidden.split(",") if h.strip())

    def resolved_reward(self) -> str:
        from arena_cli.dqn import DEFAULT_REWARD

        return self.reward or DEFAULT_REWARD[self.model]

    def check(self) -> None:
        from arena_cli.dqn import MODELS, REWARDS
        from arena_cli.errors import UsageError

        if self.model not in MODELS:
            raise UsageError(f"--model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if self.reward and self.reward not in REWARDS:
            raise UsageError(f"--reward must be one of {', '.join(REWARDS)}, got {self.reward!r}")
        try:
            sizes = self.hidden_sizes()
        except ValueError:
            sizes = ()
        if not sizes or min(sizes) < 1:
            raise UsageError(f"--hidden must be sizes such as 64,64,64, got {self.hidden!r}")
        positive = ("steps", "envs", "batch_size", "train_every", "buffer_size",
                    "target_update", "threads", "log_every", "eval_matches")  # fmt: skip
        for name in positive:
            if getattr(self, name) < 1:
                raise UsageError(f"--{name.replace('_', '-')} must be at least 1")
        for name in ("lr", "grad_clip"):
            if not getattr(self, name) > 0:
                raise UsageError(f"--{name.replace('_', '-')} must be positive")
        for name in ("gamma", "alpha", "beta_start", "eps_start", "eps_end", "eps_fraction"):
            if not 0 <= getattr(self, name) <= 1:
                raise UsageError(f"--{name.replace('_', '-')} must be between 0 and 1")
        if self.seed < 0 or self.max_steps < 0 or self.learning_starts < 0:
            raise UsageError("--seed, --max-steps and --learning-starts must be >= 0")


# The paper's settings. Its library counted 2,000,000 steps, not episodes; it trained one
# episode at a time, where arena plays `envs` episodes in lockstep.
PAPER = dict(gamma=0.99, target_update=1000, alpha=0.6, eps_start=0.8, eps_end=0.3,
             eps_fraction=1.0, lr=0.01, buffer_size=1_000_000, hidden="64,64,64",
             steps=2_000_000, batch_size=32, envs=16, learning_starts=1000)  # fmt: skip
# Tuned on this 2-core machine for the best greedy 2 vs 1 rate per minute: the defaults.
# Tried, each `arena train --model model1 --seed 0 ...` (the final eval_2v1_rate on the 200 fixed
# evaluation seeds): --gamma 0.95 --eps-fraction 0.4 --steps 2000000: 13.5%;
# --gamma 0.99 --lr 0.0005 --eps-fraction 0.4 --steps 2000000: 7%; the defaults (gamma 0.9): 16.5%;
# --gamma 0.6: 9.5%; --gamma 0.3: 9%; --gamma 0.95 --dueling --hidden 64,64,64: 8%.
FAST: dict[str, Any] = {}
PRESETS = {"paper": PAPER, "fast": FAST}


def config_fields() -> list:
    return list(fields(TrainConfig))


def with_preset(preset: str, overrides: dict[str, Any]) -> TrainConfig:
    """Defaults, then the preset, then the options given on the command line."""
    return replace(TrainConfig(), **{**PRESETS[preset], **overrides})
