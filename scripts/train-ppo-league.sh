#!/usr/bin/env bash
# Remake the shipped PPO learner, policies/checkpoints/ppo-league.pt, in two stages on the
# training suite's gen:1000..1199 (evaluated on the held-out gen:1980..1999): 6M steps of
# `arena train --algo ppo` against `stop` alone, then 16M steps begun from those weights
# (`--init`) against a pool of `stop`, `scripted:focus`, `astar` and the learner's own past
# snapshots (docs/ppo.md). About 15 minutes on 2 cores. The training's folder,
# results/train/ppo-league/, keeps both stages' logs, snapshots and TensorBoard files; the
# logs and the second stage's curves are copied to results/paper/training/. Nothing here
# reads the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
out=results/train/ppo-league
rm -rf "$out"
mkdir -p "$out"
arena train --algo ppo --opponents stop --groups 16 --steps 6000000 --snapshot-every 500000 \
  --log-every 500000 --eval-every 2000000 --seed 0 --quiet --out "$out/stop.pt"
arena train --algo ppo --init "$out/stop.pt" --opponents stop:4,scripted:focus:2,astar:1,self:1 \
  --groups 16 --steps 16000000 --snapshot-every 500000 --log-every 500000 --eval-every 2000000 \
  --seed 0 --quiet --out "$out/model.pt"
cp "$out/model.pt" policies/checkpoints/ppo-league.pt
cp "$out/stop.csv" results/paper/training/ppo-league-stop.csv
cp "$out/model.csv" results/paper/training/ppo-league.csv
arena plot-training results/paper/training/ppo-league.csv \
  --out results/paper/training/ppo-league.png --overwrite
