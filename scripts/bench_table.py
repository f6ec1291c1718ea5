"""docs/benchmarks.md's bench table, made from the committed `results/bench/bench.json`.

    arena bench --out results/bench/bench.json --overwrite
    python scripts/bench_table.py --write     # rewrite the table in docs/benchmarks.md

Every speed figure the docs quote is in that table and comes from that one file, so no figure
is quoted twice with two values; tests/test_readme.py checks that the page's table is what this
script makes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "results" / "bench" / "bench.json"
PAGE = ROOT / "docs" / "benchmarks.md"
BEGIN = "<!-- bench table: made by scripts/bench_table.py from results/bench/bench.json -->"
END = "<!-- end of bench table -->"


def number(x: float | None) -> str:
    if x is None:
        return ""
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:.3g}"


def table(bench: dict) -> str:
    lines = [
        f"`arena bench` on {bench['cpus']} cores, arena {bench['arena_version']}, Python "
        f"{bench['python']} ({'--quick' if bench['quick'] else 'full repeats'}):",
        "",
        "| measure | median | unit | target |",
        "|---|---|---|---|",
    ]
    for m in bench["measures"]:
        target = m["target"]
        if m["met"] is not None:
            target = f"{target}: {'met' if m['met'] else '**missed**'}"
        lines.append(f"| {m['name']} | {number(m['value'])} | {m['unit']} | {target} |")
    return "\n".join(lines) + "\n"


def page_with(text: str, made: str) -> str:
    """`text` with the block between the markers replaced by `made`."""
    head, found, rest = text.partition(BEGIN + "\n")
    if not found:
        raise SystemExit(f"{PAGE.name} has no line {BEGIN}")
    _, found, tail = rest.partition(END)
    if not found:
        raise SystemExit(f"{PAGE.name} has no line {END}")
    return f"{head}{BEGIN}\n{made}{END}{tail}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--write", action="store_true", help="rewrite the table in docs/benchmarks.md"
    )
    args = parser.parse_args()
    made = table(json.loads(BENCH.read_text()))
    if args.write:
        PAGE.write_text(page_with(PAGE.read_text(), made))
    else:
        print(made, end="")


if __name__ == "__main__":
    main()
