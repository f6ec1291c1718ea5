"""`arena check` does not trust its baseline (docs/rules.md sections 8 and 9): values of the
wrong type, a hostile YAML file, references edited after they were recorded, outcomes file names
that collide, leave the folder or belong to another matchup are refused with one line; an update
that fails midway changes no file."""

from __future__ import annotations

import pytest
import yaml

from tests.helpers import BOMB, _baseline, invoke, one_error_line

# what the baseline says


@pytest.mark.parametrize(
    "matchup,needle",
    [
        ({"max_steps": 1.5}, "--max-steps must be an integer"),
        ({"max_steps": True}, "--max-steps must be an integer"),
        ({"rounds": "2"}, "--rounds must be an integer"),
        ({"matches": 0}, "--matches must be from 1"),
    ],
)
def test_check_refuses_values_of_the_wrong_type(tmp_path, matchup, needle):
    result = invoke("check", str(_baseline(tmp_path, **matchup)), "--update")
    assert result.exit_code == 2 and needle in one_error_line(result)


def test_check_refuses_an_empty_baseline(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text("matchups: []\n")
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "lists no matchups" in one_error_line(result)


def test_a_hostile_baseline_file_is_refused_with_one_line(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text(
        BOMB.replace("name: bomb", "level: 0.01").replace(
            "layout: |\n  ....\n  ....\n", "matchups: [*a]\n"
        )
    )
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "aliases" in one_error_line(result)


@pytest.mark.parametrize(
    "first,second",
    [
        ("astar vs stop", "astar-vs-stop"),
        ("Stop vs Random", "stop vs random!"),
        ("a" * 60 + " one", "a" * 60 + " two"),
    ],
)
def test_check_refuses_two_matchups_that_would_share_one_outcomes_file(tmp_path, first, second):
    path = tmp_path / "base.yaml"
    item = {"blue": "stop", "red": "random", "matches": 5, "rounds": 1}
    path.write_text(
        yaml.safe_dump({"matchups": [{**item, "name": first}, {**item, "name": second}]})
    )
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 2 and "would share the outcomes file" in one_error_line(result)
    assert not list(tmp_path.glob("*.csv"))


# the references it recorded


def test_check_refuses_a_reference_resaved_with_true_and_false(tmp_path):
    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    csv_file = tmp_path / "base.stop-vs-random.csv"
    text = csv_file.read_text().replace(",1,", ",TRUE,").replace(",0,", ",FALSE,")
    csv_file.write_text(text)
    data = yaml.safe_load(path.read_text())
    del data["matchups"][0]["reference"]["outcomes_sha256"]  # as if recorded before the sha256
    path.write_text(yaml.safe_dump(data))
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "not an outcomes CSV" in one_error_line(result)


def test_check_refuses_a_reference_edited_after_it_was_recorded(tmp_path):
    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    csv_file = tmp_path / "base.stop-vs-random.csv"
    lines = csv_file.read_text().splitlines()
    lines[1] = lines[1][:-1] + ("x" if not lines[1].endswith("x") else "y")
    csv_file.write_text("\n".join(lines) + "\n")
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "sha256 differs" in one_error_line(result)


def test_check_refuses_an_outcomes_name_that_leaves_the_folder(tmp_path):
    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    data = yaml.safe_load(path.read_text())
    data["matchups"][0]["reference"]["outcomes"] = "../../etc/passwd"
    path.write_text(yaml.safe_dump(data))
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "must be a file name" in one_error_line(result)


def test_an_outcomes_file_named_for_another_matchup_is_refused(tmp_path):
    path = tmp_path / "base.yaml"
    two = [
        {"name": n, "blue": "stop", "red": "random", "rounds": 1, "matches": 10}
        for n in ("first", "second")
    ]
    path.write_text(yaml.safe_dump({"matchups": two}))
    assert invoke("check", str(path), "--update").exit_code == 0
    data = yaml.safe_load(path.read_text())
    first = data["matchups"][0]["reference"]["outcomes"]
    data["matchups"][1]["reference"]["outcomes"] = first
    path.write_text(yaml.safe_dump(data))
    result = invoke("check", str(path))
    assert result.exit_code == 2 and "(another matchup's?)" in one_error_line(result)


# an update that fails midway


def test_an_update_that_fails_midway_changes_nothing(tmp_path, plugins, monkeypatch):
    path = tmp_path / "base.yaml"
    good = {"name": "lazy vs random", "blue": "lazy", "red": "random", "rounds": 1, "matches": 40}
    path.write_text(yaml.safe_dump({"matchups": [good]}))
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "0")
    assert invoke("check", str(path), "--update").exit_code == 0
    data = yaml.safe_load(path.read_text())
    data["matchups"].append(
        {"name": "crash vs random", "blue": "crash", "red": "random", "rounds": 1, "matches": 5}
    )
    path.write_text(yaml.safe_dump(data))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    # the first matchup now plays differently; the second fails: nothing may change
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "2")
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 1 and "policy crash (blue)" in one_error_line(result)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_a_baseline_update_that_fails_halfway_changes_no_file(tmp_path, monkeypatch):
    from arena_cli.base import atomic

    path = _baseline(tmp_path)
    assert invoke("check", str(path), "--update").exit_code == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    data = yaml.safe_load(path.read_text())
    data["matchups"][0]["matches"] = 30
    path.write_text(yaml.safe_dump(data))
    before["base.yaml"] = path.read_bytes()
    real = atomic._Stage.__call__
    calls = []

    def full_disk_on_the_second(self, target, payload):
        calls.append(target)
        if len(calls) == 2:
            raise OSError(28, "cannot write (No space left on device)", str(target))
        return real(self, target, payload)

    monkeypatch.setattr(atomic._Stage, "__call__", full_disk_on_the_second)
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 1 and "No space left" in one_error_line(result)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
