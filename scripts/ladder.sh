#!/usr/bin/env bash
# Remake results/ladder/, the reference ladder: a round-robin of the built-in policies and
# the shipped learners (the PPO league's, and DQN Model 1 with the terminal payoff), pooled
# over the generated test suite gen:0..49 and the shipped icra2019, with Bradley-Terry
# ratings, intervals, per-map standings and the crosstable.
# Nothing is tuned on these maps (docs/maps.md#the-suites). About 5 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
rm -rf results/ladder
arena tournament random stop scripted:chase scripted:focus astar:safe=0 astar search:depth=1 \
  search ppo:ppo-league.pt dqn:model1-terminal.pt \
  --map gen:0..49 --map icra2019 --pairs 10 --seed 0 --workers 2 --out results/ladder --quiet
cat results/ladder/standings.csv
