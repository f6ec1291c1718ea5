"""Rich markup in user text (an output path, a spec, a map path, a matchup name) is printed as
written, never interpreted."""

from __future__ import annotations

import pytest

from tests.helpers import _baseline, invoke, one_error_line


@pytest.mark.parametrize("name", ["x[/]y", "[bold red]r"])
def test_markup_in_an_output_path_is_printed_as_written(tmp_path, name):
    out = tmp_path / name
    result = invoke(
        "run",
        "--blue",
        "stop",
        "--red",
        "stop",
        "--rounds",
        "1",
        "--matches",
        "3",
        "--out",
        str(out),
    )
    assert result.exit_code == 0, result.output
    assert f"wrote {out}" in result.output and (out / "matches.csv").is_file()


@pytest.mark.parametrize(
    "args,needle",
    [(["--red", "[/]nope"], "'[/]nope'"), (["--map", "maps/[bold]x.yaml"], "maps/[bold]x.yaml")],
)
def test_markup_in_a_spec_or_a_path_is_printed_as_written(tmp_path, args, needle):
    base = ["run", "--blue", "stop", "--out", str(tmp_path / "o")]
    result = invoke(*base, *(["--red", "stop"] if "--red" not in args else []), *args)
    assert result.exit_code == 2 and needle in one_error_line(result)


def test_markup_in_a_matchup_name_is_printed_as_written(tmp_path):
    path = _baseline(tmp_path, name="[bold red]x[/] vs y")
    assert invoke("check", str(path), "--update").exit_code == 0
    result = invoke("check", str(path))
    assert result.exit_code == 0, result.output
    assert "[bold red]x[/] vs y" in result.output
