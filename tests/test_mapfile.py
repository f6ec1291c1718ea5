"""docs/rules.md section 1: map files, their validation, and the shipped maps."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arena_cli.base.errors import MapError, UnknownMapError
from arena_cli.world.mapfile import (
    _disconnected_cell,
    load_map,
    parse_map,
    resolve_map,
    shipped_maps,
)

GOOD = b"name: t\nlayout: |\n  ....\n  .#..\n  ....\n"


def error_of(text: str) -> str:
    with pytest.raises(MapError) as info:
        parse_map(text.encode(), "m.yaml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("m.yaml")
    return message


def test_rules1_a_good_map_loads_with_defaults():
    m = parse_map(GOOD, "m.yaml")
    assert (m.width, m.height, m.free_cells) == (4, 3, 11)
    assert (m.attack_range, m.vision_range, m.max_steps) == (6.0, 32.0, 200)
    assert m.walls[1, 1] and not m.walls[0, 0]
    assert m.spawn_rule == "anywhere"


def test_rules1_not_yaml_names_line_and_column():
    assert error_of("name: t\nlayout: [\n").startswith("m.yaml:")
    assert "not valid YAML" in error_of("name: t\n  bad: : :\n")


def test_rules1_not_a_mapping():
    assert "mapping" in error_of("- a\n- b\n")


def test_rules1_unknown_key_names_its_line():
    msg = error_of("name: t\ncolour: red\nlayout: |\n  ....\n  ....\n")
    assert msg.startswith("m.yaml:2:1:") and "colour" in msg


@pytest.mark.parametrize("missing", ["name", "layout"])
def test_rules1_missing_required_key(missing):
    text = "name: t\nlayout: |\n  ....\n  ....\n"
    text = "\n".join(line for line in text.splitlines() if not line.startswith(missing))
    if missing == "layout":
        text = "name: t\n"
    assert f"missing required key '{missing}'" in error_of(text)


def test_rules1_bad_name():
    assert "must match" in error_of("name: Big Map\nlayout: |\n  ....\n  ....\n")


def test_rules1_rows_of_different_lengths_name_the_line():
    msg = error_of("name: t\nlayout: |\n  ....\n  ...\n  ....\n")
    assert msg.startswith("m.yaml:4:") and "row 1 has 3 characters" in msg


def test_rules1_an_empty_layout_row_is_named():
    msg = error_of("name: t\nlayout: |\n\n  ....\n  ....\n")
    assert msg.startswith("m.yaml:3:") and "row 0 is empty" in msg


def test_rules1_unknown_character_names_line_and_column():
    msg = error_of("name: t\nlayout: |\n  ....\n  ..x.\n")
    assert msg.startswith("m.yaml:4:5:") and "'x'" in msg


def test_rules1_too_few_free_cells():
    assert "at least 4" in error_of("name: t\nlayout: |\n  ..##\n  .###\n")


def test_rules1_too_few_spawn_cells():
    assert "blue spawn zone has 1" in error_of("name: t\nlayout: |\n  b...\n  rr..\n")
    assert "red spawn zone has 0" in error_of("name: t\nlayout: |\n  bb..\n  ....\n")


def test_rules1_free_cells_must_be_one_4_connected_region():
    # diagonal contact does not connect
    msg = error_of("name: t\nlayout: |\n  ...#.\n  ..#..\n  ...#.\n")
    assert "cut off" in msg and msg.startswith("m.yaml:")
    assert "free cell (4, 0) is cut off" in msg and msg.startswith("m.yaml:3:7:")


def disconnected_by_labels(free: np.ndarray) -> tuple[int, int] | None:
    """The definition, by scipy's labelling of 4-connected regions (the loader needs no scipy)."""
    from scipy.ndimage import label

    labels, count = label(free)
    if count <= 1:
        return None
    ys, xs = np.nonzero(free & (labels != labels[free][0]))
    return int(xs[0]), int(ys[0])


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 16).flatmap(
        lambda w: st.lists(
            st.lists(st.integers(0, 5), min_size=w, max_size=w), min_size=1, max_size=16
        )
    ),
    st.integers(0, 6),
)
def test_rules1_the_cut_off_cell_named_is_the_first_outside_the_first_region(rows, density):
    free = np.array(rows) >= density
    assert _disconnected_cell(free) == disconnected_by_labels(free)


@pytest.mark.parametrize(
    "key,value",
    [
        ("attack_range", 0),
        ("vision_range", -1),
        ("max_steps", 0),
        ("max_steps", 2.5),
        ("attack_range", "far"),
    ],
)
def test_rules1_non_positive_ranges_and_steps(key, value):
    msg = error_of(f"name: t\n{key}: {value}\nlayout: |\n  ....\n  ....\n")
    assert key in msg and msg.startswith("m.yaml:2:")


def test_rules1_safe_load_only():
    assert "not valid YAML" in error_of("name: !!python/object/apply:os.system ['true']\n")


def test_rules1_spawn_zones():
    m = parse_map(b"name: t\nlayout: |\n  bb..\n  ..rr\n", "m.yaml")
    assert m.blue_spawn.tolist() == [[0, 0], [1, 0]]
    assert m.red_spawn.tolist() == [[2, 1], [3, 1]]


def test_rules1_outside_the_layout_is_wall():
    from tests.conftest import make_arena

    a = make_arena("...\n...")
    assert a.move[a.cell_id[0, 0], 1] == a.cell_id[0, 0]  # up, off the map: stay
    assert a.move[a.cell_id[0, 0], 3] == a.cell_id[0, 0]


def test_unknown_map_lists_the_shipped_ones():
    with pytest.raises(UnknownMapError, match="icra2019"):
        resolve_map("nowhere")


def test_shipped_maps_are_valid():
    names = shipped_maps()
    assert {"icra2019", "icra2019-start", "open"} <= set(names)
    for name in names:
        assert load_map(name).name == name


def test_icra2019_is_the_2019_arena():
    m = load_map("icra2019")
    assert (m.width, m.height) == (32, 20)
    expected = set()
    for cols, rows in [
        ([13], range(16, 20)),
        ([18], range(0, 4)),
        (range(14, 18), range(9, 11)),
        (range(5, 9), [4]),
        (range(23, 27), [15]),
        ([6], range(10, 14)),
        ([25], range(6, 10)),
    ]:
        expected |= {(c, r) for c in cols for r in rows}
    ys, xs = np.nonzero(m.walls)
    assert set(zip(xs.tolist(), ys.tolist(), strict=True)) == expected
    assert np.array_equal(m.walls, m.walls[::-1, ::-1])  # point-symmetric
    assert m.spawn_rule == "anywhere"


def test_icra2019_start_zones_are_the_corners():
    m = load_map("icra2019-start")
    blue = {tuple(c) for c in m.blue_spawn.tolist()}
    red = {tuple(c) for c in m.red_spawn.tolist()}
    assert len(blue) == len(red) == 32
    assert all(y < 4 and (x < 4 or x >= 28) for x, y in blue)
    assert all(y >= 16 and (x < 4 or x >= 28) for x, y in red)
    assert np.array_equal(m.walls, load_map("icra2019").walls)


def test_open_map_has_no_walls():
    assert load_map("open").free_cells == 640


def test_cli_maps_lists_the_shipped_maps():
    import json

    from typer.testing import CliRunner

    from arena_cli.cli.app import app

    result = CliRunner().invoke(app, ["maps", "--json"])
    assert result.exit_code == 0
    rows = {r["name"]: r for r in json.loads(result.output)}
    assert rows["icra2019"]["free_cells"] == 608 and rows["icra2019"]["spawn"] == "anywhere"
    assert rows["icra2019-start"]["spawn"].startswith("zones")
    assert CliRunner().invoke(app, ["maps"]).exit_code == 0


def test_cli_map_show_draws_and_validates(tmp_path):
    from typer.testing import CliRunner

    from arena_cli.cli.app import app

    runner = CliRunner()
    good = runner.invoke(app, ["map", "show", "icra2019-start"])
    assert good.exit_code == 0 and "valid" in good.output and "bbbb" in good.output
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nlayout: |\n  ....\n  ...\n")
    result = runner.invoke(app, ["map", "show", str(bad)])
    assert result.exit_code == 1
    lines = [x for x in result.output.splitlines() if x.strip()]
    assert len(lines) == 1 and f"{bad}:4:" in lines[0]
