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
    outcomes_sha256: 7ddfae676304ee2802bf7052174e48ad18a39d4627d5138ab8640469a32dfc97
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T21:31:17+00:00'
- name: astar vs one-ply search
  blue: astar
  red: search:depth=1
  map: gen:1
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 1.0
    red_success_rate: 0.92
    outcomes: ladder.astar-vs-one-ply-search.csv
    outcomes_sha256: fb35d4cdb02265603054a2311eb5f3fe466f26856f7ded3111b0df2099e025f6
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T21:31:17+00:00'
- name: search vs focus
  blue: search
  red: scripted:focus
  map: gen:2
  rounds: 1
  matches: 50
  seed: 0
  reference:
    blue_success_rate: 1.0
    red_success_rate: 0.02
    outcomes: ladder.search-vs-focus.csv
    outcomes_sha256: a166239b83aa7ef7a3426779b8e4d89d317d760915bff77c76668d600b06f910
    arena_version: 0.1.0
    recorded_utc: '2026-12-23T21:31:17+00:00'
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
    recorded_utc: '2026-12-23T21:31:17+00:00'
