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
    blue_success_rate: 0.94
    red_success_rate: 0.7
    outcomes: ladder.search-vs-astar.csv
    outcomes_sha256: 0a664d8d0877adfe62da4efc129082d1ff2cb937d538fa478654d190b6f71338
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:47:03+00:00'
- name: astar vs one-ply search
  blue: astar
  red: search:depth=1
  map: gen:1
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 0.96
    red_success_rate: 0.88
    outcomes: ladder.astar-vs-one-ply-search.csv
    outcomes_sha256: 2f10bb0f6d88637b47f1be2d32e429ad56e2d7844d42d8513decf424d82c1675
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:47:03+00:00'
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
    recorded_utc: '2026-12-23T23:47:03+00:00'
- name: search vs stop
  blue: search
  red: stop
  map: icra2019
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 0.98
    red_success_rate: 0.0
    outcomes: ladder.search-vs-stop.csv
    outcomes_sha256: 9206564cc4e4803cbf1a142f67717fe4e6dd2b1652d2ad084715e7dbbd0c5ab9
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T23:47:03+00:00'
