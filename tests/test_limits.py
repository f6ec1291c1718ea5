"""Hostile files and values (docs/rules.md section 8, "Limits"): a map file that is a YAML bomb,
nests too deep or holds numbers too large, a map too large for its tables, and options past
their limits are refused quickly with one line, before anything is built or written."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tests.helpers import BOMB, invoke, one_error_line

# hostile map files


@pytest.mark.parametrize(
    "text,needle",
    [
        (BOMB, "aliases (*name) are not allowed"),
        (BOMB.replace("description:", "name2:").replace("name: bomb", "name: *g"), "aliases"),
        (
            "name: deep\nlayout: |\n  ....\ndescription: " + "[" * 100_000 + "]" * 100_000,
            "nested deeper than 32",
        ),
        (
            "name: big\nmax_steps: 100000000000000000000\nlayout: |\n  ....\n  ....\n",
            "max_steps must be a positive integer no larger than 100,000",
        ),
        ("name: big\nmax_steps: 1.0e+300\nlayout: |\n  ....\n  ....\n", "max_steps"),
        ("name: big\nattack_range: .inf\nlayout: |\n  ....\n  ....\n", "attack_range"),
        ("name: d\ndescription: {a: 1}\nlayout: |\n  ....\n  ....\n", "description must be text"),
    ],
)
def test_rules1_a_hostile_map_file_is_refused_quickly_with_one_line(tmp_path, text, needle):
    path = tmp_path / "m.yaml"
    path.write_text(text)
    start = time.monotonic()
    for command in (
        ["map", "show", str(path)],
        [
            "run",
            "--blue",
            "stop",
            "--red",
            "stop",
            "--map",
            str(path),
            "--out",
            str(tmp_path / "o"),
        ],
    ):
        result = invoke(*command)
        assert result.exit_code in (1, 2), result.output
        assert needle in one_error_line(result)
    assert time.monotonic() - start < 5
    assert not (tmp_path / "o").exists()


def _square_map(path: Path, side: int) -> None:
    row = "." * side
    path.write_text("name: huge\nlayout: |\n" + "".join(f"  {row}\n" for _ in range(side)))


@pytest.mark.parametrize(
    "side,needle",
    [(200, "the arena's tables would need about"), (5000, "too large for a map file")],
)
def test_rules8_a_map_too_large_for_its_tables_is_refused_before_anything_is_built(
    tmp_path, side, needle
):
    path = tmp_path / "huge.yaml"
    _square_map(path, side)
    start = time.monotonic()
    result = invoke(
        "run", "--blue", "stop", "--red", "stop", "--map", str(path), "--out", str(tmp_path / "o")
    )
    assert time.monotonic() - start < 5
    assert result.exit_code == 2 and needle in one_error_line(result)


# values past their limits


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--max-steps", str(10**20)], "--max-steps"),
        (["--matches", str(10**12)], "--matches"),
        (["--rounds", str(10**9)], "--rounds"),
        (["--rounds", "1000", "--matches", "10000000"], "at most 1,000,000,000"),
        (["--seed", str(2**64)], "--seed"),
        (["--workers", "0"], "--workers"),
        (["--policy-timeout", "0"], "--policy-timeout"),
    ],
)
def test_rules8_out_of_range_values_are_refused_before_anything_is_written(tmp_path, args, needle):
    out = tmp_path / "o"
    result = invoke("run", "--blue", "stop", "--red", "stop", "--out", str(out), *args)
    assert result.exit_code == 2 and needle in one_error_line(result)
    assert not out.exists()
    fixed = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        "stop",
        "--out",
        str(out),
        "--rounds",
        "1",
        "--matches",
        "3",
        "--quiet",
    )
    assert fixed.exit_code == 0, fixed.output  # the corrected command is not "already exists"


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--hidden", "65536,65536,65536"], "over the 8.0 GiB limit"),
        (["--hidden", "100000000"], "1 to 65,536 units"),
        (["--buffer-size", "1000000000"], "GiB"),
        (["--envs", "10000000"], "--envs"),
        (["--steps", str(10**20)], "--steps"),
    ],
)
def test_rules8_train_refuses_sizes_it_cannot_hold(tmp_path, args, needle):
    result = invoke("train", *args, "--out", str(tmp_path / "m.pt"), "--quiet")
    assert result.exit_code == 2 and needle in one_error_line(result)


def test_plot_paths_refuses_a_huge_step_count(tmp_path):
    result = invoke(
        "plot-paths", "--blue", "stop", "--steps", str(10**20), "--out", str(tmp_path / "p.png")
    )
    assert result.exit_code == 2 and "--steps" in one_error_line(result)


# numbers too long to read or print


@pytest.mark.parametrize(
    "where,text",
    [
        ("map", "name: big\nmax_steps: " + "9" * 5000 + "\nlayout: |\n  ....\n  ....\n"),
        ("baseline", "matchups:\n- {name: a, blue: stop, red: stop, rounds: " + "9" * 5000 + "}\n"),
    ],
    ids=["map", "baseline"],
)
def test_a_number_thousands_of_digits_long_is_one_line(tmp_path, where, text):
    path = tmp_path / "f.yaml"
    path.write_text(text)
    command = ["map", "show", str(path)] if where == "map" else ["check", str(path)]
    result = invoke(*command)
    assert result.exit_code in (1, 2), result.output
    assert "a number of more than 40 characters" in one_error_line(result)


def test_an_integer_too_large_to_print_is_described_not_printed():
    from arena_cli.base.errors import UsageError
    from arena_cli.jobs.settings import check_int

    with pytest.raises(UsageError, match="got a number of about 5,001 digits"):
        check_int("--rounds", 10**5000, 1, 100)  # str() of it would raise ValueError
