"""PPO's training configuration: its fields are the only source of its defaults, help and
limits (`arena train --algo ppo` has one option per field; fields DQN shares keep one
option, each algorithm its own default)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

from arena_cli.base.codes import Observability
from arena_cli.base.errors import UsageError
from arena_cli.base.limits import (
    MAX_ENVS,
    MAX_TRAIN_BYTES,
    MAX_TRAIN_STEPS,
    gib,
)
from arena_cli.base.rules import parse_rules
from arena_cli.jobs.settings import RulesField, canonical_lidar, check_lidar
from arena_cli.learn.dqn import Reward
from arena_cli.learn.dqn.config import (
    check_hidden,
    check_limits,
    coerce,
    combat_reward,
    param,
)
from arena_cli.learn.ppo.memory import Inputs
from arena_cli.learn.views import View, ViewKind, move_features


class Actor(StrEnum):
    """How the actor turns a view into move logits: `moves` (the default where the view has
    per-move numbers: tactical) scores each move with one function of its own numbers and
    the whole view; `mlp` maps the whole view to the 10 logits (any view)."""

    AUTO = "auto"
    MLP = "mlp"
    MOVES = "moves"


class SelfPlay(StrEnum):
    """Which frozen past learner a `self` entry of the pool plays: any, equally likely
    (fictitious self-play), or the ones that beat the learner more often, more often
    (prioritized, as AlphaStar's league: weight (1 - the learner's score)^2)."""

    UNIFORM = "uniform"
    PFSP = "pfsp"


# the training suite's first 200 maps to learn on, and 20 more of it, never learnt on, for
# the periodic evaluation: the test suite (gen:0..49) is for published figures only
TRAIN_MAPS = "gen:1000..1199"
EVAL_MAPS = "gen:1980..1999"


@dataclass(frozen=True)
class PPOConfig(RulesField):
    map: str = param(TRAIN_MAPS, "Maps to learn on: a map, gen:A..B, a folder or a glob.")
    opponents: str = param(
        "stop:4,scripted:focus:2,astar:1,self:1",
        "The opponent pool: SPEC:WEIGHT entries, comma-separated; `self` plays frozen past "
        "learners (see --self-play).",
    )
    self_play: SelfPlay = param(
        SelfPlay.PFSP,
        "Which past learner `self` plays: uniform (fictitious self-play) or pfsp (those that "
        "beat the learner, more often).",
    )
    snapshot_every: int = param(
        500_000, "Environment steps between frozen copies of the learner.", 1, MAX_TRAIN_STEPS
    )
    observation: str = param(
        "tactical", "What the learner sees: positions, tactical or grid[:K] (docs/rules.md)."
    )
    actor: Actor = param(
        Actor.AUTO,
        "auto (moves for tactical, mlp otherwise), moves (each move scored by one function "
        "of its own numbers and the whole view) or mlp (the view mapped to the 10 logits).",
    )
    frames: int = param(
        1,
        "Views the learner sees each step: the ones before this step's (zeros before the "
        "match began), then this step's; 2 lets it tell a team that stands from one that comes.",
        1,
        8,
    )
    still: bool = param(
        True,
        "The learner also reads how long each enemy has stood where it is (steps seen on "
        "one cell, counted up to 32), so it can tell a team that stands from one that comes.",
    )
    clock: bool = param(
        False,
        "The learner also reads the steps its match has left (counted down from 64), and a "
        "timeout ends its episode instead of being bootstrapped.",
    )
    unmoved: bool = param(
        False,
        "The learner also reads, for each enemy, whether it has been seen only ever on the "
        "cell it was first seen on (a team that has not moved since the match began).",
    )
    observability: Observability = param(
        Observability.FULL, "What the learner knows of the enemies (full, fused, lidar, camera)."
    )
    rules: str = param(
        "stag-hunt",
        "The rules trained under: stag-hunt (a match ends at the first 2 vs 1) or combat "
        "(combat:health=N,damage=N,hit=P); under combat a tactical or grid view carries health.",
    )
    lidar: str = param("", "Lidar settings over the map's, NAME=VALUE pairs.")
    reward: Reward = param(
        Reward.WIN, "win (+1 on the team's 2 vs 1, -1 on the enemy's), r1, r2 or sparse."
    )
    shaping: float = param(
        1.0,
        "Weight of the race shaping: phi(after) - phi(before) added to each step's reward, "
        "phi = -(steps to the team's 2 vs 1, capped at 64) / 64; 0: none.",
        0,
        100,
    )
    steps: int = param(2_000_000, "Environment steps to train for.", 1, MAX_TRAIN_STEPS)
    seed: int = param(0, "Seed of maps, opponents, spawns, sampling and weights.", 0, 2**63 - 1)
    envs: int = param(256, "Episodes played in lockstep.", 1, MAX_ENVS)
    groups: int = param(
        16, "Groups of episodes, each on one map against one opponent at a time.", 1, 4096
    )
    rollout: int = param(16, "Steps of every episode row per update.", 1, 100_000)
    switch_every: int = param(
        2,
        "A group draws its next map, opponent and side after this many matches' length "
        "of steps (the map's max_steps).",
        1,
        1_000_000,
    )
    max_steps: int = param(0, "Steps before an episode is cut [default 0: the map's].", 0, 100_000)
    gamma: float = param(0.99, "Discount factor.", 0, 1)
    gae_lambda: float = param(0.95, "GAE's lambda.", 0, 1)
    lr: float = param(3e-4, "Adam learning rate (falls linearly to 0).", 0, 10)
    epochs: int = param(4, "Passes over each rollout.", 1, 1000)
    minibatches: int = param(2, "Minibatches a pass.", 1, 1_000_000)
    clip: float = param(0.2, "PPO's ratio clip.", 0, 10)
    ent_coef: float = param(0.01, "Entropy bonus.", 0, 100)
    vf_coef: float = param(0.5, "Value loss weight.", 0, 100)
    max_grad_norm: float = param(0.5, "Gradient norm clip.", 0, 1e9)
    hidden: str = param("64,64", "Hidden layer sizes of the actor and of the critic (tanh).")
    threads: int = param(2, "torch threads.", 1, 256)
    log_every: int = param(50_000, "Environment steps between log rows.", 1, MAX_TRAIN_STEPS)
    eval_every: int = param(
        500_000, "Environment steps between evaluations on held-out maps.", 1, MAX_TRAIN_STEPS
    )
    eval_maps: str = param(EVAL_MAPS, "Held-out maps of the evaluations (never learnt on).")
    eval_matches: int = param(
        40, "Matches against each named opponent per evaluation (colour-swapped pairs).", 2, 10**6
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "lidar", canonical_lidar(self.lidar))
        try:
            object.__setattr__(self, "observation", str(View.parse(self.observation)))
            object.__setattr__(self, "rules", parse_rules(self.rules).text)
        except ValueError as exc:
            raise UsageError(f"--{exc}".replace("----", "--")) from None
        for name, kind in (
            ("observability", Observability),
            ("self_play", SelfPlay),
            ("actor", Actor),
            ("reward", Reward),
        ):
            coerce(self, name, kind)

    def view(self) -> View:
        """The learner's view: the observation, with health under combat rules."""
        return View.parse(self.observation).for_rules(self.rule_set)

    def actor_kind(self) -> Actor:
        """`mlp` or `moves`: what `auto` means for this view."""
        if self.actor is Actor.AUTO:
            return Actor.MOVES if move_features(self.view()) is not None else Actor.MLP
        return self.actor

    def inputs(self) -> Inputs:
        """What the network reads: `frames` team views, the standing counts, the clock, the
        unmoved flags."""
        return Inputs(self.view(), self.frames, self.still, self.clock, self.unmoved)

    def obs_dim(self) -> int:
        return self.inputs().width

    def memory_bytes(self) -> int:
        """The rollout's float32 views, kept twice (the buffer and its minibatch copies),
        and its actions, probabilities, values and rewards."""
        return self.batch() * (2 * 4 * self.obs_dim() + 64)

    def hidden_sizes(self) -> tuple[int, ...]:
        return tuple(int(h) for h in self.hidden.split(",") if h.strip())

    def batch(self) -> int:
        return self.envs * self.rollout

    def check(self) -> None:
        """Every field within its limits (one line naming the option otherwise)."""
        check_limits(self)
        check_lidar(self.lidar, self.observability)
        if self.reward is Reward.R2_PRINTED:
            raise UsageError("--reward r2-printed is the paper's printed typo, for DQN only")
        if self.rule_set.combat and self.reward is not Reward.WIN:
            raise UsageError(combat_reward(self.reward))
        if self.view().kind is ViewKind.GRID and self.view().size > 31:
            raise UsageError("--observation grid:K for PPO needs K of at most 31")
        if not self.lr > 0:
            raise UsageError("--lr must be positive")
        if self.groups > self.envs:
            default = type(self).__dataclass_fields__["groups"].default
            raise UsageError(
                f"--groups {self.groups} is more than --envs {self.envs} (--groups is {default} "
                "unless given): give --groups of at most --envs, or more --envs"
            )
        if self.batch() < 2 * self.minibatches:
            raise UsageError(
                f"--minibatches {self.minibatches} leaves fewer than 2 of the rollout's "
                f"{self.batch():,} samples (--envs x --rollout) in a minibatch"
            )
        need = self.memory_bytes()
        if need > MAX_TRAIN_BYTES:
            raise UsageError(
                f"this training's rollout needs about {gib(need)}, over the "
                f"{gib(MAX_TRAIN_BYTES)} limit: lower --envs, --rollout or --frames"
            )
        check_hidden(self)
        if self.actor is Actor.MOVES and move_features(self.view()) is None:
            raise UsageError(
                f"--actor moves needs a view with per-move numbers (--observation tactical), "
                f"not {self.observation}; use --actor mlp"
            )


def ppo_fields() -> dict[str, Any]:
    return {f.name: f for f in fields(PPOConfig)}
