"""The package's layout: imports flow one way, down the layers of docs/architecture.md (no
loop, no upward or sideways import, function-level imports included), and docs/rules.md stays
true to the code and the tests."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# source folders and the package each installs as (pyproject.toml's package-dir)
SOURCES = {
    "arena_cli": ROOT / "arena_cli",
    "arena_cli.policies": ROOT / "policies",
    "arena_cli.maps": ROOT / "maps",
}


def modules(sources: dict[str, Path] = SOURCES) -> dict[str, Path]:
    found = {}
    for package, folder in sources.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if package == "arena_cli" and parts and parts[0] in ("policies", "maps"):
                continue
            found[".".join([package, *parts])] = path
    return found


def imports_of(path: Path, name: str, known: set[str], top_only: bool = False) -> set[str]:
    """Every arena module a module imports, at the top or (unless top_only) in a function."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    tree = ast.parse(path.read_text())
    for node in tree.body if top_only else ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    package.split(".")[: len(package.split(".")) - node.level + 1]
                    + ([base] if base else [])
                )
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def graph(top_only: bool = False) -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports_of(path, name, known, top_only) for name, path in mods.items()}


# The layers, bottom first. A module may import from its own layer and the layers below it;
# layers in one tuple are siblings and may not import each other. arena_cli itself (the
# version) and arena_cli.maps (data) sit under every layer; arena_cli.__main__ above them all.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("base",),
    ("stats",),
    ("world",),
    ("engine",),
    ("jobs",),
    ("league",),
    ("output", "learn"),
    ("policies",),
    ("bench",),
    ("cli",),
)
FLOOR = {"arena_cli", "arena_cli.maps"}


def layer(name: str) -> str | None:
    """The layer a module belongs to (the folder under arena_cli), or None for the floor."""
    if name in FLOOR or name == "arena_cli.__main__":
        return None
    return name.split(".")[1]


def level(name: str) -> tuple[int, str]:
    own = layer(name)
    for height, siblings in enumerate(LAYERS):
        if own in siblings:
            return height, own
    raise AssertionError(f"{name} is in no layer of LAYERS: add its folder to the table")


def violations(edges: dict[str, set[str]]) -> list[str]:
    """Every import the layer table does not allow: upward, or sideways between siblings."""
    out = []
    for name, targets in sorted(edges.items()):
        if layer(name) is None:
            continue
        height, own = level(name)
        for target in sorted(targets):
            if target == "arena_cli.__main__" or (layer(target) is None and target in FLOOR):
                continue
            there, other = level(target)
            if there > height or (there == height and other != own):
                out.append(f"{name} imports {target} ({own} may not import {other})")
    return out


def components(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The import graph between layers (arena_cli.X), counting imports inside functions."""
    out: dict[str, set[str]] = {}
    for name, targets in edges.items():
        if name == "arena_cli.__main__":
            continue
        own = ".".join(name.split(".")[:2])
        out.setdefault(own, set()).update(
            ".".join(t.split(".")[:2]) for t in targets if ".".join(t.split(".")[:2]) != own
        )
    return out


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_import_graph_has_no_loop():
    """Between layers, counting imports inside functions (where the old trainer -> dqn
    policy -> dqn loop hid), and between modules at import time."""
    cycle = find_cycle(components(graph()))
    assert cycle is None, " -> ".join(cycle or [])
    cycle = find_cycle(graph(top_only=True))
    assert cycle is None, " -> ".join(cycle or [])


def test_the_detector_finds_a_loop():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_every_folder_of_the_package_is_a_layer():
    folders = {p.name for p in (ROOT / "arena_cli").iterdir() if (p / "__init__.py").exists()}
    modules_on_top = {p.stem for p in (ROOT / "arena_cli").glob("*.py")} - {"__init__", "__main__"}
    named = {n for siblings in LAYERS for n in siblings}
    assert folders | modules_on_top | {"policies"} == named


def test_every_import_goes_down_the_layers():
    """Function-level imports count: a lazy import is still a dependency."""
    assert violations(graph()) == []


def test_the_layer_check_fails_on_a_planted_upward_import(tmp_path):
    """A copy of the package with one upward import (the world importing the command line,
    inside a function) and one sideways (learn importing output) is caught, both of them."""
    import shutil

    copy = tmp_path / "arena_cli"
    shutil.copytree(ROOT / "arena_cli", copy, ignore=shutil.ignore_patterns("__pycache__"))
    planted = copy / "world" / "goals.py"
    planted.write_text(
        planted.read_text() + "\n\ndef _planted():\n    from arena_cli.cli.app import main\n"
    )
    sideways = copy / "learn" / "dqn" / "log.py"
    sideways.write_text(sideways.read_text() + "\nfrom arena_cli.output.plots import *  # noqa\n")
    mods = modules({**SOURCES, "arena_cli": copy})
    known = set(mods)
    edges = {name: imports_of(path, name, known) for name, path in mods.items()}
    found = violations(edges)
    assert found == [
        "arena_cli.learn.dqn.log imports arena_cli.output.plots (learn may not import output)",
        "arena_cli.world.goals imports arena_cli.cli.app (world may not import cli)",
    ]


def test_the_architecture_page_lists_the_layers_in_order():
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows = re.findall(r"^\| `([a-z_/.]+)` \|", text, flags=re.M)
    names = [r.strip("/").removesuffix(".py").removeprefix("arena_cli.") for r in rows]
    expected = [n for siblings in reversed(LAYERS) for n in siblings]
    assert [n for n in names if n in expected] == expected


def test_every_rules_section_is_pinned_by_a_test_named_for_it():
    """docs/rules.md's numbered sections each have tests named test_rulesN_..."""
    text = (ROOT / "docs" / "rules.md").read_text()
    sections = re.findall(r"^## (\d+)\. ", text, flags=re.M)
    assert sections, "docs/rules.md has numbered sections"
    names = set()
    for path in (ROOT / "tests").glob("test_*.py"):
        names |= set(re.findall(r"def (test_rules\d+_\w+)", path.read_text()))
    for n in sections:
        assert any(t.startswith(f"test_rules{n}_") for t in names), f"no test pins section {n}"


def test_the_readme_points_at_the_projects_own_rules_and_nothing_outside():
    readme = (ROOT / "README.md").read_text()
    assert "docs/rules.md" in readme
    for path in (ROOT / "README.md", *(ROOT / "docs").glob("*.md")):
        assert "../shared" not in path.read_text(), path
