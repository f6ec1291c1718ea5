#!/usr/bin/env bash
# Remake results/tournament/: every built-in policy (and every shipped checkpoint) against every
# other on icra2019, 100 colour-swapped spawn pairs per pairing (under a minute on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
rm -rf results/tournament
arena tournament astar astar:safe=0 scripted:focus scripted:chase dqn:model1.pt dqn:model2.pt \
  dqn:model3.pt dqn:model1-terminal.pt dqn:model1-terminal-r2.pt sb3:ppo-stop.zip random stop \
  --pairs 100 --seed 0 --workers 2 --out results/tournament --quiet
arena report results/tournament
cat results/tournament/standings.csv
