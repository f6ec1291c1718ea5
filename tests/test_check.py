"""arena check: paired replays, exact McNemar with Holm, verdicts and exit codes."""

from __future__ import annotations

import json
import math

import pytest
import yaml
from typer.testing import CliRunner

from arena_cli.cli.app import app
from arena_cli.stats.intervals import holm, mcnemar_one_sided, paired_difference_ci

runner = CliRunner()


def test_mcnemar_matches_the_binomial_tail():
    for losses, gains in ((8, 1), (5, 5), (0, 4), (12, 0)):
        n = losses + gains
        tail = sum(math.comb(n, k) for k in range(losses, n + 1)) / 2**n
        assert mcnemar_one_sided(losses, gains) == pytest.approx(tail if losses else 1.0)


def test_holm_step_down():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5]


def test_paired_difference_interval_contains_the_difference():
    lo, hi = paired_difference_ci(10, 2, 100)
    assert lo < -0.08 < hi and hi < 0


def write_baseline(tmp_path, **extra):
    path = tmp_path / "base.yaml"
    data = {
        "level": 0.01,
        "matchups": [
            {
                "name": "lazy vs stop",
                "blue": "lazy",
                "red": "stop",
                "map": "icra2019",
                "rounds": 2,
                "matches": 60,
                "seed": 4,
            },
            {"blue": "scripted:chase", "red": "random", "map": "open", "rounds": 1, "matches": 40},
        ],
        **extra,
    }
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def recorded(tmp_path, plugins, monkeypatch):
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "0")
    path = write_baseline(tmp_path)
    result = runner.invoke(app, ["check", str(path), "--update"])
    assert result.exit_code == 0, result.output
    return path


def test_update_records_reference_rates_and_outcomes(recorded):
    data = yaml.safe_load(recorded.read_text())
    ref = data["matchups"][0]["reference"]
    assert 0.5 < ref["blue_success_rate"] <= 1.0
    csv_file = recorded.parent / ref["outcomes"]
    assert len(csv_file.read_text().splitlines()) == 121


def test_an_unchanged_policy_is_same(recorded, tmp_path):
    report = tmp_path / "r.json"
    result = runner.invoke(app, ["check", str(recorded), "--report", str(report)])
    assert result.exit_code == 0, result.output
    verdicts = json.loads(report.read_text())["verdicts"]
    assert [v["verdict"] for v in verdicts] == ["same"] * 4


def test_a_policy_made_worse_is_caught(recorded, monkeypatch, tmp_path):
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "2")  # half the matches: stands still
    report = tmp_path / "r.json"
    result = runner.invoke(app, ["check", str(recorded), "--report", str(report)])
    assert result.exit_code == 1, result.output
    assert "worse: lazy vs stop (blue)" in result.output
    verdicts = {(v["matchup"], v["team"]): v for v in json.loads(report.read_text())["verdicts"]}
    blue = verdicts[("lazy vs stop", "blue")]
    assert blue["verdict"] == "worse" and blue["p_value"] <= 0.01 and blue["losses"] > 20
    assert verdicts[("scripted:chase vs random on open", "blue")]["verdict"] == "same"


def test_a_small_drop_under_min_effect_is_not_worse(tmp_path, plugins, monkeypatch):
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "0")
    path = write_baseline(tmp_path, min_effect=0.9)
    assert runner.invoke(app, ["check", str(path), "--update"]).exit_code == 0
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "2")
    result = runner.invoke(app, ["check", str(path)])
    assert result.exit_code == 0, result.output
    assert "changed" in result.output


def test_a_better_policy_is_better(tmp_path, plugins, monkeypatch):
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "2")
    path = write_baseline(tmp_path)
    assert runner.invoke(app, ["check", str(path), "--update"]).exit_code == 0
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "0")
    result = runner.invoke(app, ["check", str(path)])
    assert result.exit_code == 0 and "better" in result.output


@pytest.mark.parametrize(
    "damage", ["yaml", "key", "csv", "seed", "no-reference", "rows", "level", "spec"]
)
def test_a_corrupted_baseline_gives_exit_2(recorded, damage):
    data = yaml.safe_load(recorded.read_text())
    csv_file = recorded.parent / data["matchups"][0]["reference"]["outcomes"]
    if damage == "yaml":
        recorded.write_text("matchups: [\n")
    elif damage == "key":
        data["matchups"][0]["colour"] = "red"
        recorded.write_text(yaml.safe_dump(data))
    elif damage == "csv":
        csv_file.unlink()
    elif damage == "seed":
        lines = csv_file.read_text().splitlines()
        cols = lines[1].split(",")
        cols[2] = "12345"
        csv_file.write_text("\n".join([lines[0], ",".join(cols), *lines[2:]]) + "\n")
    elif damage == "no-reference":
        del data["matchups"][1]["reference"]
        recorded.write_text(yaml.safe_dump(data))
    elif damage == "rows":
        csv_file.write_text("\n".join(csv_file.read_text().splitlines()[:-5]) + "\n")
    elif damage == "level":
        data["level"] = 3
        recorded.write_text(yaml.safe_dump(data))
    else:
        data["matchups"][0]["blue"] = "nope"
        recorded.write_text(yaml.safe_dump(data))
    result = runner.invoke(app, ["check", str(recorded)])
    assert result.exit_code == 2, result.output
    lines = [x for x in result.output.splitlines() if x.startswith("error")]
    assert len(lines) == 1 and "Traceback" not in result.output


def test_a_bad_map_in_a_later_matchup_is_refused_before_any_matchup_plays(tmp_path, plugins):
    # the first matchup was played (and said so) before the second's missing map was read
    path = write_baseline(tmp_path)
    data = yaml.safe_load(path.read_text())
    data["matchups"][1]["map"] = str(tmp_path / "gone.yaml")
    path.write_text(yaml.safe_dump(data))
    before = path.read_bytes()
    result = runner.invoke(app, ["check", str(path), "--update"])
    assert result.exit_code == 2, result.output
    assert "played" not in result.output and "gone.yaml not found" in result.output
    assert path.read_bytes() == before and not list(tmp_path.glob("*.csv"))


def test_a_missing_baseline_file(tmp_path):
    result = runner.invoke(app, ["check", str(tmp_path / "none.yaml")])
    assert result.exit_code == 2 and "not found" in result.output


def test_strict_fails_on_any_change_and_passes_when_all_is_the_same(tmp_path, plugins, monkeypatch):
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "0")
    path = write_baseline(tmp_path, min_effect=0.9)
    assert runner.invoke(app, ["check", str(path), "--update"]).exit_code == 0
    same = runner.invoke(app, ["check", str(path), "--strict"])
    assert same.exit_code == 0 and "every match is the same" in same.output
    monkeypatch.setenv("ARENA_TEST_LAZINESS", "2")
    assert runner.invoke(app, ["check", str(path)]).exit_code == 0  # changed, not worse
    strict = runner.invoke(app, ["check", str(path), "--strict"])
    assert strict.exit_code == 1 and "--strict: not the same: lazy vs stop (blue: changed)" in (
        strict.output
    )
