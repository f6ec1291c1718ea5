"""PPO for arena: an actor-critic trained on a suite of maps against a pool of opponents
(`arena train --algo ppo`; needs torch)."""
