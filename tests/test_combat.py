"""docs/rules.md section 12, the combat rules: health, shooting, out robots, the end, and the
referee that checks a traced match apart from the engine."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from arena_cli.policies.scripted import RandomPolicy
from hypothesis import given, settings
from hypothesis import strategies as st

from arena_cli.base.codes import Action, FirstTwoVsOne, Outcome
from arena_cli.base.rules import COMBAT, STAG_HUNT, Rules, parse_rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine import combat
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.policy import BasePolicy
from arena_cli.engine.prepare import read_map
from arena_cli.jobs.chunks import match_record
from arena_cli.jobs.results import COMBAT_COLUMNS, HEALTH_COLUMNS, MATCH_COLUMNS
from arena_cli.jobs.runfolder import combat_problem
from arena_cli.jobs.settings import RunSettings
from arena_cli.jobs.tournament import MATCH_COLUMNS as TOURNAMENT_COLUMNS
from arena_cli.output.style import STYLE
from tests.conftest import cells, make_arena
from tests.helpers import combat_tournament, invoke, one_error_line, small_run
from tests.test_layout import ROOT

STOP, UP, DOWN, LEFT, RIGHT = Action
STRIP = make_arena("......", attack_range=1.0)  # one row of six cells


class Scripted(BasePolicy):
    """Plays a fixed list of joint actions (the last one for ever), and keeps what it saw."""

    def __init__(self, moves):
        super().__init__(None)
        self.moves, self.seen = moves, []

    def act(self, obs):
        self.seen.append((obs.own_health, obs.enemy_health, obs.own_out, obs.enemy_out))
        step = min(obs.step, len(self.moves) - 1)
        return np.tile(np.array(self.moves[step]), (obs.batch, 1))


def play(start, blue_moves, red_moves, rules=COMBAT, max_steps=200, arena=STRIP):
    blue, red = Scripted(blue_moves), Scripted(red_moves)
    spawns = cells(arena, *start)[None, :]
    r = play_batch(
        arena, blue, red, [0], spawns=spawns, trace=True, rules=rules, max_steps=max_steps
    )
    return r, blue, red


def test_rules12_rules_parse_to_one_spelling_and_refuse_bad_options_in_one_line():
    assert parse_rules("stag-hunt") is STAG_HUNT
    assert parse_rules("combat") == COMBAT == Rules(parse_rules("combat").kind)
    assert parse_rules(" combat:hit=0.50, health=2000 ").text == "combat:hit=0.5"
    assert parse_rules("combat:damage=100,health=1000").text == "combat:damage=100,health=1000"
    for bad, said in [
        ("chess", "unknown rules"),
        ("stag-hunt:hit=1", "takes no options"),
        ("combat:hit=0", "probability"),
        ("combat:hit=nan", "probability"),
        ("combat:hit=1.5", "probability"),
        ("combat:health=0", "whole number"),
        ("combat:damage=-5", "whole number"),
        ("combat:health=99999999999", "whole number"),
        ("combat:armour=3", "is not health=N"),
        ("combat:hit=0.5,hit=0.6", "given twice"),
    ]:
        with pytest.raises(ValueError, match=said) as exc:
            parse_rules(bad)
        assert "\n" not in str(exc.value)


def test_rules12_each_robot_shoots_the_enemy_it_attacks_with_least_health_then_robot_1():
    attacks = np.zeros((3, 4, 4), dtype=bool)
    attacks[:, 0, 2] = attacks[:, 2, 0] = True  # blue1 and red1 attack each other
    attacks[:, 0, 3] = attacks[:, 3, 0] = True  # blue1 and red2 too
    health = np.array([[100, 100, 100, 100], [100, 100, 100, 50], [100, 100, 0, 100]])
    shots = combat.targets(combat.live_attacks(attacks, health), health)
    assert shots[0].tolist() == [2, -1, 0, 0]  # a tie: red1
    assert shots[1].tolist() == [3, -1, 0, 0]  # red2 has less health
    assert shots[2].tolist() == [3, -1, -1, 0]  # red1 is out: it neither shoots nor is shot
    lost = combat.damage(shots, np.ones((3, 4), dtype=bool), 50)
    assert lost[0].tolist() == [100, 0, 50, 0]  # both red robots shoot blue1


def test_rules12_two_robots_put_one_out_in_20_steps_and_health_decides_at_max_steps():
    # blue1 (0,0), red1 (1,0), blue2 (2,0): both blue robots attack red1; red2 far at (5,0)
    r, blue, _ = play(
        [(0, 0), (2, 0), (1, 0), (5, 0)], [[STOP, STOP]], [[STOP, STOP]], max_steps=30
    )
    assert r.outcome[0] == Outcome.BLUE and r.steps[0] == 30
    assert r.health[0].tolist() == [1000, 2000, 0, 2000]  # red1 shot blue1, the lower number
    assert r.first_2v1[0] == FirstTwoVsOne.BLUE and r.first_2v1_step[0] == 1
    assert r.blue_success[0] and not r.red_success[0]
    healths = r.healths(0)
    assert healths[20, 2] == 0 and healths[19, 2] == 100  # 100 a step: out at step 20
    assert (healths[21:] == healths[20]).all()  # nobody attacks anybody any more
    # every robot's health, known to both teams; blue sees red1 out after step 20
    own, enemy, own_out, enemy_out = blue.seen[21]
    assert own[0].tolist() == [1000, 2000] and enemy[0].tolist() == [0, 2000]
    assert enemy_out[0].tolist() == [True, False] and not own_out.any()


def test_rules12_equal_total_health_at_max_steps_is_a_draw():
    # both teams have a 2 vs 1 at step 1; red1 goes out at 20, then blue2 and red2 trade
    # shots until blue2 is out at 40; blue1 and red2 are left with 1,000 each
    r, *_ = play([(0, 0), (2, 0), (1, 0), (3, 0)], [[STOP, STOP]], [[STOP, STOP]], max_steps=50)
    assert r.first_2v1[0] == FirstTwoVsOne.BOTH and r.first_2v1_step[0] == 1
    assert r.health[0].tolist() == [1000, 0, 0, 1000]
    assert r.outcome[0] == Outcome.DRAW and r.steps[0] == 50
    assert not r.blue_success[0] and not r.red_success[0]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 4).map(lambda h: 500 * h), min_size=4, max_size=4))
def test_rules12_the_verdict_on_health_turns_with_the_teams_and_an_out_team_loses(health):
    code = Outcome(int(combat.verdict(np.array([health]))[0]))
    assert combat.verdict_of(health) is code  # one match's, as a record read back is judged
    turned = Outcome(int(combat.verdict(np.array([health[2:] + health[:2]]))[0]))
    swap = {Outcome.BLUE: Outcome.RED, Outcome.RED: Outcome.BLUE, Outcome.DRAW: Outcome.DRAW}
    assert turned is swap[code]
    blue_out, red_out = sum(health[:2]) == 0, sum(health[2:]) == 0
    if blue_out != red_out:
        assert code is (Outcome.RED if blue_out else Outcome.BLUE)


def test_rules12_a_wreck_stays_blocks_its_cell_and_the_match_ends_when_a_team_is_out():
    # red1 is out at step 20; then blue1 walks into the wreck's cell (and stays), blue2 walks
    # to red2 and the two trade shots until both are out at once: red's team is out, blue
    # keeps blue1, and blue wins before max_steps
    wait = [[STOP, STOP]] * 20
    r, *_ = play(
        [(0, 0), (2, 0), (1, 0), (5, 0)],
        wait + [[RIGHT, RIGHT]] * 2 + [[RIGHT, STOP]],
        # red1 tries to move left (blocked by blue1), then, out, right after blue2
        [[LEFT, STOP]] * 10 + [[STOP, STOP]] * 10 + [[RIGHT, STOP]],
    )
    pos = r.positions(STRIP, 0)
    assert (pos[:, 0] == [0, 0]).all()  # blue1 never gets into the wreck's cell
    assert (pos[:, 2] == [1, 0]).all()  # nor does the wreck move, though asked to
    assert pos[22, 1].tolist() == [4, 0]
    assert r.outcome[0] == Outcome.BLUE and r.steps[0] == 61  # 40 shots from step 22 on
    assert r.health[0].tolist() == [1000, 0, 0, 0]


def test_rules12_stag_hunt_matches_have_no_health_and_policies_see_none():
    r, blue, _ = play([(0, 0), (2, 0), (1, 0), (5, 0)], [[STOP, STOP]], [[STOP, STOP]], STAG_HUNT)
    assert r.outcome[0] == Outcome.BLUE and r.steps[0] == 1
    assert r.health is None and r.first_2v1 is None and r.health_trace is None
    own, enemy, own_out, enemy_out = blue.seen[0]
    assert own is None and enemy is None and not own_out.any() and not enemy_out.any()
    # the files and fingerprints of stag-hunt jobs are what they were before --rules
    assert "rules" not in RunSettings("astar", "stop").to_json()
    assert RunSettings("astar", "stop", rules="combat").to_json()["rules"] == "combat"


ICRA = read_map("icra2019").arena()
GEN = read_map("gen:3").arena()


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["combat", "combat:hit=0.6,damage=200"]))
def test_rules12_the_referee_passes_every_match_the_engine_plays(seed, text):
    rules = parse_rules(text)
    for arena in (ICRA, GEN):
        seeds = [match_seed(seed, 0, m) for m in range(3)]
        r = play_batch(arena, RandomPolicy(), RandomPolicy(), seeds, trace=True, rules=rules)
        for row, s in enumerate(seeds):
            rec = match_record(r, arena, row, 0, row, s)
            positions, healths = np.asarray(rec.positions), np.asarray(rec.healths)
            max_steps = arena.spec.max_steps
            assert combat_problem(arena, positions, healths, rec, rules, max_steps) is None


def test_rules12_the_referee_finds_a_changed_health_a_moving_wreck_and_a_wrong_first_2v1():
    rules = parse_rules("combat:hit=0.5")
    seeds = [match_seed(1, 0, m) for m in range(8)]
    blue, red = read_policy("astar"), read_policy("scripted:focus")
    r = play_batch(ICRA, blue, red, seeds, trace=True, rules=rules)
    row = int(np.flatnonzero(r.first_2v1 != FirstTwoVsOne.NONE)[0])
    rec = match_record(r, ICRA, row, 0, row, seeds[row])
    pos, hp = np.asarray(rec.positions), np.asarray(rec.healths)
    steps = ICRA.spec.max_steps
    assert combat_problem(ICRA, pos, hp, rec, rules, steps) is None
    # another seed draws other hits
    other = type(rec)(**{**rec.to_json(), "seed": rec.seed + 1})
    assert "health after step" in combat_problem(ICRA, pos, hp, other, rules, steps)
    changed = hp.copy()
    changed[-1, 0] += 1
    assert "health after step" in combat_problem(ICRA, pos, changed, rec, rules, steps)
    first = type(rec)(**{**rec.to_json(), "first_2v1_step": rec.first_2v1_step + 1})
    assert "first 2 vs 1" in combat_problem(ICRA, pos, hp, first, rules, steps)
    # a robot out before the end, made to step aside afterwards
    outs = [(int(np.flatnonzero(hp[:, k] == 0)[0]), k) for k in range(4) if hp[-1, k] == 0]
    t, robot = min(outs)
    assert t < len(pos) - 1, "a robot goes out before the match ends"
    x, y = pos[t, robot]
    taken = {tuple(c) for c in pos[t + 1].tolist()}
    aside = next(
        (c, r)
        for c, r in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1))
        if 0 <= c < ICRA.width
        and 0 <= r < ICRA.height
        and not ICRA.spec.walls[r, c]
        and (c, r) not in taken
    )
    moved = pos.copy()
    moved[t + 1 :, robot] = aside
    said = combat_problem(ICRA, moved, hp, rec, rules, steps)
    assert said == f"robot {robot + 1} moves at step {t + 1} while out"


def read_policy(spec):
    from arena_cli.engine.registry import make_policy

    return make_policy(spec)


def test_rules12_hits_depend_on_the_match_seed_alone():
    rules = parse_rules("combat:hit=0.5")
    seeds = [match_seed(2, 0, m) for m in range(6)]
    batch = play_batch(ICRA, read_policy("astar"), read_policy("astar"), seeds, rules=rules)
    alone = play_batch(ICRA, read_policy("astar"), read_policy("astar"), seeds[3:4], rules=rules)
    assert alone.health[0].tolist() == batch.health[3].tolist()
    assert alone.steps[0] == batch.steps[3]
    # hits that may miss change the matches: some shot missed somewhere
    sure = play_batch(ICRA, read_policy("astar"), read_policy("astar"), seeds, rules=COMBAT)
    assert not np.array_equal(sure.health, batch.health)
    # and they leave the spawn, which is the stag-hunt one
    hunt = play_batch(ICRA, read_policy("random"), read_policy("random"), seeds, trace=True)
    fight = play_batch(
        ICRA, read_policy("random"), read_policy("random"), seeds, trace=True, rules=rules
    )
    assert np.array_equal(hunt.trace[0], fight.trace[0])


# -- through the command line ---------------------------------------------------------------


def test_rules12_a_combat_run_writes_health_and_the_first_2v1_the_same_on_any_workers(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    args = ("--rules", "combat:hit=0.7", "--trace")
    for out, workers in ((one, "1"), (two, "2")):
        result = small_run(out, "astar", "scripted:focus", *args, "--workers", workers)
        assert result.exit_code == 0, result.output
    for name in ("matches.csv", "summary.csv", "trace.jsonl"):
        assert (one / name).read_bytes() == (two / name).read_bytes()
    with open(one / "matches.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == [*MATCH_COLUMNS, *COMBAT_COLUMNS]
    assert {r["outcome"] for r in rows} <= {"blue", "red", "draw"}
    for r in rows:  # the success is the win; the end is a team out or max_steps
        assert r["blue_success"] == str(int(r["outcome"] == "blue"))
        health = [int(r[k]) for k in HEALTH_COLUMNS]
        if not (health[:2] == [0, 0] or health[2:] == [0, 0]):
            assert r["steps"] == "200"
    info = json.loads((one / "run.json").read_text())
    assert info["settings"]["rules"] == "combat:hit=0.7"
    line = json.loads((one / "trace.jsonl").read_text().splitlines()[0])
    assert len(line["healths"]) == len(line["positions"]) == int(rows[0]["steps"]) + 1
    # read back by arena replay, its referee passing every step, and by arena report
    result = invoke("replay", str(one), "--match", "0:0", "--out", str(tmp_path / "r.gif"))
    assert result.exit_code == 0, result.output
    assert invoke("report", str(one), "--out", str(tmp_path / "r.html")).exit_code == 0
    page = (tmp_path / "r.html").read_text()
    assert "<th>rules</th><td>combat:hit=0.7</td>" in page and "a draw is no team" in page


def test_rules12_a_changed_health_in_a_trace_is_refused_with_one_line(tmp_path):
    out = tmp_path / "run"
    assert small_run(out, "astar", "scripted:focus", "--rules", "combat", "--trace").exit_code == 0
    lines = (out / "trace.jsonl").read_text().splitlines()
    entry = json.loads(lines[0])
    h = entry["healths"]
    # undo the match's first shot: still full health at the spawn, never rising, the same end
    t, robot = next((t, k) for t in range(1, len(h)) for k in range(4) if h[t][k] < h[t - 1][k])
    h[t][robot] = h[t - 1][robot]
    lines[0] = json.dumps(entry)
    (out / "trace.jsonl").write_text("\n".join(lines) + "\n")
    result = invoke("replay", str(out), "--match", "0:0", "--out", str(tmp_path / "r.gif"))
    assert result.exit_code == 2
    said = one_error_line(result)
    assert "break the rules" in said and f"the health after step {t} is" in said
    assert not (tmp_path / "r.gif").exists()


@pytest.mark.parametrize(
    ("rules", "said"),
    [("chess", "unknown rules"), ("combat:hit=2", "probability"), ("combat:x=1", "health=N")],
)
def test_rules12_bad_rules_are_one_line_and_exit_2_on_every_command(tmp_path, rules, said):
    for args in (
        ("run", "--blue", "stop", "--red", "stop", "--out", str(tmp_path / "r")),
        ("tournament", "stop", "random", "--out", str(tmp_path / "t")),
        ("duel", "stop", "random", "--out", str(tmp_path / "d")),
        ("plot-paths", "--blue", "stop", "--red", "stop", "--out", str(tmp_path / "p.png")),
        ("check-policy", "stop"),
        ("league", "create", str(tmp_path / "l.db")),
        ("train", "--steps", "10", "--out", str(tmp_path / "m.pt")),
        ("train", "--algo", "ppo", "--steps", "10", "--out", str(tmp_path / "p.pt")),
    ):
        result = invoke(*args, "--rules", rules)
        assert result.exit_code == 2, result.output
        assert said in one_error_line(result)
    assert not list(tmp_path.iterdir())


def test_rules12_tournaments_and_duels_score_combat_wins_and_rate_the_first_2v1(tmp_path):
    out = tmp_path / "t"
    result = invoke(
        "tournament", "astar", "stop", "--pairs", "10", "--rules", "combat", "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    with open(out / "matches.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == [*TOURNAMENT_COLUMNS, *COMBAT_COLUMNS]
    with open(out / "standings.csv", newline="") as handle:
        standings = {r["policy"]: r for r in csv.DictReader(handle)}
    astar_first = sum(
        r["first_2v1"] in (r["blue"] == "astar" and "blue", r["red"] == "astar" and "red", "both")
        for r in rows
    )
    assert float(standings["astar"]["2v1_rate"]) == pytest.approx(astar_first / len(rows))
    points = sum(
        1.0
        if r["outcome"] == ("blue" if r["blue"] == "astar" else "red")
        else 0.5 * (r["outcome"] == "draw")
        for r in rows
    )
    assert float(standings["astar"]["score"]) == pytest.approx(points, abs=1e-6)
    duel = tmp_path / "d"
    result = invoke(
        "duel", "astar", "stop", "--pairs", "10", "--rules", "combat", "--out", str(duel)
    )
    assert result.exit_code == 0, result.output
    assert (duel / "matches.csv").read_text().splitlines()[1:] == (
        (out / "matches.csv").read_text().splitlines()[1:]
    )
    assert json.loads((duel / "duel.json").read_text())["settings"]["rules"] == "combat"
    assert invoke("report", str(out), "--out", str(tmp_path / "t.html")).exit_code == 0
    page = (tmp_path / "t.html").read_text()
    assert "<th>rules</th><td>combat</td>" in page and "first 2 vs 1 (the combat" in page


def test_rules12_replays_draw_health_bars_and_say_how_a_combat_match_was_won(tmp_path):
    from arena_cli.output.replay_facts import ReplayMatch, combat_text, match_facts
    from arena_cli.output.replay_gif import render_frame
    from arena_cli.output.replay_player import player_data

    r, *_ = play([(0, 0), (2, 0), (1, 0), (5, 0)], [[STOP, STOP]], [[STOP, STOP]], max_steps=30)
    match = ReplayMatch(r.positions(STRIP, 0), "blue", "a", "b", "", r.healths(0), 2000)
    assert combat_text(match) == "blue wins on health, 3,000 to 2,000"
    facts = match_facts(STRIP, match)
    assert facts.catches[19] and not facts.catches[20]  # red1 is out after step 20: no 2 vs 1
    assert facts.attack_pairs(20) == []  # and a wreck attacks nobody
    # the bar above red1 empties as it loses health: fewer red pixels over it
    before, after = (np.asarray(render_frame(STRIP, match, t)) for t in (0, 10))
    red = np.array([int(STYLE["red"][k : k + 2], 16) for k in (1, 3, 5)])
    assert (np.abs(after - red).sum(2) < 20).sum() < (np.abs(before - red).sum(2) < 20).sum()
    data = player_data(STRIP, [match])["matches"][0]
    assert data["healths"] == r.healths(0).tolist() and data["max_health"] == 2000
    assert data["final"] == "blue wins on health, 3,000 to 2,000"
    r, *_ = play([(0, 0), (2, 0), (1, 0), (3, 0)], [[STOP, STOP]], [[STOP, STOP]], max_steps=50)
    match = ReplayMatch(r.positions(STRIP, 0), "draw", "a", "b", "", r.healths(0), 2000)
    assert combat_text(match) == "draw on health, 1,000 each"


# -- environments, views and training ------------------------------------------------------


@pytest.mark.parametrize("observation", ["tactical", "grid:7"])
def test_rules12_the_envs_play_combat_and_pass_their_checks_with_health_in_the_view(observation):
    pytest.importorskip("pettingzoo")
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import parallel_api_test

    from arena_cli.learn.envs import parallel_env
    from arena_cli.learn.envs.team import TeamEnv
    from arena_cli.learn.views import View

    env = TeamEnv(opponent="scripted:focus", observation=observation, rules="combat")
    check_env(env)
    assert env.reset(seed=3)[1]["health"] == [2000] * 4
    assert len(env.step(env.action_space.sample())[4]["health"]) == 4
    health = View.parse(observation + "+health")
    assert env.observation_space.shape == health.team_shape != View.parse(observation).team_shape
    parallel_api_test(parallel_env(observation=observation, rules="combat"), num_cycles=50)
    with pytest.raises(ValueError, match="unknown rules"):
        TeamEnv(rules="chess")


def test_rules12_a_combat_env_episode_is_the_arena_match_and_pays_the_win(tmp_path):
    from arena_cli.learn.envs import parallel_env

    env = parallel_env(rules="combat:hit=0.7", reward="win")
    seed = match_seed(0, 0, 3)
    obs, infos = env.reset(seed=seed)
    blue, red = read_policy("astar"), read_policy("scripted:focus")
    blue.reset(env.arena.view(), "blue", [np.random.default_rng(0)])
    red.reset(env.arena.view(), "red", [np.random.default_rng(0)])
    total, steps = {a: 0.0 for a in env.possible_agents}, 0
    while env.agents:
        acts = [p.act(env.arena_observation(t))[0] for p, t in ((blue, "blue"), (red, "red"))]
        joint = dict(zip(env.possible_agents, [*acts[0], *acts[1]], strict=True))
        obs, reward, term, trunc, infos = env.step(joint)
        steps += 1
        for a in total:
            total[a] += reward[a]
    played = play_batch(
        ICRA,
        read_policy("astar"),
        read_policy("scripted:focus"),
        [seed],
        rules=parse_rules("combat:hit=0.7"),
    )
    outcome = Outcome(int(played.outcome[0])).label
    assert infos["blue_0"]["outcome"] == outcome and steps == played.steps[0]
    assert infos["blue_0"]["health"] == played.health[0].tolist()
    won = {"blue": 1.0, "red": -1.0}.get(outcome, 0.0)
    assert total["blue_0"] == won and total["red_0"] == -won


def test_rules12_views_carry_health_under_combat_and_read_full_without_it():
    from arena_cli.learn.views import TACTICAL_SIZE, View, observed_views

    tactical = View.parse("tactical").for_rules(COMBAT)
    assert str(tactical) == "tactical+health" and tactical.robot_shape == (TACTICAL_SIZE + 4,)
    assert View.parse("positions").for_rules(COMBAT) == View.parse("positions")
    with pytest.raises(ValueError, match="carries no health"):
        View.parse("positions+health")
    r, blue, _ = play(
        [(0, 0), (2, 0), (1, 0), (5, 0)], [[STOP, STOP]], [[STOP, STOP]], max_steps=30
    )

    class Watch(BasePolicy):
        def act(self, obs):
            self.views = observed_views(tactical, obs, np.arange(obs.batch))
            self.grid = observed_views(View.parse("grid:5+health"), obs, np.arange(obs.batch))
            return np.zeros((obs.batch, 2), dtype=np.int64)

    watch = Watch()
    spawns = cells(STRIP, (0, 0), (2, 0), (1, 0), (5, 0))[None, :]
    play_batch(
        STRIP, watch, Scripted([[STOP, STOP]]), [0], spawns=spawns, rules=COMBAT, max_steps=12
    )
    # after 11 steps: red1 lost 1,100 (two shooters), blue1 550; robot 1 reads itself first
    assert watch.views[0, 0, -4:].tolist() == pytest.approx([1450 / 2000, 1.0, 900 / 2000, 1.0])
    assert watch.views[0, 1, -4:].tolist() == pytest.approx([1.0, 1450 / 2000, 900 / 2000, 1.0])
    # the grid's health channel holds each robot's health on its cell (blue2 at the centre)
    channel = watch.grid[0, 1, 3]
    assert channel[2, 2] == 1.0 and channel[2, 1] == pytest.approx(900 / 2000)
    assert channel[2, 0] == pytest.approx(1450 / 2000)
    # played under stag-hunt, a view with health reads every robot full
    stag = play_batch(STRIP, watch, Scripted([[STOP, STOP]]), [0], spawns=spawns, max_steps=1)
    assert stag.health is None and (watch.views[0, :, -4:] == 1.0).all()


def test_rules12_arena_train_learns_under_combat_and_its_checkpoint_records_it(tmp_path):
    pytest.importorskip("torch")
    from tests.test_ppo import SHORT

    out = tmp_path / "c.pt"
    done = invoke(
        *SHORT, "--steps", "1024", "--out", str(out), "--rules", "combat", "--no-tensorboard"
    )
    assert done.exit_code == 0, done.output
    import torch

    meta = torch.load(out, weights_only=True)["meta"]
    assert meta["observation"] == "tactical+health" and meta["rules"] == "combat"
    assert meta["config"]["rules"] == "combat"
    for rules in ("combat", "stag-hunt"):  # it plays under either
        result = small_run(tmp_path / rules, f"ppo:{out}", "stop", "--rules", rules)
        assert result.exit_code == 0, result.output
    refused = invoke(
        *SHORT, "--steps", "2048", "--resume", str(out), "--out", str(out), "--no-tensorboard"
    )
    assert refused.exit_code == 2 and "--rules" in one_error_line(refused)
    dqn = invoke(
        "train",
        "--model",
        "model1",
        "--observation",
        "tactical",
        "--steps",
        "600",
        "--learning-starts",
        "100",
        "--envs",
        "8",
        "--eval-matches",
        "4",
        "--log-every",
        "300",
        "--rules",
        "combat:hit=0.8",
        "--reward",
        "win",
        "--out",
        str(tmp_path / "d.pt"),
    )
    assert dqn.exit_code == 0, dqn.output
    meta = torch.load(tmp_path / "d.pt", weights_only=True)["meta"]
    assert meta["observation"] == "tactical+health" and meta["rules"] == "combat:hit=0.8"
    assert (
        small_run(
            tmp_path / "dq", f"dqn:{tmp_path / 'd.pt'}", "stop", "--rules", "combat"
        ).exit_code
        == 0
    )


def test_rules12_arena_check_replays_combat_baselines_and_converts_one_with_update(tmp_path):
    import shutil

    for name in ("rules.yaml", "rules.astar-vs-stop.csv"):
        shutil.copy(ROOT / "results" / "baselines" / name, tmp_path / name)
    base = tmp_path / "rules.yaml"
    text = base.read_text()
    start = text.index("- name: astar vs stop")
    end = text.index("- name:", start + 1)
    base.write_text(text[: text.index("matchups:") + len("matchups:\n")] + text[start:end])
    refused = invoke("check", str(base), "--rules", "combat")
    assert refused.exit_code == 2 and "--update --rules combat" in one_error_line(refused)
    assert invoke("check", str(base), "--rules", "combat", "--update").exit_code == 0
    assert "rules: combat" in base.read_text()
    again = invoke("check", str(base), "--strict")  # the file's own rules now: combat
    assert again.exit_code == 0, again.output
    back = invoke("check", str(base), "--rules", "stag-hunt")
    assert back.exit_code == 2


# -- regressions found in review ---------------------------------------------------------------


def test_rules12_a_health_no_whole_number_of_hits_can_give_is_refused():
    from arena_cli.jobs.results import RecordError, check_combat

    data = {"health": [1999, 0, 0, 0], "first_2v1": "blue", "first_2v1_step": 3}
    with pytest.raises(RecordError, match="whole hits"):
        check_combat({**data, "outcome": "blue", "steps": 40}, 200, COMBAT)
    check_combat({**data, "health": [1950, 0, 0, 0], "outcome": "blue", "steps": 40}, 200, COMBAT)
    with pytest.raises(ValueError, match="whole number") as exc:  # ² is a digit to Python
        parse_rules("combat:health=\u00b2")
    assert "\n" not in str(exc.value)


def test_rules12_an_untraced_combat_match_whose_health_was_edited_does_not_replay(tmp_path):
    out = tmp_path / "run"
    assert small_run(out, "astar", "scripted:focus", "--rules", "combat").exit_code == 0
    lines = (out / "matches.csv").read_text().splitlines()
    cells = lines[1].split(",")
    alive = next(k for k in range(7, 11) if cells[k] != "0")
    cells[alive] = str(int(cells[alive]) - 50)  # still whole hits, still the same winner
    lines[1] = ",".join(cells)
    (out / "matches.csv").write_text("\n".join(lines) + "\n")
    result = invoke("replay", str(out), "--match", "0:0", "--out", str(tmp_path / "r.gif"))
    assert result.exit_code == 1 and "other health" in one_error_line(result)


def test_rules12_stag_hunt_replays_keep_their_palette_and_player_data():
    from arena_cli.base.palette import rgb
    from arena_cli.output.replay_facts import ReplayMatch
    from arena_cli.output.replay_gif import _Quantizer, render_frame
    from arena_cli.output.replay_player import player_data

    r, *_ = play([(0, 0), (2, 0), (1, 0), (5, 0)], [[STOP, STOP]], [[STOP, STOP]], STAG_HUNT)
    match = ReplayMatch(r.positions(STRIP, 0), "blue", "a", "b")
    frame = render_frame(STRIP, match, 1)
    wreck = rgb(STYLE["wreck"])
    assert wreck not in {tuple(c) for c in _Quantizer(frame).colours.tolist()}
    assert wreck in {tuple(c) for c in _Quantizer(frame, True).colours.tolist()}
    assert "healths" not in player_data(STRIP, [match])["matches"][0]


def test_rules12_sb3_models_trained_under_combat_are_read_by_their_shape():
    from arena_cli.policies.sb3 import _view_of_shape

    from arena_cli.learn.views import View

    assert _view_of_shape([80]) == View.parse("tactical+health")
    assert _view_of_shape([8, 7, 7]) == View.parse("grid:7+health")
    assert _view_of_shape([72]) == View.parse("tactical")
    assert _view_of_shape([6, 7, 7]) == View.parse("grid:7")


def test_rules12_the_terminal_payoff_and_the_shaped_rewards_are_refused_under_combat():
    from arena_cli.learn.dqn import Reward
    from arena_cli.learn.dqn.config import TrainConfig

    result = invoke("train", "--payoff", "terminal", "--rules", "combat", "--steps", "10")
    assert result.exit_code == 2 and "--payoff terminal" in one_error_line(result)
    # they score 2 vs 1s on wrecks: under combat the reward is the match's win
    for algo in ("dqn", "ppo"):
        shaped = invoke("train", "--algo", algo, "--reward", "r2", "--rules", "combat")
        assert shaped.exit_code == 2 and "--reward win" in one_error_line(shaped)
    assert TrainConfig(rules="combat").resolved_reward() is Reward.WIN
    assert TrainConfig().resolved_reward() is Reward.R2


def test_rules12_a_league_refuses_a_combat_import_or_record_that_breaks_the_rules(tmp_path):
    import shutil
    import sqlite3

    folder = tmp_path / "t"
    combat_tournament(folder, "astar", "stop")
    lines = (folder / "matches.csv").read_text().splitlines()
    header = lines[0].split(",")
    k = next(i for i, line in enumerate(lines[1:], 1) if line.split(",")[7] == "blue")
    row = dict(zip(header, lines[k].split(","), strict=True))
    row.update(
        steps="69",
        blue1_health="1300",
        blue2_health="2000",
        red1_health="0",
        red2_health="50",
        first_2v1="blue",
        first_2v1_step="9",
    )  # both teams in at 69
    edited = tmp_path / "edited"
    shutil.copytree(folder, edited)
    lines[k] = ",".join(row[h] for h in header)
    (edited / "matches.csv").write_text("\n".join(lines) + "\n")
    db = str(tmp_path / "l.db")
    assert invoke("league", "create", db, "--rules", "combat", "--pairs", "10").exit_code == 0
    refused = invoke("league", "import", db, str(edited))
    assert refused.exit_code != 0 and "not a match row" in one_error_line(refused)
    assert invoke("league", "import", db, str(folder)).exit_code == 0
    assert invoke("league", "show", db).exit_code == 0
    shutil.copy(db, tmp_path / "good.db")
    with sqlite3.connect(db) as conn:  # a win for a team that is out
        conn.execute(
            "update arena_matches set blue1_health = 0, blue2_health = 0 "
            "where id = (select min(id) from arena_matches where outcome = 'blue')"
        )
    damaged = invoke("league", "show", db)
    assert damaged.exit_code != 0 and "damaged" in one_error_line(damaged)
    other = str(tmp_path / "good.db")
    with sqlite3.connect(other) as conn:  # a health that is no whole number
        conn.execute("update arena_matches set blue1_health = blue1_health + 0.5 where id = 2")
    assert "damaged" in one_error_line(invoke("league", "show", other))


def test_rules12_plot_paths_draws_a_combat_match_to_its_end(tmp_path):
    out = tmp_path / "p.png"
    args = ("plot-paths", "--blue", "astar", "--red", "scripted:focus", "--seed", "3")
    hunt = invoke(*args, "--out", str(out))
    fight = invoke(*args, "--rules", "combat", "--out", str(tmp_path / "c.png"))
    assert hunt.exit_code == fight.exit_code == 0, fight.output
    steps = [int(text.split(" after ")[1].split()[0]) for text in (hunt.output, fight.output)]
    assert steps[1] > steps[0]  # the first 2 vs 1 ended the stag hunt; combat goes on
    rows = (tmp_path / "c.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 * (steps[1] + 1)


def test_rules12_a_combat_path_figure_marks_no_stag_hunt_end_and_counts_exposure_to_the_2v1():
    from arena_cli.jobs.trajectories import play_trajectories, seeded_spawn

    match, cells_ = seeded_spawn(ICRA, 3)
    hunt = play_trajectories(ICRA, ["astar"], "scripted:focus", cells_, match, None)[0]
    fight = play_trajectories(ICRA, ["astar"], "scripted:focus", cells_, match, None, rules=COMBAT)[
        0
    ]
    assert fight.combat and not hunt.combat and fight.steps > hunt.steps
    # the stag hunt and the combat match are the same up to the first 2 vs 1
    assert fight.exposure == hunt.exposure


def test_rules12_the_race_shaping_under_combat_counts_only_robots_still_in():
    from arena_cli.learn.ppo.league import RACE_HORIZON, combat_race

    # ours at (0,0) and (2,0) attack red1 at (1,0); red2 far at (5,0), out of range
    row = cells(STRIP, (0, 0), (2, 0), (1, 0), (5, 0))[None, :]
    everyone = np.ones((1, 4), dtype=bool)
    assert combat_race(STRIP, row, everyone).tolist() == [0]  # a 2 vs 1 on red1 now
    wreck = everyone.copy()
    wreck[0, 2] = False  # red1 out: the race is to red2, 2 steps for the slower robot
    assert combat_race(STRIP, row, wreck).tolist() == [int(STRIP.goal_path[row[0, 3], row[0, 0]])]
    assert combat_race(STRIP, row, wreck).tolist() != [0]
    ours_out = everyone.copy()
    ours_out[0, 1] = False  # one of ours out: no 2 vs 1 is left to make
    assert combat_race(STRIP, row, ours_out).tolist() == [RACE_HORIZON]
