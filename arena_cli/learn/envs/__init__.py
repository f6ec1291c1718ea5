"""Standard environments: PettingZoo, Gymnasium (single and batched) and Stable-Baselines3;
importing this package registers `arena/Team-v0` with Gymnasium (usage: the note at the end).
These modules need the `rl` extra (gymnasium, pettingzoo, stable-baselines3); the rest of arena
imports them only inside the functions that use them (`arena bench`).
"""

from __future__ import annotations

from typing import Any

import gymnasium

ENV_ID = "arena/Team-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="arena_cli.learn.envs.team:TeamEnv",
        vector_entry_point="arena_cli.learn.envs.vector:TeamVectorEnv",
    )

__all__ = ["ENV_ID", "ArenaParallelEnv", "env", "parallel_env"]


def __getattr__(name: str) -> Any:
    # the PettingZoo side only when asked for: Gymnasium users need not install pettingzoo
    if name in ("ArenaParallelEnv", "env", "parallel_env"):
        from arena_cli.learn.envs import parallel

        return getattr(parallel, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# Usage
#
#     import gymnasium
#     import arena_cli.learn.envs                                  # registers arena/Team-v0
#     env = gymnasium.make("arena/Team-v0", opponent="astar")
#     envs = gymnasium.make_vec("arena/Team-v0", num_envs=256,
#                               vectorization_mode="vector_entry_point")
#     from arena_cli.learn.envs import parallel_env                # PettingZoo, four agents
#     from arena_cli.learn.envs import env                         # the same as PettingZoo's AEC
#     from arena_cli.learn.envs.sb3 import SB3VecEnv               # Stable-Baselines3's VecEnv
