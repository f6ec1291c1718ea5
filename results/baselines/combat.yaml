# arena check baseline: matchups and their reference runs.
# Re-record every reference with: arena check THIS_FILE --update
level: 0.01
min_effect: 0.03
matchups:
- name: combat astar vs focus
  blue: astar
  red: scripted:focus
  map: icra2019
  rounds: 2
  matches: 100
  seed: 0
  rules: combat
  reference:
    blue_success_rate: 0.675
    red_success_rate: 0.26
    outcomes: combat.combat-astar-vs-focus.csv
    outcomes_sha256: d4e6873c12cb1d1de6c018cee0ab43236a341992e7d85c0bb9cd46e26bcb14b8
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T07:56:47+00:00'
- name: combat focus vs chase, shots that miss
  blue: scripted:focus
  red: scripted:chase
  map: gen:0..4
  rounds: 1
  matches: 40
  seed: 0
  rules: combat:hit=0.6
  reference:
    blue_success_rate: 0.495
    red_success_rate: 0.445
    outcomes: combat.combat-focus-vs-chase-shots-that-miss.csv
    outcomes_sha256: ae8aae3d7626c262a41644d4521b00af67606491e22668dfc138cbc8afcee210
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T07:56:47+00:00'
- name: combat astar vs stop
  blue: astar
  red: stop
  map: icra2019
  rounds: 1
  matches: 100
  seed: 0
  rules: combat
  reference:
    blue_success_rate: 0.99
    red_success_rate: 0.0
    outcomes: combat.combat-astar-vs-stop.csv
    outcomes_sha256: f6ddc19bfed4f3a56d93fccdb80435744c392b7c858b1ead5f1f47a2a26f1e73
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T07:56:47+00:00'
