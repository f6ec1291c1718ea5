"""Map suites everywhere (docs/maps.md#suites-everywhere): a tournament's per-map standings and
crosstables, a run, a duel, a baseline and plot-paths over several maps; the same files on
any workers and after a resume, and single-map outputs as they were."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tests.helpers import invoke, one_error_line

SUITE = "gen:1..2"  # two small generated maps: gen-1 and gen-2


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def tournament(out: Path, *extra: str):
    return invoke(
        "tournament",
        "stop",
        "random",
        "scripted:focus",
        "--pairs",
        "10",
        "--seed",
        "3",
        "--bootstrap",
        "50",
        "--quiet",
        "--out",
        str(out),
        *extra,
    )


@pytest.fixture(scope="module")
def suite_tournament(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite") / "t"
    result = tournament(out, "--map", SUITE, "--crosstable-per-map")
    assert result.exit_code == 0, result.output
    return out


# -- 1. a tournament, map by map ----------------------------------------------------------------


def test_each_maps_standings_are_that_maps_own_tournament(suite_tournament, tmp_path):
    by_map = rows(suite_tournament / "standings-by-map.csv")
    assert [r["map"] for r in by_map] == ["gen-1"] * 3 + ["gen-2"] * 3
    alone = tmp_path / "gen-2"
    assert tournament(alone, "--map", "gen:2").exit_code == 0
    # the same pairs, seed and bootstrap on that map alone: the same ratings and intervals
    mine = [{k: v for k, v in r.items() if k != "map"} for r in by_map if r["map"] == "gen-2"]
    assert mine == rows(alone / "standings.csv")
    # a tournament on one map writes what it wrote before: no per-map files
    assert not (alone / "standings-by-map.csv").exists() and not (alone / "crosstables").exists()
    files = json.loads((alone / "tournament.json").read_text())["files"]
    assert files == [
        "matches.csv",
        "pairings.csv",
        "standings.csv",
        "crosstable.csv",
        "crosstable.png",
    ]


def test_the_crosstable_is_drawn_per_map_on_request(suite_tournament):
    for name in ("gen-1", "gen-2"):
        assert (suite_tournament / "crosstables" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    files = json.loads((suite_tournament / "tournament.json").read_text())["files"]
    assert files[-3:] == ["crosstable.png", "crosstables/gen-1.png", "crosstables/gen-2.png"]
    assert "standings-by-map.csv" in files


def test_per_map_crosstables_on_one_map_are_refused(tmp_path):
    result = tournament(tmp_path / "one", "--map", "gen:3", "--crosstable-per-map")
    assert result.exit_code == 2
    assert "this tournament has one map" in one_error_line(result)
    assert not (tmp_path / "one").exists()


def test_the_terminal_names_each_policys_worst_and_best_map(tmp_path):
    result = tournament(tmp_path / "t", "--map", SUITE)
    assert result.exit_code == 0
    loud = invoke(
        "tournament",
        "stop",
        "random",
        "--pairs",
        "3",
        "--map",
        SUITE,
        "--out",
        str(tmp_path / "loud"),
    )
    assert loud.exit_code == 0, loud.output
    assert "per map, worst to best" in loud.output and "(gen-1)" in loud.output


def test_a_suite_tournament_is_the_same_on_two_workers_and_after_a_resume(
    suite_tournament, tmp_path, plugins
):
    two = tmp_path / "w2"
    assert tournament(two, "--map", SUITE, "--crosstable-per-map", "--workers", "2").exit_code == 0
    for name in ("matches.csv", "pairings.csv", "standings.csv", "standings-by-map.csv"):
        assert (two / name).read_bytes() == (suite_tournament / name).read_bytes(), name
    # interrupt:N stands still like stop and presses Ctrl-C on its Nth batch
    full, cut = tmp_path / "full", tmp_path / "cut"
    extra = ("--map", SUITE)
    base = ["random", "--pairs", "10", "--seed", "2", "--bootstrap", "20", "--quiet"]
    ok = invoke("tournament", "stop", *base, *extra, "--out", str(full))
    assert ok.exit_code == 0, ok.output
    stopped = invoke("tournament", "interrupt:3", *base, *extra, "--out", str(cut))
    assert stopped.exit_code == 130, stopped.output
    assert (cut / "standings-by-map.csv").is_file()  # a stopped one writes it too, quickly
    resumed = invoke("tournament", "--resume", str(cut), "--quiet", "--crosstable-per-map")
    assert resumed.exit_code == 0, resumed.output
    for name in ("matches.csv", "pairings.csv", "standings-by-map.csv"):
        assert (cut / name).read_text().replace("interrupt:3", "stop") == (
            (full / name).read_text()
        ), name
    assert (cut / "crosstables" / "gen-2.png").is_file()


# -- 2. a run over a suite ----------------------------------------------------------------------

# two rounds of two chunks (100 and 10 matches) on each map
RUN = ("--red", "random", "--map", SUITE, "--rounds", "2", "--matches", "110")


def run(out: Path, blue: str = "stop", *extra: str):
    return invoke("run", "--blue", blue, *RUN, "--seed", "5", "--out", str(out), "--quiet", *extra)


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite") / "run"
    result = run(out, "stop", "--trace")
    assert result.exit_code == 0, result.output
    return out


def test_a_run_over_a_suite_plays_the_same_rounds_and_seeds_on_each_map(suite_run, tmp_path):
    matches = rows(suite_run / "matches.csv")
    assert list(matches[0]) == ["map", "round", "match", "seed", "outcome", "steps",
                                "blue_success", "red_success"]  # fmt: skip
    on = {m: [r for r in matches if r["map"] == m] for m in ("gen-1", "gen-2")}
    assert [len(v) for v in on.values()] == [220, 220]
    assert [r["seed"] for r in on["gen-1"]] == [r["seed"] for r in on["gen-2"]]
    # each map's rows are that map's own run, with its map in front
    alone = tmp_path / "gen-2"
    result = invoke(
        "run", "--blue", "stop", *RUN[:2], "--map", "gen:2", *RUN[4:], "--seed", "5",
        "--out", str(alone), "--quiet", "--trace",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    body = (alone / "matches.csv").read_text().splitlines()[1:]
    assert [",".join(list(r.values())[1:]) for r in on["gen-2"]] == body
    mine = [json.loads(x) for x in (suite_run / "trace.jsonl").read_text().splitlines()]
    theirs = [json.loads(x) for x in (alone / "trace.jsonl").read_text().splitlines()]
    assert [{k: v for k, v in x.items() if k != "map"} for x in mine[220:]] == theirs
    assert {x["map"] for x in mine[220:]} == {"gen-2"}


def test_a_suites_summary_has_each_maps_rounds_and_pooled_row_then_all(suite_run, tmp_path):
    summary = rows(suite_run / "summary.csv")
    assert [(r["map"], r["round"]) for r in summary] == [
        ("gen-1", "0"),
        ("gen-1", "1"),
        ("gen-1", "all"),
        ("gen-2", "0"),
        ("gen-2", "1"),
        ("gen-2", "all"),
        ("all", "all"),
    ]
    assert int(summary[-1]["matches"]) == 440
    wins = sum(int(r["blue_successes"]) for r in summary if r["round"] == "all" != r["map"])
    assert int(summary[-1]["blue_successes"]) == wins
    info = json.loads((suite_run / "run.json").read_text())
    assert "map" not in info and [m["name"] for m in info["maps"]] == ["gen-1", "gen-2"]
    assert [m["source"] for m in info["maps"]] == ["gen:1", "gen:2"]
    assert all(len(m["sha256"]) == 64 for m in info["maps"])
    assert info["settings"]["map"] == SUITE and info["settings"]["maps"] == ["gen:1", "gen:2"]


def test_a_run_on_one_map_keeps_its_run_json_keys(tmp_path):
    out = tmp_path / "one"
    result = invoke("run", "--blue", "stop", "--red", "random", "--map", "gen:3..3",
                    "--rounds", "1", "--matches", "4", "--out", str(out), "--quiet")  # fmt: skip
    assert result.exit_code == 0, result.output
    info = json.loads((out / "run.json").read_text())
    assert "maps" not in info and "maps" not in info["settings"]
    assert info["map"]["source"] == "gen:3" and info["settings"]["map"] == "gen:3"
    assert (out / "matches.csv").read_text().startswith("round,match,")


def test_a_suite_run_is_the_same_on_two_workers_and_after_a_resume(suite_run, tmp_path, plugins):
    two = tmp_path / "w2"
    assert run(two, "stop", "--trace", "--workers", "2").exit_code == 0
    for name in ("matches.csv", "summary.csv", "trace.jsonl"):
        assert (two / name).read_bytes() == (suite_run / name).read_bytes(), name
    # interrupt:N stands still like stop and presses Ctrl-C on its Nth batch: on gen-2 here
    cut = tmp_path / "cut"
    stopped = run(cut, "interrupt:5", "--trace")
    assert stopped.exit_code == 130, stopped.output
    assert json.loads((cut / "run.json").read_text())["status"] == "interrupted"
    resumed = invoke("run", "--resume", str(cut), "--quiet")
    assert resumed.exit_code == 0, resumed.output
    for name in ("matches.csv", "summary.csv", "trace.jsonl"):
        assert (cut / name).read_bytes() == (suite_run / name).read_bytes(), name


@pytest.fixture
def cut_folder_suite(tmp_path, plugins):
    """A run over a folder of two maps, stopped on its second map: its folder."""
    folder = tmp_path / "maps"
    made = invoke("map", "generate", "--seed", "1", "--count", "2", "--out", str(folder))
    assert made.exit_code == 0, made.output
    cut = tmp_path / "cut"
    given = ("--red", "random", "--map", str(folder), "--rounds", "2", "--matches", "20")
    stopped = invoke("run", "--blue", "interrupt:3", *given, "--out", str(cut), "--quiet")
    assert stopped.exit_code == 130, stopped.output
    return cut


def edit_maps(cut: Path, edit) -> None:
    info = json.loads((cut / "run.json").read_text())
    edit(info["maps"])
    (cut / "run.json").write_text(json.dumps(info))


def swapped(maps):
    maps[0], maps[1] = maps[1], maps[0]


def twice(maps):
    maps[1] = dict(maps[0])


def elsewhere(maps):
    maps[1]["source"] = "gen:5"  # no file: it was read by its settings' name


@pytest.mark.parametrize("edit", [swapped, twice, elsewhere])
def test_a_resume_refuses_map_records_edited_to_fit_no_settings(cut_folder_suite, edit):
    # a swap of the maps' records passed every check and wrote one map's matches under the
    # other's name; a record copied over another played one map twice
    cut = cut_folder_suite
    edit_maps(cut, edit)
    before = {p.name: p.read_bytes() for p in cut.iterdir() if p.is_file()}
    resumed = invoke("run", "--resume", str(cut), "--quiet")
    assert resumed.exit_code == 2, resumed.output
    assert "in its map records; the two disagree" in one_error_line(resumed)
    assert {p.name: p.read_bytes() for p in cut.iterdir() if p.is_file()} == before
    shown = invoke("replay", str(cut), "--match", "gen-1:0:0", "--out", str(cut.parent / "m.gif"))
    assert shown.exit_code == 2 and "the two disagree" in one_error_line(shown)


def test_a_resume_names_a_map_gone_since_as_the_jobs_own(cut_folder_suite):
    cut = cut_folder_suite
    gone = cut.parent / "maps" / "gen-2.yaml"
    gone.unlink()
    resumed = invoke("run", "--resume", str(cut), "--quiet")
    assert resumed.exit_code == 2, resumed.output
    line = one_error_line(resumed)
    assert f"run.json: the job's map {gone}: map file {gone} not found" in line


def test_replay_picks_the_matchs_own_map_and_report_refuses_a_suite(suite_run, tmp_path):
    gif = tmp_path / "m.gif"
    result = invoke("replay", str(suite_run), "--match", "gen-2:1:4", "--out", str(gif))
    assert result.exit_code == 0, result.output
    assert "gen-2 round 1 match 4" in result.output and gif.read_bytes()[:3] == b"GIF"
    plain = invoke("replay", str(suite_run), "--match", "1:4", "--out", str(gif))
    assert plain.exit_code == 2 and "name the map too" in one_error_line(plain)
    report = invoke("report", str(suite_run), "--out", str(tmp_path / "r.html"))
    assert report.exit_code == 2 and "arena report draws a run on one map" in one_error_line(report)


def test_replay_from_the_seed_plays_the_match_on_its_own_map(tmp_path):
    out = tmp_path / "r"
    small = ("--red", "random", "--map", SUITE, "--rounds", "1", "--matches", "4")
    assert invoke("run", "--blue", "astar", *small, "--out", str(out), "--quiet").exit_code == 0
    # no trace: the match is played again, and must end as matches.csv says on its own map
    result = invoke("replay", str(out), "--match", "gen-2:0:3", "--out", str(tmp_path / "x.gif"))
    assert result.exit_code == 0, result.output
    assert "replayed from its seed" in result.output


def test_maps_with_different_max_steps_need_max_steps(tmp_path):
    from arena_cli.world.generate import generate

    for name, steps in (("a", 200), ("b", 150)):
        raw = generate(1).decode().replace("name: gen-1", f"name: {name}")
        (tmp_path / f"{name}.yaml").write_text(raw.replace("max_steps: 200", f"max_steps: {steps}"))
    args = ("run", "--blue", "stop", "--red", "random", "--map", str(tmp_path), "--rounds", "1")
    result = invoke(*args, "--matches", "2", "--out", str(tmp_path / "o"), "--quiet")
    assert result.exit_code == 2 and "give --max-steps" in one_error_line(result)
    ok = invoke(*args, "--matches", "2", "--max-steps", "50", "--out", str(tmp_path / "o2"))
    assert ok.exit_code == 0, ok.output


# -- 3. a duel, map by map ----------------------------------------------------------------------


def duel(out: Path, *extra: str):
    args = ("scripted:focus", "random", "--pairs", "10", "--seed", "1", "--quiet")
    return invoke("duel", *args, "--out", str(out), *extra)


def test_a_suite_duel_writes_each_maps_row_and_the_pooled_one(tmp_path):
    out = tmp_path / "d"
    assert duel(out, "--map", SUITE).exit_code == 0
    table = rows(out / "by-map.csv")
    assert [r["map"] for r in table] == ["gen-1", "gen-2", "all"]
    info = json.loads((out / "duel.json").read_text())
    pooled = table[-1]
    assert int(pooled["pairs"]) == info["pairs"] == 20
    assert float(pooled["a_score"]) == info["score"]
    assert float(pooled["elo"]) == pytest.approx(info["elo"], rel=1e-5)
    for k in ("pairs_0", "pairs_1", "pairs_2", "matches", "draws"):
        assert int(pooled[k]) == sum(int(r[k]) for r in table[:-1]), k
    # the same files on two workers; a duel on one map writes no by-map.csv
    two = tmp_path / "w2"
    assert duel(two, "--map", SUITE, "--workers", "2").exit_code == 0
    for name in ("matches.csv", "by-map.csv"):
        assert (two / name).read_bytes() == (out / name).read_bytes(), name
    one = tmp_path / "one"
    assert duel(one, "--map", "gen:1").exit_code == 0 and not (one / "by-map.csv").exists()


# -- 4. a baseline over a suite -------------------------------------------------------------------


def test_a_baseline_over_a_suite_compares_each_map_and_the_pool(tmp_path):
    import yaml

    from tests.helpers import _baseline

    path = _baseline(tmp_path, map=SUITE, matches=12)
    assert invoke("check", str(path), "--update", "--workers", "2").exit_code == 0
    outcomes = tmp_path / "base.stop-vs-random.csv"
    lines = outcomes.read_text().splitlines()
    assert lines[0] == "map,round,match,seed,blue_success,red_success,outcome"
    assert [x.split(",")[0] for x in lines[1:]] == ["gen-1"] * 12 + ["gen-2"] * 12
    same = invoke("check", str(path), "--strict", "--report", str(tmp_path / "r.json"))
    assert same.exit_code == 0, same.output
    verdicts = json.loads((tmp_path / "r.json").read_text())["verdicts"]
    assert [(v["map"], v["team"], v["matches"]) for v in verdicts] == [
        ("all", "blue", 24),
        ("all", "red", 24),
        ("gen-1", "blue", 12),
        ("gen-1", "red", 12),
        ("gen-2", "blue", 12),
        ("gen-2", "red", 12),
    ]
    # a blue that stands still now: worse on the pool, and each map says so too
    data = yaml.safe_load(path.read_text())
    data["matchups"][0]["blue"] = "stop"
    path.write_text(yaml.safe_dump(data))
    worse = invoke("check", str(path))
    assert worse.exit_code == 1
    line = one_error_line(worse)
    assert "stop vs random (blue)" in line and "stop vs random on gen-" in line


def test_a_single_map_baseline_reports_as_it_did(tmp_path):
    from tests.helpers import _baseline

    path = _baseline(tmp_path, map="gen:1", matches=6)
    assert invoke("check", str(path), "--update").exit_code == 0
    assert (tmp_path / "base.stop-vs-random.csv").read_text().startswith("round,match,")
    result = invoke("check", str(path), "--report", str(tmp_path / "r.json"))
    assert result.exit_code == 0, result.output
    assert all("map" not in v for v in json.loads((tmp_path / "r.json").read_text())["verdicts"])


# -- 5. plot-paths over a suite -------------------------------------------------------------------


def test_plot_paths_draws_one_figure_a_map_and_refuses_a_spawn_for_several(tmp_path):
    out = tmp_path / "p.png"
    result = invoke(
        "plot-paths", "--blue", "astar", "--map", SUITE, "--seed", "2", "--out", str(out)
    )
    assert result.exit_code == 0, result.output
    assert not out.exists()
    for name in ("gen-1", "gen-2"):
        assert (tmp_path / f"p-{name}.png").read_bytes()[:4] == b"\x89PNG"
        assert (tmp_path / f"p-{name}.csv").read_text().startswith("policy,robot,step,x,y")
    alone = tmp_path / "one.png"
    assert invoke("plot-paths", "--blue", "astar", "--map", "gen:2", "--seed", "2",
                  "--out", str(alone)).exit_code == 0  # fmt: skip
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "p-gen-2.csv").read_bytes()
    spawn = invoke("plot-paths", "--blue", "astar", "--map", SUITE, "--spawn", "1,1 2,2 3,3 4,4",
                   "--out", str(tmp_path / "s.png"))  # fmt: skip
    assert spawn.exit_code == 2 and "--spawn names cells of one map" in one_error_line(spawn)


# -- 6. what a suite job keeps, and bad input ---------------------------------------------------


def plot(out: Path, *extra: str):
    args = ("--blue", "astar", "--steps", "30", "--out", str(out), "--overwrite", *extra)
    return invoke("plot-paths", "--map", "gen:3", *args)


def test_plot_paths_never_writes_over_a_suite_jobs_own_files(suite_tournament, tmp_path):
    d = tmp_path / "d"
    assert duel(d, "--map", SUITE, "--pairs", "1").exit_code == 0
    kept = {
        p: p.read_bytes() for p in (d / "by-map.csv", suite_tournament / "standings-by-map.csv")
    }
    kept[suite_tournament / "crosstables" / "gen-1.png"] = b""
    for out in (
        d / "by-map.png",
        suite_tournament / "standings-by-map.png",
        suite_tournament / "crosstables" / "gen-1.png",
        suite_tournament / "crosstables" / "x.png",
    ):
        result = plot(out)
        assert result.exit_code == 2, out
        assert "would replace a file of the job folder" in one_error_line(result)
    for path, data in kept.items():
        assert not data or path.read_bytes() == data
    assert not (suite_tournament / "crosstables" / "x.png").exists()


def named_maps(folder: Path, *names: str) -> Path:
    """A folder of small generated maps, each with the `name:` given (gen:1, gen:2, ...)."""
    from arena_cli.world.generate import generate

    folder.mkdir()
    for k, name in enumerate(names, 1):
        raw = generate(k).decode().replace(f"name: gen-{k}", f"name: {name}")
        (folder / f"m{k}.yaml").write_text(raw)
    return folder


def test_a_map_named_all_is_told_apart_from_the_pool(tmp_path):
    maps = named_maps(tmp_path / "maps", "all", "other")
    out = tmp_path / "r"
    result = invoke("run", "--blue", "stop", "--red", "random", "--map", str(maps),
                    "--rounds", "1", "--matches", "2", "--out", str(out), "--quiet")  # fmt: skip
    assert result.exit_code == 0, result.output
    labels = [r["map"] for r in rows(out / "summary.csv")]
    assert labels[0].startswith("all@") and len(labels[0]) == 12
    assert labels[1:] == [labels[0], "other", "other", "all"]
    d = tmp_path / "d"
    assert duel(d, "--map", str(maps), "--pairs", "1").exit_code == 0
    assert [r["map"] for r in rows(d / "by-map.csv")] == [labels[0], "other", "all"]


def test_a_repeated_map_is_refused_by_run_and_plot_paths(tmp_path):
    out = tmp_path / "r"
    twice = ("--map", "gen:0..1", "--map", "gen:1")
    result = invoke("run", "--blue", "stop", "--red", "random", *twice, "--rounds", "1",
                    "--matches", "1", "--out", str(out))  # fmt: skip
    assert result.exit_code == 2 and "--map is given 2 times" in one_error_line(result)
    assert not out.exists()
    png = tmp_path / "p.png"
    result = invoke("plot-paths", "--blue", "astar", "--map", "gen:1", "--map", "gen:2",
                    "--out", str(png))  # fmt: skip
    assert result.exit_code == 2 and "give --map once" in one_error_line(result)
    assert list(tmp_path.iterdir()) == []


def test_a_baseline_whose_suite_changed_says_which_maps_before_playing(tmp_path, monkeypatch):
    from tests.helpers import _baseline

    monkeypatch.chdir(tmp_path)
    maps = named_maps(tmp_path / "maps", "gen-1", "gen-2", "gen-3")
    path = _baseline(tmp_path, map="maps", matches=2)
    assert invoke("check", str(path), "--update").exit_code == 0

    def refused(*words: str) -> None:
        result = invoke("check", str(path))
        assert result.exit_code == 2, result.output
        line = one_error_line(result)
        assert "played stop vs random" not in result.output  # refused before any play
        assert all(w in line for w in words), line

    (maps / "m3.yaml").rename(tmp_path / "m3.yaml")  # removed
    refused("is not the suite its reference was played on (gone: gen-3)", "--update")
    (tmp_path / "m3.yaml").rename(maps / "m3.yaml")
    m2 = maps / "m2.yaml"
    m2.write_text(m2.read_text().replace("name: gen-2", "name: other"))  # renamed
    refused("(gone: gen-2; new: other)")
    m2.write_text(m2.read_text().replace("name: other", "name: gen-2"))
    named_maps(tmp_path / "more", "gen-4")
    (tmp_path / "more" / "m1.yaml").rename(maps / "m4.yaml")  # added
    refused("(new: gen-4)")
    (maps / "m4.yaml").unlink()
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "sub")  # `maps` is not found from here: one map, not three
    refused("was played on 3 maps (gen-1, gen-2, gen-3)", "no such file or folder from")


def test_a_baseline_on_maps_of_different_max_steps_names_the_matchup(tmp_path):
    from tests.helpers import _baseline

    maps = named_maps(tmp_path / "maps", "a", "b")
    b = maps / "m2.yaml"
    b.write_text(b.read_text().replace("max_steps: 200", "max_steps: 150"))
    path = _baseline(tmp_path, map=str(maps), matches=2)
    result = invoke("check", str(path), "--update")
    assert result.exit_code == 2
    line = one_error_line(result)
    assert f"{path}: matchup 1: map: {maps}: its maps end matches after different" in line
    assert line.endswith("give max_steps: for them all")


def test_a_run_json_whose_settings_and_records_of_the_maps_disagree_is_refused(tmp_path):
    out = tmp_path / "r"
    small = ("--red", "random", "--map", "gen:1..3", "--rounds", "1", "--matches", "2")
    assert invoke("run", "--blue", "stop", *small, "--out", str(out), "--quiet").exit_code == 0
    info = json.loads((out / "run.json").read_text())
    maps = info["settings"]["maps"]
    info["settings"]["maps"] = [maps[1], maps[0], maps[2]]
    (out / "run.json").write_text(json.dumps(info))
    result = invoke("replay", str(out), "--match", "gen-2:0:1", "--out", str(tmp_path / "x.gif"))
    assert result.exit_code == 2
    line = one_error_line(result)
    assert "map 1 of the 3 is gen:2 in its settings but gen:1 in its map records" in line
    assert "changed since the run" not in line and not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("name", ["../../escaped", "Gen-2", "x" * 65, 7])
def test_a_run_json_whose_map_name_is_not_a_map_name_is_refused(tmp_path, name):
    # the recorded name becomes a label, matches.csv's map and a replay's default file name:
    # run.json is read back, so a name no map file could have is refused, not written to
    out = tmp_path / "r"
    small = ("--red", "random", "--map", "gen:1..2", "--rounds", "1", "--matches", "2")
    assert invoke("run", "--blue", "stop", *small, "--out", str(out), "--quiet").exit_code == 0
    info = json.loads((out / "run.json").read_text())
    info["maps"][0]["name"] = name
    (out / "run.json").write_text(json.dumps(info))
    result = invoke("replay", str(out), "--match", "gen-2:0:1", "--out", str(tmp_path / "x.gif"))
    assert result.exit_code == 2, result.output
    assert "no record of the maps it was played on" in one_error_line(result)
    assert not (tmp_path / "x.gif").exists()


def test_a_suite_runs_json_and_csv_print_every_row_of_its_summary(tmp_path):
    small = ("--red", "random", "--map", "gen:0..1", "--rounds", "2", "--matches", "1")
    out = tmp_path / "j"
    result = invoke("run", "--blue", "stop", *small, "--out", str(out), "--json")
    assert result.exit_code == 0, result.output
    text = result.output[result.output.index("[") : result.output.rindex("]") + 1]
    shown = [(r["map"], str(r["round"])) for r in json.loads(text)]
    assert shown == [(r["map"], r["round"]) for r in rows(out / "summary.csv")]
    assert len(shown) == 7
    as_csv = invoke("run", "--blue", "stop", *small, "--out", str(tmp_path / "c"), "--csv")
    assert as_csv.exit_code == 0, as_csv.output
    printed = [x.split(",")[:2] for x in as_csv.output.splitlines() if x.startswith(("gen", "all"))]
    assert [tuple(x) for x in printed] == shown


@pytest.mark.parametrize(
    "row, said",
    [
        (lambda r: r.split(",", 1)[1], "line 2: 7 cells, not the 8 of a run over several maps"),
        (lambda r: "," + r.split(",", 1)[1], "line 2: no map in the first column"),
        (lambda r: "", "line 2: an empty row"),
        (lambda r: "zzz," + r.split(",", 1)[1], "line 2: map 'zzz' is not one of this run's"),
    ],
    ids=["no-map-column", "empty-map", "empty-row", "unknown-map"],
)
def test_a_suite_runs_bad_matches_row_is_named_with_its_problem(tmp_path, row, said):
    out = tmp_path / "r"
    small = ("--red", "random", "--map", SUITE, "--rounds", "1", "--matches", "2")
    assert invoke("run", "--blue", "stop", *small, "--out", str(out), "--quiet").exit_code == 0
    lines = (out / "matches.csv").read_text().splitlines()
    lines[1] = row(lines[1])
    (out / "matches.csv").write_text("\n".join(lines) + "\n")
    result = invoke("replay", str(out), "--match", "gen-2:0:1", "--out", str(tmp_path / "x.gif"))
    assert result.exit_code == 2
    assert said in one_error_line(result)


def test_a_duels_even_map_has_an_elo_of_0_not_a_rounding_error(tmp_path):
    out = tmp_path / "d"
    result = invoke("duel", "stop", "random", "--pairs", "1", "--map", SUITE, "--quiet",
                    "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    table = rows(out / "by-map.csv")
    assert [r["pairs_1"] for r in table] == ["1", "1", "2"]  # every pair even
    assert [r["elo"] for r in table] == ["0", "0", "0"]


def test_the_spread_line_marks_a_rating_that_is_only_a_bound():
    from arena_cli.jobs.map_standings import MapStanding, spread_line
    from arena_cli.jobs.standings import Standing

    def on(label: str, rating: float, bound: str = "") -> MapStanding:
        return MapStanding(
            label, Standing(1, "astar", rating, None, None, 4.0, 4, 1.0, None, bound)
        )

    line = spread_line([on("gen-1", 120.0), on("gen-2", 855.0, "lower")])
    assert line is not None
    assert "astar +120 (gen-1) to +855* (gen-2)" in line
    assert line.endswith("(*: won or lost every match on that map, so the rating is only a bound)")
    plain = spread_line([on("gen-1", 120.0), on("gen-2", 300.0)])
    assert plain is not None and "*" not in plain


def test_standings_by_map_reads_back_as_written(suite_tournament):
    from arena_cli.jobs.map_standings import read_map_standings
    from arena_cli.jobs.standings import standing_row

    path = suite_tournament / "standings-by-map.csv"
    read = read_map_standings(path)
    assert [r.map for r in read] == ["gen-1"] * 3 + ["gen-2"] * 3
    with open(path, newline="") as handle:
        body = list(csv.reader(handle))[1:]
    assert [[r.map, *map(str, standing_row(r.standing))] for r in read] == body


def test_a_suite_baseline_plays_the_chunks_arena_run_plays(tmp_path):
    from arena_cli.jobs import chunks
    from tests.helpers import _baseline

    planned = list(chunks.map_by_map(2, 2, 5, 3, 7))
    assert len(planned) == chunks.n_map_by_map(2, 2, 5, 3) == 8
    assert [(c.matchup, c.round, c.start, c.stop) for c in planned[:3]] == [
        (0, 0, 0, 3), (0, 0, 3, 5), (0, 1, 0, 3)
    ]  # fmt: skip
    path = _baseline(tmp_path, map=SUITE, matches=3, rounds=2, blue="scripted:focus")
    assert invoke("check", str(path), "--update").exit_code == 0
    out = tmp_path / "r"
    result = invoke("run", "--blue", "scripted:focus", "--red", "random", "--map", SUITE,
                    "--rounds", "2", "--matches", "3", "--out", str(out), "--quiet")  # fmt: skip
    assert result.exit_code == 0, result.output
    ref = [r.split(",") for r in (tmp_path / "base.stop-vs-random.csv").read_text().split()[1:]]
    played = [r.split(",") for r in (out / "matches.csv").read_text().split()[1:]]
    assert [[*r[:4], r[6], r[7], r[4]] for r in played] == ref
