"""docs/cli.md's reference section: every command's --help, made from the typer app itself.

    python scripts/cli_reference.py           # print the reference
    python scripts/cli_reference.py --write   # rewrite it in docs/cli.md

The section sits between the markers below. The help is rendered in this process at a fixed
width (WIDTH columns, no colours: the app sets rich_markup_mode=None, so click formats it), so
the page does not depend on the terminal it is made in. tests/test_readme.py checks that the
committed page is what this script makes: a changed help text, option or default shows as a
failing test until the page is rewritten.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import typer

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "cli.md"
BEGIN = "<!-- cli reference: made by scripts/cli_reference.py from the typer app's --help -->"
END = "<!-- end of cli reference -->"
WIDTH = 88


def commands(group: Any, ctx: Any) -> list[tuple[str, Any, Any]]:
    """Every command under `group`, in the order `arena --help` lists them, a group before its
    own commands. (typer carries its own copy of click, so the classes come from the objects.)"""
    out = []
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        if command is None or command.hidden:
            continue
        sub = command.context_class(command, info_name=name, parent=ctx)
        out.append((sub.command_path, command, sub))
        if hasattr(command, "list_commands"):
            out += commands(command, sub)
    return out


def reference() -> str:
    from arena_cli.cli.app import app

    group = typer.main.get_command(app)
    root = group.context_class(
        group, info_name="arena", terminal_width=WIDTH, max_content_width=WIDTH
    )
    parts = ["### `arena`", "", "```text", group.get_help(root), "```", ""]
    for path, command, ctx in commands(group, root):
        parts += [f"### `{path}`", "", "```text", command.get_help(ctx), "```", ""]
    return "\n".join(parts)


def page_with(text: str, made: str) -> str:
    head, found, rest = text.partition(BEGIN + "\n")
    if not found:
        raise SystemExit(f"{PAGE.name} has no line {BEGIN}")
    _, found, tail = rest.partition(END)
    if not found:
        raise SystemExit(f"{PAGE.name} has no line {END}")
    return f"{head}{BEGIN}\n{made}{END}{tail}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="rewrite the section in docs/cli.md")
    args = parser.parse_args()
    made = reference()
    if args.write:
        PAGE.write_text(page_with(PAGE.read_text(), made))
    else:
        print(made, end="")


if __name__ == "__main__":
    main()
