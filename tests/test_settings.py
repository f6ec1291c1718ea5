"""Every job's settings come from one declaration per field (arena_cli.jobs.settings): the same
bad value gets the same message from every job and from every file read back, and the one
lifecycle (start, resume) refuses on --resume any option that would change what is played."""

from __future__ import annotations

from dataclasses import fields

import pytest

from arena_cli.base.errors import UsageError
from arena_cli.jobs.settings import (
    BaselineSettings,
    DuelSettings,
    Execution,
    RunSettings,
    TournamentSettings,
    option_help,
    option_limits,
)
from tests.helpers import invoke, one_error_line, small_run

# the fewest values each job needs, so that one bad value is the only one
JOBS = {
    RunSettings: {"blue": "astar", "red": "random"},
    TournamentSettings: {"specs": ("astar", "random")},
    DuelSettings: {"a": "astar", "b": "random"},
}


def made(cls: type, **bad: object) -> None:
    settings = cls(**JOBS[cls], **bad)
    settings.check()


@pytest.mark.parametrize(
    "bad,message",
    [
        ({"observability": "xray"}, "--observability must be one of full, fused, lidar, camera"),
        ({"seed": -1}, "--seed must be from 0 to"),
        ({"seed": 1.5}, "--seed must be an integer, got 1.5"),
        ({"max_steps": 0}, "--max-steps must be from 1 to 100,000, got 0"),
        ({"batch": True}, "--batch must be an integer, got True"),
        ({"lidar": "beams=4", "observability": "lidar"}, "lidar beams must be an integer"),
        ({"lidar": "beams=400"}, "--lidar sets the simulated lidar, which only --observability"),
    ],
)
@pytest.mark.parametrize("cls", list(JOBS), ids=lambda c: c.__name__)
def test_one_bad_value_gets_one_message_in_every_job(cls, bad, message):
    with pytest.raises(UsageError) as caught:
        made(cls, **bad)
    assert message in str(caught.value)


@pytest.mark.parametrize("cls", [TournamentSettings, DuelSettings], ids=lambda c: c.__name__)
def test_a_map_given_twice_gets_one_message_in_every_job(cls):
    with pytest.raises(UsageError, match="--map 'open' is given twice; give each once"):
        made(cls, maps=("open", "open"))


@pytest.mark.parametrize("cls", [*JOBS, Execution, BaselineSettings], ids=lambda c: c.__name__)
def test_every_field_has_help_and_typer_limits_from_its_declaration(cls):
    for f in fields(cls):
        assert option_help(cls, f.name).endswith((".", "]")), f.name
        limits = option_limits(cls, f.name)
        assert set(limits) <= {"min", "max"}
        if f.metadata["open"]:  # typer cannot say an open interval: check() refuses its ends
            assert limits == {}


@pytest.mark.parametrize("cls", list(JOBS), ids=lambda c: c.__name__)
def test_settings_read_back_meet_the_same_rules(cls):
    good = cls(**JOBS[cls])
    assert cls.from_json(good.to_json(), "x.json") == good
    assert cls.from_json(good.to_json(), "x.json").fingerprint() == good.fingerprint()
    with pytest.raises(UsageError, match="x.json: unknown setting 'colour'"):
        cls.from_json({**good.to_json(), "colour": "red"}, "x.json")
    required = next(iter(JOBS[cls]))
    data = good.to_json()
    del data[required]
    with pytest.raises(UsageError, match=f"x.json: missing setting '{required}'"):
        cls.from_json(data, "x.json")
    with pytest.raises(UsageError, match="x.json: --seed must be from 0"):
        cls.from_json({**good.to_json(), "seed": -3}, "x.json")
    with pytest.raises(UsageError, match="x.json: settings must be a mapping"):
        cls.from_json([1, 2], "x.json")


def test_open_and_closed_bounds_say_which_they_are():
    with pytest.raises(UsageError, match="--alpha must be a number between 0 and 0.5, got 0.5"):
        made(DuelSettings, alpha=0.5)
    with pytest.raises(UsageError, match="--policy-timeout must be a number from 0.001 to"):
        Execution(policy_timeout=0).check()
    with pytest.raises(UsageError, match="level must be a number from 0 to 1, got 2"):
        BaselineSettings.from_json({"level": 2}, "b.yaml")
    with pytest.raises(UsageError, match="--backend must be one of local, dask, got 'gpu'"):
        Execution(backend="gpu")


def test_run_and_tournament_name_their_default_folders_from_their_settings():
    assert RunSettings("dqn:model1.pt", "random").folder_name() == "dqn_model1-vs-random"
    fused = RunSettings("astar", "stop", observability="fused")
    assert fused.folder_name() == "astar-vs-stop-fused"
    assert TournamentSettings(("a", "b", "c")).folder_name() == "tournament-3-policies"
    assert DuelSettings("runs/p.zip", "b").folder_name() == "duel-p-vs-b"


@pytest.mark.parametrize(
    "command,given,refused",
    [
        ("run", ["--seed", "4", "--trace"], "drop --seed, --trace"),
        ("tournament", ["astar", "stop", "--pairs", "3"], "drop SPEC..., --pairs"),
        ("duel", ["astar", "stop", "--map", "open"], "drop A, B, --map"),
    ],
)
def test_resume_refuses_every_option_that_would_change_what_is_played(
    tmp_path, command, given, refused
):
    out = tmp_path / "o"
    result = invoke(command, "--resume", str(out), *given)
    assert result.exit_code == 2
    line = one_error_line(result)
    assert "--resume takes every setting from" in line and line.endswith(refused)


def test_resume_takes_how_to_play_and_what_to_show(tmp_path):
    out = tmp_path / "o"
    assert small_run(out, "stop", "random").exit_code == 0
    result = invoke("run", "--resume", str(out), "--workers", "2", "--quiet", "--json")
    # not refused as a setting: it goes on to find the run complete
    assert result.exit_code == 2 and "holds a complete run" in one_error_line(result)


@pytest.mark.parametrize(
    "bad,message",
    [
        ({"alpha": 10**5000}, "--alpha must be a number between 0 and 0.5, got a number of"),
        ({"sprt": [0, 10**400]}, "--sprt needs ELO0,ELO1 with ELO0 < ELO1, got a list"),
        ({"sprt": [10**40, 3]}, "--sprt bounds must lie within +-1000.0 Elo"),
        ({"a": None}, "policy A must be a non-empty text, got None"),
        ({"observability": "x" * 500}, "--observability must be one of full, fused, lidar"),
    ],
)
def test_a_hostile_value_read_back_is_one_short_line(bad, message):
    """Huge integers (past what a float or even str() holds) and long texts from a duel.json:
    one line that says what is wrong, never an OverflowError or a flood of digits."""
    data = {**DuelSettings("astar", "random").to_json(), **bad}
    with pytest.raises(UsageError) as caught:
        DuelSettings.from_json(data, "d.json")
    assert str(caught.value).startswith("d.json: " + message) and len(str(caught.value)) < 200


def test_the_count_and_repeat_messages_name_what_is_missing():
    with pytest.raises(UsageError, match="give at least two policy specs, got 1"):
        TournamentSettings(("astar",)).check()
    with pytest.raises(UsageError, match="policy spec 'astar' is given twice"):
        TournamentSettings(("astar", "astar")).check()
    with pytest.raises(UsageError, match="give at least one --map, got 0"):
        made(DuelSettings, maps=())
