#!/usr/bin/env bash
# Remake results/paper/: the paper's table, its path figure and its training curves.
# Every figure in README.md's "The paper's table, reproduced" comes from this script.
set -euo pipefail
cd "$(dirname "$0")/.."
out=results/paper
mkdir -p "$out"
play() {  # play NAME BLUE RED: 5 rounds of 100 matches on icra2019, seed 0
  rm -rf "$out/runs/$1"
  arena run --blue "$2" --red "$3" --rounds 5 --matches 100 --seed 0 --out "$out/runs/$1" --quiet
}
play astar-vs-stop astar stop
play astar-vs-random astar random
play astar-vs-chase astar scripted:chase
play astar-vs-focus astar scripted:focus
play astar-vs-plain-astar astar astar:safe=0
play astar-vs-model1 astar dqn:model1.pt
play model1-vs-stop dqn:model1.pt stop
play model2-vs-stop dqn:model2.pt stop
play model3-vs-stop dqn:model3.pt stop
play plain-astar-vs-stop astar:safe=0 stop
python - "$out" <<'PY'
import csv, sys
from pathlib import Path
out = Path(sys.argv[1])
rows = []
for run in sorted((out / "runs").iterdir()):
    pooled = [r for r in csv.DictReader(open(run / "summary.csv")) if r["round"] == "all"][0]
    per_round = [float(r["blue_success_rate"]) for r in csv.DictReader(open(run / "summary.csv"))
                 if r["round"] != "all"]
    rows.append([run.name, pooled["matches"], pooled["blue_success_rate"], pooled["blue_ci_low"],
                 pooled["blue_ci_high"], f"{min(per_round):.2f}", f"{max(per_round):.2f}",
                 pooled["red_success_rate"], pooled["draws"], pooled["timeouts"]])
with open(out / "summary.csv", "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["matchup", "matches", "blue_success_rate", "blue_ci_low", "blue_ci_high",
                "blue_round_min", "blue_round_max", "red_success_rate", "draws", "timeouts"])
    w.writerows(rows)
PY
arena plot-paths --blue astar --blue astar:safe=0 --red stop --seed 30 --out "$out/paths.png"
arena plot-training "$out"/training/model1.csv "$out"/training/model2.csv \
  "$out"/training/model3.csv --out "$out/training-curves.png"
cat "$out/summary.csv"
