# arena check baseline: matchups and their reference runs.
# Re-record every reference with: arena check THIS_FILE --update
level: 0.01
min_effect: 0.03
matchups:
- name: astar vs stop
  blue: astar
  red: stop
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.98
    red_success_rate: 0.022
    outcomes: ci.astar-vs-stop.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:40+00:00'
- name: astar vs focus
  blue: astar
  red: scripted:focus
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.494
    red_success_rate: 0.554
    outcomes: ci.astar-vs-focus.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:41+00:00'
- name: astar vs model1
  blue: astar
  red: dqn:model1.pt
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.836
    red_success_rate: 0.228
    outcomes: ci.astar-vs-model1.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:43+00:00'
- name: plain astar vs astar
  blue: astar:safe=0
  red: astar
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.512
    red_success_rate: 0.566
    outcomes: ci.plain-astar-vs-astar.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:44+00:00'
- name: model1 vs stop
  blue: dqn:model1.pt
  red: stop
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.142
    red_success_rate: 0.116
    outcomes: ci.model1-vs-stop.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:44+00:00'
- name: model2 vs stop
  blue: dqn:model2.pt
  red: stop
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.124
    red_success_rate: 0.11
    outcomes: ci.model2-vs-stop.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:45+00:00'
- name: model3 vs stop
  blue: dqn:model3.pt
  red: stop
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.068
    red_success_rate: 0.11
    outcomes: ci.model3-vs-stop.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:45+00:00'
- name: focus vs random
  blue: scripted:focus
  red: random
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.866
    red_success_rate: 0.162
    outcomes: ci.focus-vs-random.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:45+00:00'
- name: chase vs focus
  blue: scripted:chase
  red: scripted:focus
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.416
    red_success_rate: 0.586
    outcomes: ci.chase-vs-focus.csv
    arena_version: 0.1.0
    recorded_utc: '2026-12-13T07:47:45+00:00'
