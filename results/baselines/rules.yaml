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
    red_success_rate: 0.03
    outcomes: rules.astar-vs-stop.csv
    outcomes_sha256: 6f895663dd99855839f73ef1f7461c7b137618c14bccbe97c22d2153d658ce94
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T21:10:43+00:00'
- name: astar vs focus
  blue: astar
  red: scripted:focus
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.782
    red_success_rate: 0.39
    outcomes: rules.astar-vs-focus.csv
    outcomes_sha256: 21786df8d1acf37cecb6dc409fb8e46e8e00ef4e5aa6faf4c8f66dcc4095f488
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T21:10:43+00:00'
- name: plain astar vs astar
  blue: astar:safe=0
  red: astar
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.39
    red_success_rate: 0.82
    outcomes: rules.plain-astar-vs-astar.csv
    outcomes_sha256: c6c4cfb377ba730d2531f609b13dc26fd6556939f3a5b294d8d585a2e6327f9a
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T21:10:43+00:00'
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
    recorded_utc: '2026-12-23T21:10:43+00:00'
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
    recorded_utc: '2026-12-23T21:10:43+00:00'
