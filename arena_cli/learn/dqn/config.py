"""The training configuration: its fields are the only source of defaults, help and limits.

`arena train` has one option per field (a test keeps the two lists equal), with the field's
default and help, so a new hyperparameter is a new field here and an option there.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from enum import StrEnum
from typing import Any

from arena_cli.base.codes import Observability
from arena_cli.base.errors import UsageError
from arena_cli.base.limits import (
    MAX_ENVS,
    MAX_HIDDEN_LAYERS,
    MAX_LAYER_UNITS,
    MAX_TRAIN_BYTES,
    MAX_TRAIN_STEPS,
    gib,
)
from arena_cli.base.rules import parse_rules
from arena_cli.jobs.settings import DEFAULT_MAP, RulesField, canonical_lidar, check_lidar
from arena_cli.learn.dqn import ACTIONS_PER_MODEL, DEFAULT_REWARD, Model, Payoff, Reward
from arena_cli.learn.dqn.features import obs_dim
from arena_cli.learn.views import View


def param(default: Any, help: str, low: float | None = None, high: float | None = None) -> Any:
    return field(default=default, metadata={"help": help, "min": low, "max": high})


class Preset(StrEnum):
    FAST = "fast"
    PAPER = "paper"


@dataclass(frozen=True)
class TrainConfig(RulesField):
    model: Model = param(
        Model.MODEL1,
        "model1 (shared net, 5 actions, dense), model2 (team net, 25 joint actions, dense) or "
        "model3 (model1 with the sparse reward)",
    )
    reward: Reward | None = param(
        None,
        "r1, r2, r2-printed, sparse or win (+1 on the team's 2 vs 1, -1 on the enemy's; no "
        "payoff) [default: r2; sparse for model3]",
    )
    payoff: Payoff = param(
        Payoff.EVERY_STEP,
        "When the stag hunt payoff is paid: every-step (the paper's: whenever robots attack) "
        "or terminal (once, at the team's 2 vs 1)",
    )
    map: str = param(DEFAULT_MAP, "Map name or file to train on.")
    opponent: str = param("stop", "Policy spec of the enemies (stop: static, as in the paper).")
    observability: Observability = param(
        Observability.FULL, "What the learner knows of the enemies (full, fused, lidar, camera)."
    )
    lidar: str = param(
        "", "Lidar settings over the map's, NAME=VALUE pairs (e.g. beams=400,dropout=0.05)."
    )
    rules: str = param(
        "stag-hunt",
        "The rules trained under: stag-hunt (a match ends at the first 2 vs 1) or combat "
        "(combat:health=N,damage=N,hit=P); under combat a tactical or grid view carries health, "
        "and win pays +1 for a won match, -1 for a lost one.",
    )
    observation: str = param(
        "positions",
        "What each robot's network sees: positions (8 numbers, the paper's), tactical (its "
        "moves' distances and attacks, map-free) or grid[:K] (a K x K window, K odd).",
    )
    steps: int = param(
        1_200_000, "Environment steps to train for (in total, with --resume).", 1, MAX_TRAIN_STEPS
    )
    seed: int = param(
        0,
        "Seed of all the training draws: spawns, exploration or sampling, replay, weights.",
        0,
        2**63 - 1,
    )
    envs: int = param(128, "Episodes played in lockstep.", 1, MAX_ENVS)
    max_steps: int = param(0, "Steps before an episode is cut [default 0: the map's].", 0, 100_000)
    gamma: float = param(0.9, "Discount factor.", 0, 1)
    lr: float = param(1e-3, "Adam learning rate.", 0, 10)
    batch_size: int = param(256, "Transitions per gradient update.", 1, 1_000_000)
    train_every: int = param(1, "Lockstep steps between gradient updates.", 1, 1_000_000)
    learning_starts: int = param(
        20_000, "Environment steps before the first update.", 0, MAX_TRAIN_STEPS
    )
    buffer_size: int = param(300_000, "Replay capacity in transitions.", 1, 10**9)
    target_update: int = param(
        4_000, "Environment steps between target-network copies.", 1, MAX_TRAIN_STEPS
    )
    alpha: float = param(0.6, "Prioritized replay exponent alpha.", 0, 1)
    beta_start: float = param(
        0.4, "Importance-sampling exponent at the start (annealed to 1).", 0, 1
    )
    eps_start: float = param(1.0, "Exploration rate at the start.", 0, 1)
    eps_end: float = param(0.05, "Exploration rate at the end of the schedule.", 0, 1)
    eps_fraction: float = param(
        0.25, "Fraction of the steps over which epsilon falls linearly.", 0, 1
    )
    hidden: str = param(
        "128,128,128",
        "Hidden layer sizes, fully connected (DQN: ReLU; PPO: tanh, the actor's and the critic's).",
    )
    double: bool = param(True, "Double DQN targets.")
    dueling: bool = param(False, "Dueling value/advantage head.")
    grad_clip: float = param(10.0, "Gradient norm clip.", 0, 1e9)
    threads: int = param(1, "torch threads (1 is fastest for these small nets on 2 cores).", 1, 256)
    log_every: int = param(
        100_000,
        "Environment steps between CSV log rows (DQN: and evaluations).",
        1,
        MAX_TRAIN_STEPS,
    )
    eval_matches: int = param(
        200,
        "Matches of each evaluation, on fixed seeds (DQN: greedy; PPO: against each named "
        "opponent, in colour-swapped pairs, an odd one left out).",
        1,
        1_000_000,
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "lidar", canonical_lidar(self.lidar))
        try:
            object.__setattr__(self, "observation", str(View.parse(self.observation)))
            object.__setattr__(self, "rules", parse_rules(self.rules).text)
        except ValueError as exc:
            raise UsageError(f"--{exc}".replace("----", "--")) from None
        for name, kind in (
            ("model", Model),
            ("observability", Observability),
            ("payoff", Payoff),
        ):
            coerce(self, name, kind)
        if self.reward is not None:
            coerce(self, "reward", Reward)

    def hidden_sizes(self) -> tuple[int, ...]:
        return tuple(int(h) for h in self.hidden.split(",") if h.strip())

    def view(self) -> View:
        """Each robot's view: the observation, with health under combat rules."""
        return View.parse(self.observation).for_rules(self.rule_set)

    def obs_dim(self) -> int:
        """The network's input: one robot's view (model 2: the team's)."""
        return obs_dim(self.model, self.view())

    def resolved_reward(self) -> Reward:
        """The reward trained on: as given, else the model's (under combat rules: `win`, the
        only one that reads a match played to its end)."""
        if self.reward is None and self.rule_set.combat:
            return Reward.WIN
        return self.reward or DEFAULT_REWARD[self.model]

    def check(self) -> None:
        """Every field within its limits, and the memory it asks for within MAX_TRAIN_BYTES."""
        check_limits(self)
        check_lidar(self.lidar, self.observability)
        if self.rule_set.combat and self.resolved_reward() is not Reward.WIN:
            raise UsageError(combat_reward(self.resolved_reward()))
        if self.payoff is Payoff.TERMINAL and self.rule_set.combat:
            raise UsageError(
                "--payoff terminal pays at the 2 vs 1 that ends a stag-hunt match; a combat "
                "match goes on after it: train with --reward win"
            )
        for name in ("lr", "grad_clip"):
            if not getattr(self, name) > 0:
                raise UsageError(f"--{name.replace('_', '-')} must be positive")
        check_hidden(self)
        need = self.memory_bytes()
        if need > MAX_TRAIN_BYTES:
            raise UsageError(
                f"this training needs about {gib(need)} (network, optimizer and "
                f"replay buffer), over the {gib(MAX_TRAIN_BYTES)} limit: lower "
                "--hidden or --buffer-size"
            )

    def memory_bytes(self) -> int:
        """float32 weights with their gradients, Adam's two moments and the target network;
        the replay buffer's arrays and its sum-tree; the batch of environments."""
        d = self.obs_dim()
        widths = (d, *self.hidden_sizes(), ACTIONS_PER_MODEL[self.model])
        params = sum(a * b + b for a, b in zip(widths, widths[1:], strict=False))
        network = 4 * params * 5
        replay = self.buffer_size * (2 * d * 4 + 8 + 4 + 4) + 2 * 8 * 2 * self.buffer_size
        return network + replay + self.envs * 512


def combat_reward(reward: Reward) -> str:
    """Why a shaped reward is refused under combat rules."""
    return (
        f"--reward {reward} scores positions for the stag hunt (2 vs 1s, whoever is out): "
        "under --rules combat train with --reward win"
    )


def check_limits(cfg: Any) -> None:
    """Every numeric field of a training configuration within its declared limits (one line
    naming the option otherwise)."""
    for f in fields(cfg):
        low, high = f.metadata["min"], f.metadata["max"]
        value = getattr(cfg, f.name)
        option = "--" + f.name.replace("_", "-")
        if low is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise UsageError(f"{option} must be a number, got {value!r}")
        if not low <= value <= high:
            raise UsageError(f"{option} must be from {low:g} to {high:g}, got {value!r}")


def check_hidden(cfg: Any) -> None:
    """`--hidden` within the limits a checkpoint's metadata is held to, so every trained
    network loads."""
    try:
        sizes = cfg.hidden_sizes()
    except ValueError:
        sizes = ()
    if (
        not sizes
        or min(sizes) < 1
        or max(sizes) > MAX_LAYER_UNITS
        or len(sizes) > MAX_HIDDEN_LAYERS
    ):
        raise UsageError(
            f"--hidden must be 1 to {MAX_HIDDEN_LAYERS} sizes of 1 to {MAX_LAYER_UNITS:,} "
            f"units such as 64,64, got {cfg.hidden!r}"
        )


def coerce(cfg: Any, name: str, kind: type[StrEnum]) -> None:
    """Set a config's field `name` to its `kind` member (a frozen dataclass), or UsageError
    naming the option and its choices."""
    value = getattr(cfg, name)
    if isinstance(value, kind):
        return
    try:
        object.__setattr__(cfg, name, kind(value))
    except ValueError:
        choices = ", ".join(str(c.value) for c in kind)  # type: ignore[attr-defined]
        flag = name.replace("_", "-")
        raise UsageError(f"--{flag} must be one of {choices}, got {value!r}") from None


# The paper's settings. Its library counted 2,000,000 steps, not episodes; it trained one
# episode at a time, where arena plays `envs` episodes in lockstep.
PAPER = dict(
    gamma=0.99,
    target_update=1000,
    alpha=0.6,
    eps_start=0.8,
    eps_end=0.3,
    eps_fraction=1.0,
    lr=0.01,
    buffer_size=1_000_000,
    hidden="64,64,64",
    steps=2_000_000,
    batch_size=32,
    envs=16,
    learning_starts=1000,
)
# Tuned on this 2-core machine for the best greedy 2 vs 1 rate per minute: the defaults.
# Tried, each `arena train --model model1 --seed 0 ...` (the final eval_2v1_rate on the 200 fixed
# evaluation seeds): --gamma 0.95 --eps-fraction 0.4 --steps 2000000: 13.5%;
# --gamma 0.99 --lr 0.0005 --eps-fraction 0.4 --steps 2000000: 7%; the defaults (gamma 0.9): 16.5%;
# --gamma 0.6: 9.5%; --gamma 0.3: 9%; --gamma 0.95 --dueling --hidden 64,64,64: 8%.
FAST: dict[str, Any] = {}
PRESETS = {Preset.PAPER: PAPER, Preset.FAST: FAST}


def with_preset(preset: Preset | str, overrides: dict[str, Any]) -> TrainConfig:
    """Defaults, then the preset, then the options given on the command line."""
    return replace(TrainConfig(), **{**PRESETS[Preset(preset)], **overrides})
