# arena check baseline: matchups and their reference runs.
# Re-record every reference with: arena check THIS_FILE --update
level: 0.01
min_effect: 0.03
matchups:
- name: search vs astar
  blue: search
  red: astar
  map: gen:0
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 1.0
    red_success_rate: 0.78
    outcomes: ladder.search-vs-astar.csv
    outcomes_sha256: b5df68723104844c0c52f3c401f1d44c5fefcd3c898aab97ecac248ebebeffd0
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T10:16:37+00:00'
- name: astar vs one-ply search
  blue: astar
  red: search:depth=1
  map: gen:1
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 0.96
    red_success_rate: 0.98
    outcomes: ladder.astar-vs-one-ply-search.csv
    outcomes_sha256: 8931d814c5e75733ab144b261d40a8eec2c4c066b78e566018504c8986dcbfc7
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T10:16:37+00:00'
- name: search vs focus
  blue: search
  red: scripted:focus
  map: gen:2
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 1.0
    red_success_rate: 0.0
    outcomes: ladder.search-vs-focus.csv
    outcomes_sha256: 857e98db5237e0e28c14e55f2345c5e09726508fa366bf9f20b39847444a66af
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T10:16:37+00:00'
- name: search vs stop
  blue: search
  red: stop
  map: icra2019
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 0.98
    red_success_rate: 0.04
    outcomes: ladder.search-vs-stop.csv
    outcomes_sha256: 9f9ed01442e881e41c7403c3fce869529fff6d40404bb82ba3cf70216f0cf7ee
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T10:16:37+00:00'
