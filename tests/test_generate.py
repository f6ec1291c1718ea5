"""Generated maps (docs/maps.md): `arena map generate` and `--map gen:N` / `gen:A..B` give the
same bytes for the same seed and options, and every map is valid and symmetric."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arena_cli.base.errors import UsageError
from arena_cli.base.limits import MAX_RANGE
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import match_spawn
from arena_cli.world.arena import build_arena
from arena_cli.world.generate import (
    GENERATOR_VERSION,
    TEST_SUITE,
    TRAIN_SUITE,
    GeneratorOptions,
    Shape,
    Spawn,
    Symmetry,
    expand_suites,
    generate,
    options_from,
)
from arena_cli.world.mapfile import load_map, parse_map
from tests.helpers import invoke, one_error_line

OPTIONS = st.builds(
    GeneratorOptions,
    width=st.integers(12, 48),
    height=st.integers(10, 32),
    density=st.sampled_from([0.0, 0.05, 0.08, 0.12]),
    shapes=st.sampled_from([(Shape.BARS,), (Shape.BLOCKS,), (Shape.BARS, Shape.BLOCKS)]),
    symmetry=st.sampled_from(list(Symmetry)),
    spawn=st.sampled_from(list(Spawn)),
    attack_range=st.sampled_from([2.0, 4.0, 6.0]),
)


def mirrored(options: GeneratorOptions, walls: np.ndarray) -> np.ndarray:
    return walls[::-1, ::-1] if options.symmetry is Symmetry.POINT else walls[:, ::-1]


@settings(max_examples=200, deadline=None)  # hundreds of seeds, and options around them
@given(seed=st.integers(0, 2**63 - 1), options=OPTIONS)
def test_every_generated_map_is_valid_symmetric_and_the_same_twice(seed, options):
    raw = generate(seed, options)
    assert generate(seed, options) == raw
    spec = parse_map(raw, "g")  # connected, spawn zones of free cells, every key in range
    assert (spec.width, spec.height) == (options.width, options.height)
    assert np.array_equal(spec.walls, mirrored(options, spec.walls))
    assert spec.walls.mean() >= options.density - 1e-9
    zones = spec.spawn_rule != "anywhere"
    assert zones == (options.spawn is Spawn.CORNERS)
    description = spec.description
    assert f"generator {GENERATOR_VERSION}" in description and f"seed {seed}" in description
    assert options.described() in description
    match_spawn(build_arena(spec), match_seed(0, 0, 0))  # a spawn without a 2 vs 1 exists


def test_the_default_suites_are_valid_and_disjoint():
    assert not set(TEST_SUITE) & set(TRAIN_SUITE) and len(TEST_SUITE) >= 50
    hashes = set()
    for seed in [*TEST_SUITE, *list(TRAIN_SUITE)[:10]]:
        spec = load_map(f"gen:{seed}")
        assert spec.name == f"gen-{seed}"
        match_spawn(build_arena(spec), match_seed(0, 0, 0))
        hashes.add(spec.sha256)
    assert len(hashes) == len(TEST_SUITE) + 10  # no two maps alike


def test_suites_expand_in_order_and_bad_ranges_are_one_line():
    assert expand_suites(["icra2019", "gen:3..5", "gen:9"]) == (
        "icra2019",
        "gen:3",
        "gen:4",
        "gen:5",
        "gen:9",
    )
    for bad in ("gen:5..2", "gen:0..10000"):
        with pytest.raises(UsageError, match="a range gen:A..B needs A <= B"):
            expand_suites([bad])


@pytest.mark.parametrize(
    "args,message",
    [
        (("32by20", 0.08, "bars", "point", "corners"), "--size must be WIDTHxHEIGHT"),
        (("4x4", 0.08, "bars", "point", "corners"), "--size must give sides from 8"),
        (("32x20", 0.5, "bars", "point", "corners"), "--density must be from 0 to 0.3"),
        (("32x20", 0.08, "rings", "point", "corners"), "--shapes takes bars, blocks or both"),
        (("32x20", 0.08, "bars", "spiral", "corners"), "--symmetry must be one of point"),
        (("32x20", 0.08, "bars", "point", "edges"), "--spawn must be one of corners"),
        # refused before drawing: such a map took minutes and gigabytes, then was refused
        (("512x512", 0.3, "bars", "point", "corners"), "leaves at least 183,484 free cells"),
    ],
)
def test_bad_generator_options_are_one_line(args, message):
    with pytest.raises(UsageError, match=message):
        options_from(*args, 6.0, 32.0, 200)


@settings(max_examples=40, deadline=None)
@given(st.floats(min_value=0, max_value=MAX_RANGE, exclude_min=True))
def test_a_generated_maps_ranges_read_back_as_the_numbers_given(x):
    # 1e-05 was written as such, which YAML reads as text: the map could not be read back
    options = GeneratorOptions(attack_range=min(x, 2.0), vision_range=x, spawn=Spawn.ANYWHERE)
    spec = parse_map(generate(0, options), "g")
    assert (spec.attack_range, spec.vision_range) == (min(x, 2.0), x)


@pytest.mark.parametrize(
    "name", ["gen:-1", "gen:a", "gen:1,2", "gen:", "gen:9223372036854775808", "gen:\u0661"]
)
def test_a_generated_map_name_that_is_no_seed_says_how_to_write_one(name):
    # these named --seed, which nobody gave, or said only "a file path or a shipped name";
    # a seed in another script's digits was taken
    with pytest.raises(UsageError, match="a generated map is gen:N, N a seed from 0 to 2"):
        load_map(name)


def test_the_generators_other_limits(tmp_path):
    with pytest.raises(UsageError, match="--max-steps must be from 1 to 100,000, got 0"):
        options_from("32x20", 0.08, "bars", "point", "corners", 6.0, 32.0, 0)
    last = str(2**63 - 1)
    past = invoke("map", "generate", "--seed", last, "--count", "2", "--out", str(tmp_path / "d"))
    assert past.exit_code == 2 and "runs past the last seed" in one_error_line(past)


def test_map_generate_writes_the_bytes_of_gen_n(tmp_path):
    one = tmp_path / "one.yaml"
    assert invoke("map", "generate", "--seed", "7", "--out", str(one)).exit_code == 0
    assert one.read_bytes() == generate(7)
    folder = tmp_path / "suite"
    result = invoke("map", "generate", "--seed", "3", "--count", "3", "--out", str(folder))
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in folder.iterdir()) == ["gen-3.yaml", "gen-4.yaml", "gen-5.yaml"]
    assert (folder / "gen-4.yaml").read_bytes() == generate(4)
    # a file that exists is kept unless --overwrite
    again = invoke("map", "generate", "--seed", "8", "--out", str(one))
    assert again.exit_code == 2 and one.read_bytes() == generate(7)
    mirror = invoke("map", "generate", "--out", str(tmp_path / "m.yaml"), "--symmetry", "mirror")
    assert mirror.exit_code == 0
    wide = invoke("map", "generate", "--out", str(tmp_path / "w.yaml"), "--attack-range", "40")
    assert wide.exit_code == 2 and "reaches across the spawn corners" in one_error_line(wide)


def test_a_run_and_a_tournament_play_generated_maps_and_record_them(tmp_path):
    run = tmp_path / "run"
    args = ("--rounds", "1", "--matches", "10", "--quiet", "--out", str(run))
    assert (
        invoke("run", "--blue", "astar", "--red", "random", "--map", "gen:4", *args).exit_code == 0
    )
    recorded = json.loads((run / "run.json").read_text())["map"]
    assert recorded["source"] == "gen:4" and recorded["sha256"] == load_map("gen:4").sha256
    # a command that draws one map refuses a suite (exit 1: an invalid map, as map show has it)
    suite = invoke("map", "show", "gen:0..2")
    assert suite.exit_code == 1 and "is a suite of generated maps" in one_error_line(suite)
    tour = tmp_path / "tour"
    result = invoke(
        "tournament",
        "stop",
        "random",
        "--map",
        "gen:1..2",
        "--pairs",
        "3",
        "--quiet",
        "--out",
        str(tour),
    )
    assert result.exit_code == 0, result.output
    info = json.loads((tour / "tournament.json").read_text())
    assert info["settings"]["maps"] == ["gen:1", "gen:2"]
    assert [m["name"] for m in info["maps"]] == ["gen-1", "gen-2"]
    rows = (tour / "pairings.csv").read_text().splitlines()[1:]
    assert [r.split(",")[0] for r in rows] == ["gen-1", "gen-2"]


def test_a_folder_or_a_glob_is_a_suite_of_its_map_files(tmp_path):
    for seed in (3, 1, 2):
        (tmp_path / f"gen-{seed}.yaml").write_bytes(generate(seed))
    (tmp_path / "notes.txt").write_text("not a map")
    files = [str(tmp_path / f"gen-{s}.yaml") for s in (1, 2, 3)]
    assert expand_suites([str(tmp_path)]) == tuple(files)
    assert expand_suites([str(tmp_path / "gen-[12].yaml")]) == tuple(files[:2])
    with pytest.raises(UsageError, match="no file matches"):
        expand_suites([str(tmp_path / "none-*.yaml")])
    # a file is itself though its name reads as a glob, and .YAML is a map file too
    odd = tmp_path / "odd"
    odd.mkdir()
    (odd / "map[1].yaml").write_bytes(generate(1))
    (odd / "B.YAML").write_bytes(generate(2))
    assert expand_suites([str(odd / "map[1].yaml")]) == (str(odd / "map[1].yaml"),)
    assert expand_suites([str(odd)]) == (str(odd / "B.YAML"), str(odd / "map[1].yaml"))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(UsageError, match="holds no .yaml file"):
        expand_suites([str(empty)])
