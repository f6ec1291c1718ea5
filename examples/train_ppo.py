"""Train Stable-Baselines3 PPO on arena's batched team environment, against `stop`.

    pip install -e ".[rl]"
    python examples/train_ppo.py --steps 500000 --out ppo.zip
    arena run --blue sb3:ppo.zip --red stop

The learner plays the blue team: both robots, `MultiDiscrete([5, 5])`, from the team view
`--observation` names (the 16-number `positions` by default); the episode ends on a 2 vs 1
(either team's) or at the map's max_steps. `VecMonitor` records every episode, so SB3's log
shows `rollout/ep_rew_mean` and `ep_len_mean`; at the end the model plays `--eval-episodes`
fresh episodes deterministically and the script prints their mean episode reward and the
success rate (blue's 2 vs 1 at the final step, a draw included, as `arena run` counts it).
"""

import argparse

from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor

from arena_cli.learn.envs.sb3 import SB3VecEnv

SUCCESS = ("blue", "draw")  # the outcomes where blue has 2 vs 1 at the final step

parser = argparse.ArgumentParser()
parser.add_argument("--steps", type=int, default=500_000, help="environment steps in total")
parser.add_argument("--envs", type=int, default=64, help="episodes played in lockstep")
parser.add_argument("--opponent", default="stop", help="the red team's policy spec")
parser.add_argument("--reward", default="win", help="win, r1, r2, r2-printed or sparse")
parser.add_argument("--max-steps", type=int, default=None, help="[default: the map's]")
parser.add_argument(
    "--observation", default="positions", help="positions, tactical or grid[:K] (docs/rules.md)"
)
parser.add_argument("--eval-episodes", type=int, default=100, help="episodes of evaluation")
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--out", default="ppo.zip")
args = parser.parse_args()


def make_env(seed: int) -> VecMonitor:
    """`--envs` matches stepped together on arena's batched engine, each episode logged."""
    env = SB3VecEnv(
        args.envs,
        opponent=args.opponent,
        reward=args.reward,
        max_steps=args.max_steps,
        seed=seed,
        observation=args.observation,
    )
    return VecMonitor(env)


# 1. The environment.
env = make_env(args.seed)

# 2. The learner: a small MLP; plain policy_kwargs, so `sb3:` can load it without unpickling.
n_steps = 128
model = PPO(
    "MlpPolicy",
    env,
    n_steps=n_steps,
    batch_size=min(1024, n_steps * args.envs),  # no larger than one rollout
    n_epochs=4,
    gamma=0.98,
    learning_rate=3e-4,
    ent_coef=0.01,
    policy_kwargs={"net_arch": [128, 128]},
    seed=args.seed,
    verbose=1,
)

# 3. Train, and save a zip that `arena run --blue sb3:...` plays.
model.learn(total_timesteps=args.steps)
model.save(args.out)
print(f"wrote {args.out}; play it with: arena run --blue sb3:{args.out} --red {args.opponent}")

# 4. Evaluate on matches the training did not draw (another seed), deterministically.
outcomes: list[str] = []


def record_outcome(local: dict, _: dict) -> None:
    # evaluate_policy calls this for every step of an env whose episodes it still counts
    if local["done"]:
        outcomes.append(local["info"]["outcome"])


eval_env = make_env(args.seed + 1_000_000)
rewards, _ = evaluate_policy(
    model,
    eval_env,
    n_eval_episodes=args.eval_episodes,
    deterministic=True,
    return_episode_rewards=True,
    callback=record_outcome,
)
mean = sum(rewards) / len(rewards)
success = sum(o in SUCCESS for o in outcomes) / len(outcomes)
print(
    f"evaluation over {len(rewards)} episodes against {args.opponent}: "
    f"mean episode reward {mean:.3f}, success rate {success:.1%}"
)
