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
    red_success_rate: 0.022
    outcomes: rules.astar-vs-stop.csv
    outcomes_sha256: 3f6de9205c10b63cfe5ac11252ea0fae0cfee59257121b3a3c916c2bc17836d0
    arena_version: 0.1.0
    recorded_utc: '2026-12-14T20:58:42+00:00'
- name: astar vs focus
  blue: astar
  red: scripted:focus
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.766
    red_success_rate: 0.41
    outcomes: rules.astar-vs-focus.csv
    outcomes_sha256: 7cf698a0eed2abf8a8581ebdd1b035aeab013e86e2a7e55832549645c2c5fec7
    arena_version: 0.1.0
    recorded_utc: '2026-12-14T20:58:42+00:00'
- name: plain astar vs astar
  blue: astar:safe=0
  red: astar
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.43
    red_success_rate: 0.788
    outcomes: rules.plain-astar-vs-astar.csv
    outcomes_sha256: 324c5502ab015c14a179f8d981186cf2e8961aa891711e122aef22bad8713830
    arena_version: 0.1.0
    recorded_utc: '2026-12-14T20:58:42+00:00'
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
    recorded_utc: '2026-12-14T20:58:42+00:00'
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
    recorded_utc: '2026-12-14T20:58:42+00:00'
