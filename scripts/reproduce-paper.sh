#!/usr/bin/env bash
# Remake results/paper/: the paper's head-to-head table, the static-enemy rates, perception's
# cost, the path figure with its exposure figures, and the training curves. Every figure in
# docs/paper.md comes from this script (several minutes on 2 cores). Each run is an ordinary
# `arena run`, kept in results/paper/runs/NAME.
set -euo pipefail
cd "$(dirname "$0")/.."
out=results/paper
mkdir -p "$out"
rm -rf "$out/runs"
play() {  # play NAME BLUE RED [more arena run options]: 5 rounds of 100 matches on icra2019
  local name=$1 blue=$2 red=$3
  shift 3
  arena run --blue "$blue" --red "$red" --rounds 5 --matches 100 --out "$out/runs/$name" \
    --quiet --workers 2 "$@"
}
# The paper's Table II: variant A* (blue) against Model 1 (red), head to head, seeds 0, 1, 2.
for seed in 0 1 2; do
  play "astar-vs-model1-seed$seed" astar dqn:model1.pt --seed "$seed"
  play "astar-vs-model1-terminal-seed$seed" astar dqn:model1-terminal.pt --seed "$seed"
  play "plain-astar-vs-model1-seed$seed" astar:safe=0 dqn:model1.pt --seed "$seed"
  play "astar-look0-vs-model1-seed$seed" astar:look=0 dqn:model1.pt --seed "$seed"  # no tactics
done
# The tactics' targets, 3 seeds x 5 x 100 on icra2019 and on the maze (a map no policy was
# tuned on): against Model 1, scripted:focus, plain A* and static enemies.
for map in icra2019 maze; do
  for seed in 0 1 2; do
    [ "$map" = icra2019 ] || play "targets-$map-astar-vs-model1-seed$seed" astar dqn:model1.pt \
      --seed "$seed" --map "$map"
    play "targets-$map-astar-vs-focus-seed$seed" astar scripted:focus --seed "$seed" --map "$map"
    play "targets-$map-astar-vs-plain-astar-seed$seed" astar astar:safe=0 --seed "$seed" \
      --map "$map"
    play "targets-$map-astar-vs-stop-seed$seed" astar stop --seed "$seed" --map "$map"
  done
done
# Against static enemies (the paper's training and its figure).
play astar-vs-stop astar stop
play plain-astar-vs-stop astar:safe=0 stop
play model1-vs-stop dqn:model1.pt stop
play model2-vs-stop dqn:model2.pt stop
play model3-vs-stop dqn:model3.pt stop
play model1-terminal-vs-stop dqn:model1-terminal.pt stop
play model1-terminal-r2-vs-stop dqn:model1-terminal-r2.pt stop
play random-vs-stop random stop
# Against opponents that move.
play astar-vs-random astar random
play astar-vs-chase astar scripted:chase
play astar-vs-focus astar scripted:focus
play astar-vs-plain-astar astar astar:safe=0
# What perception costs: the same matches under every observability.
for obs in full fused lidar camera; do
  play "perception-$obs-astar-vs-model1" astar dqn:model1.pt --observability "$obs"
  play "perception-$obs-astar-vs-focus" astar scripted:focus --observability "$obs"
done
python - "$out" <<'PY'
import csv, sys
from pathlib import Path
out = Path(sys.argv[1])
rows = []
for run in sorted((out / "runs").iterdir()):
    table = list(csv.DictReader(open(run / "summary.csv")))
    pooled = [r for r in table if r["round"] == "all"][0]
    per_round = [float(r["blue_success_rate"]) for r in table if r["round"] != "all"]
    rows.append([run.name, pooled["matches"], pooled["blue_success_rate"], pooled["blue_ci_low"],
                 pooled["blue_ci_high"], f"{min(per_round):.2f}", f"{max(per_round):.2f}",
                 pooled["red_success_rate"], pooled["red_ci_low"], pooled["red_ci_high"],
                 pooled["draws"], pooled["timeouts"]])
with open(out / "summary.csv", "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["run", "matches", "blue_success_rate", "blue_ci_low", "blue_ci_high",
                "blue_round_min", "blue_round_max", "red_success_rate", "red_ci_low",
                "red_ci_high", "draws", "timeouts"])
    w.writerows(rows)
PY
# The paper's path figure: green r1, yellow r2 (both DQNs with the terminal payoff), red A*.
arena plot-paths --blue dqn:model1-terminal.pt@green --blue dqn:model1-terminal-r2.pt@gold \
  --blue astar@red --red stop --seed 30 --out "$out/paths.png" --overwrite
python scripts/exposure.py --blue dqn:model1.pt --blue dqn:model1-terminal.pt \
  --blue dqn:model1-terminal-r2.pt --blue astar:safe=0 --blue astar --red stop \
  --out "$out/exposure.csv"
arena plot-training "$out"/training/model1.csv "$out"/training/model2.csv \
  "$out"/training/model3.csv "$out"/training/model1-terminal.csv \
  "$out"/training/model1-terminal-r2.csv --out "$out/training-curves.png" --overwrite
arena sense --eval --matches 1000 --out "$out/sensing-icra2019.json" --overwrite
arena sense --eval --matches 1000 --map pillars --out "$out/sensing-pillars.json" --overwrite
arena sense --seed 3 --paper --out "$out/scan.png" --overwrite
cat "$out/summary.csv"
