# arena check baseline: matchups and their reference runs.
# Re-record every reference with: arena check THIS_FILE --update
level: 0.01
min_effect: 0.03
matchups:
- name: astar vs model1
  blue: astar
  red: dqn:model1.pt
  map: icra2019
  rounds: 5
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.954
    red_success_rate: 0.158
    outcomes: ci.astar-vs-model1.csv
    outcomes_sha256: d22727ced509c5a7c391061b0cec39f7dc4a709aa529283613147cb532131cbe
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T04:36:35+00:00'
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
    outcomes_sha256: 13fe76e9192411ab8a7afa96fb2691de5fab77d02782e41d50a70f8f77743088
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T04:36:35+00:00'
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
    outcomes_sha256: 7e1f415cefd92c0d33cc188d5899c8f4739b57cf2961138ae6af4ae949b02b08
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T04:36:35+00:00'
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
    outcomes_sha256: c0459a696275f8decaa4a2e5195ac04c6e2a7842b0873aa04dd5927403892b37
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T04:36:35+00:00'
- name: ppo-league vs stop
  blue: ppo:ppo-league.pt
  red: stop
  map: gen:0..1
  rounds: 1
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.83
    red_success_rate: 0.0
    outcomes: ci.ppo-league-vs-stop.csv
    outcomes_sha256: a169808c1599092ec1fea6d2fbaeba3033d7f89ff24c4ccf9311cabb09c39de1
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T04:36:35+00:00'
- name: focus vs ppo-league
  blue: scripted:focus
  red: ppo:ppo-league.pt
  map: gen:0..1
  rounds: 1
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.195
    red_success_rate: 0.925
    outcomes: ci.focus-vs-ppo-league.csv
    outcomes_sha256: 0ac9fc2c7411f107af6fc65a3cc1072d87fd4079ae0775b57058b3da7282d57e
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T04:36:35+00:00'
