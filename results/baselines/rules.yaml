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
    blue_success_rate: 1.0
    red_success_rate: 0.024
    outcomes: rules.astar-vs-stop.csv
    outcomes_sha256: 195d598e5abb1e3c3dba4c3dfb8a319a705a83149e8904f8592762f348b9f1bd
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:46:42+00:00'
- name: astar vs focus
  blue: astar
  red: scripted:focus
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.78
    red_success_rate: 0.376
    outcomes: rules.astar-vs-focus.csv
    outcomes_sha256: f0f0d64d61511e96ea5b5677e9f3a7a2a802ec7500a791f867a7d35c433766a8
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:46:42+00:00'
- name: plain astar vs astar
  blue: astar:safe=0
  red: astar
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.36
    red_success_rate: 0.82
    outcomes: rules.plain-astar-vs-astar.csv
    outcomes_sha256: f0b7ae091c700ce78d65e7d86d703c84362eb66f3bf08c3e47f88e76cac6218b
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:46:42+00:00'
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
    outcomes: rules.focus-vs-random.csv
    outcomes_sha256: 808d6d8333ccc136453cfb53a3b4fe29a4249af9fec8443243da6cada5d6fb52
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:46:42+00:00'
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
    outcomes: rules.chase-vs-focus.csv
    outcomes_sha256: 300dab0c6429980ca9c3fed98cc881643474b6de7795216696f88cfe45dad5dd
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:46:42+00:00'
