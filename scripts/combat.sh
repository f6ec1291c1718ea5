#!/usr/bin/env bash
# Remake results/paper/combat/: does the paper's proxy predict winning? The reference ladder's
# round-robin (scripts/ladder.sh: the same policies, maps, pairs and seed, so the same spawns)
# played again under the combat rules, then set beside the ladder's stag-hunt matches by
# scripts/combat_proxy.py: per pairing, the 2 vs 1 rate under stag-hunt and the win rate under
# combat, their rank correlation, and how often the first 2 vs 1 went on to win. Then the same
# with shots that miss half the time (combat:hit=0.5; its tournament is not committed, only
# what combat_proxy.py makes of it). Nothing is tuned on these maps (docs/maps.md#the-suites).
# About 23 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
ladder() {  # RULES OUT
  rm -rf "$2"
  arena tournament random stop scripted:chase scripted:focus astar:safe=0 astar search:depth=1 \
    search ppo:ppo-league.pt dqn:model1-terminal.pt \
    --map gen:0..49 --map icra2019 --pairs 10 --seed 0 --workers 2 --rules "$1" \
    --out "$2" --quiet
}
ladder combat results/paper/combat/ladder
python scripts/combat_proxy.py results/ladder results/paper/combat/ladder \
  --out results/paper/combat
ladder combat:hit=0.5 results/paper/combat/hit50/ladder
python scripts/combat_proxy.py results/ladder results/paper/combat/hit50/ladder \
  --out results/paper/combat/hit50
# A learner trained under the combat rules (the shipped one learnt under stag-hunt): the
# default pool and 6M steps (about 6.5 minutes; not shipped, its log is
# results/paper/training/ppo-experiments/combat6m.csv), then measured on the test suite
# against the opponents it met and the stag-hunt learner.
mkdir -p /tmp/arena-combat
arena train --algo ppo --rules combat --steps 6000000 --groups 16 --snapshot-every 500000 \
  --log-every 500000 --eval-every 2000000 --seed 0 --out /tmp/arena-combat/combat.pt --quiet \
  --no-tensorboard --overwrite
rm -rf /tmp/arena-combat/eval
arena tournament ppo:/tmp/arena-combat/combat.pt stop scripted:focus scripted:chase astar \
  ppo:ppo-league.pt --format gauntlet --map gen:0..49 --pairs 5 --seed 0 --rules combat \
  --workers 2 --out /tmp/arena-combat/eval --quiet
cp /tmp/arena-combat/eval/{pairings.csv,standings.csv,crosstable.csv} results/paper/combat/learner/
