#!/usr/bin/env bash
# Remake the shipped PPO learner, policies/checkpoints/ppo-league.pt: 22M steps of
# `arena train --algo ppo` on the training suite's gen:1000..1199 (evaluated on the held-out
# gen:1980..1999), against a pool of `stop`, `scripted:focus`, `astar` and its own past
# snapshots (docs/ppo.md). About 19 minutes on 2 cores. The training's folder,
# results/train/ppo-league/, keeps its log (model.csv), snapshots and TensorBoard files; the
# log and its curves are copied to results/paper/training/. Nothing here reads the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
out=results/train/ppo-league
rm -rf "$out"
mkdir -p "$out"
arena train --algo ppo --opponents stop:4,scripted:focus:2,astar:1,self:1 --groups 16 \
  --steps 22000000 --snapshot-every 500000 --log-every 500000 --eval-every 2000000 --seed 0 \
  --quiet --out "$out/model.pt"
cp "$out/model.pt" policies/checkpoints/ppo-league.pt
cp "$out/model.csv" results/paper/training/ppo-league.csv
arena plot-training results/paper/training/ppo-league.csv \
  --out results/paper/training/ppo-league.png --overwrite
