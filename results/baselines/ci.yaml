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
    recorded_utc: '2026-12-24T06:58:21+00:00'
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
    recorded_utc: '2026-12-24T06:58:21+00:00'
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
    recorded_utc: '2026-12-24T06:58:21+00:00'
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
    recorded_utc: '2026-12-24T06:58:21+00:00'
- name: ppo-league vs stop
  blue: ppo:ppo-league.pt
  red: stop
  map: gen:0..1
  rounds: 1
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.935
    red_success_rate: 0.0
    outcomes: ci.ppo-league-vs-stop.csv
    outcomes_sha256: 62355ec6777f5995eb0b4426d43dbb0ecad10a2cfb5579573521998189f03b84
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T06:58:21+00:00'
- name: focus vs ppo-league
  blue: scripted:focus
  red: ppo:ppo-league.pt
  map: gen:0..1
  rounds: 1
  matches: 100
  seed: 0
  reference:
    blue_success_rate: 0.245
    red_success_rate: 0.855
    outcomes: ci.focus-vs-ppo-league.csv
    outcomes_sha256: c97f385e18414d00e392fd78289787cbf8fa3de868e6c1ddee5e3f76eebd3be4
    arena_version: 0.1.0
    recorded_utc: '2026-12-24T06:58:21+00:00'
