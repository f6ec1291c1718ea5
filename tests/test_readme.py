"""The README and docs/ stay true: the README's first lines and its tour (every tour command
parses as written and names files under results/), the help listing every command whole, every
link resolving, and every generated part of docs/ (the bench table, the tables of figures, the
CLI reference) being exactly what its script makes from the committed files."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import typer

from arena_cli.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def script(name: str) -> ModuleType:
    """One of scripts/, imported as a module."""
    spec = importlib.util.spec_from_file_location(
        f"scripts_{name}", ROOT / "scripts" / f"{name}.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[f"scripts_{name}"] = module  # a dataclass looks its module up
    spec.loader.exec_module(module)
    return module


def tour_lines() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    block = readme.split("## A short tour", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    return [line for line in block.replace("\\\n", " ").splitlines() if line.strip()]


def test_the_set_up_commands_are_the_readmes_first_lines():
    readme = (ROOT / "README.md").read_text().splitlines()
    block = readme[readme.index("```bash") + 1 : readme.index("```")]
    assert len(block) == 2
    first = 'pip install torch==2.13.0 && pip install -e ".[dev]" && arena run'
    assert block[0].startswith(first)
    assert block[1] == "python -m pytest"


def test_every_tour_command_parses_as_written_and_writes_under_results():
    group = typer.main.get_command(app)
    commands = [line for line in tour_lines() if line.startswith("arena ")]
    assert len(commands) >= 15
    for line in commands:
        args = shlex.split(line, comments=True)[1:]
        cmd, rest = group, list(args)
        while hasattr(cmd, "commands"):  # a group: `arena map show`
            cmd, rest = cmd.get_command(None, rest[0]), rest[1:]
        cmd.make_context(cmd.name, rest)  # raises on an unknown option or a bad value
        for flag in ("--out",):
            if flag in args:
                assert args[args.index(flag) + 1].startswith("results/"), line
    for line in tour_lines():
        if line.startswith("pip install -e "):
            assert (ROOT / line.split()[3]).is_dir(), line


def test_help_lists_every_command_with_its_whole_summary_in_80_columns():
    env = {**os.environ, "COLUMNS": "80"}
    done = subprocess.run(
        [sys.executable, "-m", "arena_cli", "--help"], capture_output=True, text=True, env=env
    )
    assert done.returncode == 0, done.stderr
    listing = done.stdout.split("Commands:", 1)[1]
    assert "..." not in listing and "…" not in listing
    assert len(re.findall(r"^  \S", listing, re.M)) >= 15


def test_the_readme_stays_a_front_page():
    """The rest lives in docs/; a hook complains above 300 lines."""
    assert len((ROOT / "README.md").read_text().splitlines()) <= 300


def test_the_bench_table_is_made_from_the_committed_bench_file():
    bench = script("bench_table")
    made = bench.table(json.loads(bench.BENCH.read_text()))
    page = bench.PAGE.read_text()
    assert bench.BEGIN in page and bench.END in page
    assert bench.page_with(page, made) == page, "run python scripts/bench_table.py --write"


def test_the_docs_tables_are_made_from_the_committed_result_files():
    tables = script("doc_tables")
    for path, made in tables.pages().items():
        assert path.read_text() == made, f"{path.name}: run python scripts/doc_tables.py --write"


def test_the_cli_reference_is_the_apps_help():
    """A help text, option or default changed in the code fails here until docs/cli.md is
    remade, so the reference never drifts from the app."""
    reference = script("cli_reference")
    made = reference.reference()
    for command in typer.main.get_command(app).commands:
        assert f"### `arena {command}`" in made
    page = reference.PAGE.read_text()
    assert reference.page_with(page, made) == page, "run python scripts/cli_reference.py --write"


def test_the_cli_reference_does_not_depend_on_the_terminal():
    reference = script("cli_reference")
    env = {**os.environ, "COLUMNS": "40", "LINES": "10"}
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "cli_reference.py")],
        capture_output=True,
        text=True,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == reference.reference()
    assert "\x1b" not in done.stdout  # no terminal colours


FENCED = re.compile(r"^```.*?^```", flags=re.M | re.S)


def strip_code(text: str) -> str:
    """Markdown without its fenced blocks and inline code, where brackets are not links."""
    return re.sub(r"`[^`\n]*`", "", FENCED.sub("", text))


def anchors(text: str) -> set[str]:
    """The ids GitHub gives a page's headings: lower case, punctuation dropped, spaces to
    hyphens, a repeated heading numbered -1, -2, ..."""
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#{1,6} (.+)$", FENCED.sub("", text), flags=re.M):
        words = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).strip().lower()
        slug = re.sub(r"[^\w\- ]", "", words).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_the_anchor_rule_is_githubs():
    text = "\n".join(
        ["# The variant A* (`astar`)", "## 9. Failures and exit codes", "## `arena run`"]
        + ["### `arena run`", "```", "# a comment in code", "```"]
    )
    assert anchors(text) == {
        "the-variant-a-astar",
        "9-failures-and-exit-codes",
        "arena-run",
        "arena-run-1",
    }


def test_every_relative_link_in_the_readme_and_docs_resolves():
    """Every [text](target) and ![image](target) that is not a URL names a file of the project
    (never outside it), and its #anchor, if any, a heading of that page."""
    broken = []
    for page in PAGES:
        text = page.read_text()
        for target in re.findall(r"\]\(([^)\s]+)\)", strip_code(text)):
            if re.match(r"[a-z]+:", target):
                continue
            file, _, anchor = target.partition("#")
            path = (page.parent / file).resolve() if file else page
            where = f"{page.relative_to(ROOT)}: {target}"
            if (ROOT not in path.parents and path != ROOT) or not path.exists():
                broken.append(f"{where} (no such file in the project)")
            elif anchor and anchor not in anchors(path.read_text()):
                broken.append(f"{where} (no such heading)")
    assert broken == []


def test_the_docs_example_plugin_is_the_shipped_example():
    """docs/policies.md shows examples/arena-plugin-example as it is, and imports the protocol
    from where plugins find it."""
    example = ROOT / "examples" / "arena-plugin-example"
    page = (ROOT / "docs" / "policies.md").read_text()
    code = (example / "arena_greedy.py").read_text()
    assert f"# arena_greedy.py\n{code}```" in page
    assert "from arena_cli.engine.policy import BasePolicy" in code
    entry = '[project.entry-points."arena.policies"]\ngreedy = "arena_greedy:GreedyPolicy"'
    assert entry in (example / "pyproject.toml").read_text() and entry in page


def test_the_baselines_worked_example_is_what_arena_computes():
    """docs/baselines.md's p-values, recomputed with the functions arena check uses."""
    from arena_cli.stats.intervals import holm, mcnemar_one_sided

    page = " ".join((ROOT / "docs" / "baselines.md").read_text().split())
    worse = mcnemar_one_sided(20, 3)
    assert f"Binomial(23, 1/2) = {worse:.3g}." in page
    adjusted = holm([worse, 0.3, 1.0, 1.0])
    assert adjusted[0] == 4 * worse and adjusted[0] <= 0.01
    assert f"by 4: {adjusted[0]:.3g} <= 0.01" in page
    changed = mcnemar_one_sided(14, 4)
    assert changed > 0.01 and f"the p-value is {changed:.3g} before" in page
