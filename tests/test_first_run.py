"""What a new user meets first: messages that say what is wrong, and names that say what a
folder or a figure holds."""

from __future__ import annotations

from pathlib import Path

from tests.helpers import invoke, one_error_line


def test_resuming_a_folder_that_does_not_exist_says_so(tmp_path):
    result = invoke("run", "--resume", str(tmp_path / "nowhere"))
    assert result.exit_code == 2
    assert one_error_line(result).endswith("nowhere: no such folder")


def test_a_run_folders_default_name_says_its_observability_and_drops_file_suffixes(
    tmp_path, monkeypatch
):
    from arena_cli.jobs.settings import spec_label

    monkeypatch.chdir(tmp_path)
    args = ("--rounds", "1", "--matches", "2", "--quiet")
    assert invoke("run", "--blue", "stop", "--red", "random", *args).exit_code == 0
    fused = ("--observability", "fused")
    assert invoke("run", "--blue", "stop", "--red", "random", *fused, *args).exit_code == 0
    names = sorted(p.name.split("-", 1)[1] for p in Path("results").iterdir())
    assert names == ["stop-vs-random", "stop-vs-random-fused"]
    assert spec_label("dqn:model1.pt") == "dqn_model1" and spec_label("runs/ppo.zip") == "ppo"


def test_a_scan_figure_is_titled_with_the_seed_the_user_gave(tmp_path, monkeypatch):
    import arena_cli.output.scan as figure

    seen = {}

    def fake(out, *args, shown_seed=None, **kwargs):
        seen["title"] = shown_seed
        Path(out).write_bytes(b"png")

    monkeypatch.setattr(figure, "save_scan_figure", fake)
    result = invoke("sense", "--seed", "3", "--out", str(tmp_path / "scan.png"))
    assert result.exit_code == 0, result.output
    assert seen["title"] == "--seed 3"


def test_a_policy_option_given_twice_is_refused():
    result = invoke("run", "--blue", "astar:safe=1,safe=2", "--red", "stop", "--matches", "2")
    assert result.exit_code == 2
    assert "option safe is given twice" in one_error_line(result)


def test_a_reports_tables_are_headed_in_words_not_csv_column_names(tmp_path):
    import re

    out = tmp_path / "run"
    assert (
        invoke(
            "run",
            "--blue",
            "stop",
            "--red",
            "random",
            "--matches",
            "4",
            "--rounds",
            "1",
            "--out",
            str(out),
            "--quiet",
        ).exit_code
        == 0
    )
    assert invoke("report", str(out)).exit_code == 0
    page = (out / "report.html").read_text()
    headers = re.findall(r"<th[^>]*>(.*?)</th>", page)
    assert "blue success %" in headers
    assert not [h for h in headers if "_" in h], headers
