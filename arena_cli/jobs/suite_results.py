"""The files of a run over several maps (`arena run --map gen:0..9`): matches.csv and
trace.jsonl as a one-map run writes them with the map first (read back by
`arena_cli.jobs.results.read_matches`, given the maps), and summary.csv with each map's round
rows and pooled row, then the pooled row over every map (`all`, `all`).

A run on one map writes `arena_cli.jobs.results`'s files, unchanged.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Sequence
from pathlib import Path

from arena_cli.base import atomic
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.jobs.results import (
    SUMMARY_COLUMNS,
    MatchRecord,
    Nowhere,
    SummaryRow,
    match_columns,
    trace_keys,
)
from arena_cli.jobs.runner import POOLED

SUITE_SUMMARY_COLUMNS = ("map", *SUMMARY_COLUMNS)
ALL = POOLED  # the pooled rows' map and round


def write_suite_outputs(
    out: Path,
    chunks: Iterable[tuple[str, Sequence[MatchRecord]]],
    trace: bool,
    rules: Rules = STAG_HUNT,
) -> list[SummaryRow]:
    """matches.csv, summary.csv and (with trace) trace.jsonl of a run over several maps,
    streamed and written atomically; the summary rows, each with its `map`.

    `chunks` are (map label, records), in (map, round, match) order as the run's plan has them.
    """
    rounds: dict[tuple[str, int], SummaryRow] = {}
    per_map: dict[str, SummaryRow] = {}
    pooled = SummaryRow(ALL, map=ALL)
    keys = trace_keys(rules)
    with (
        atomic.open_text(out / "matches.csv") as matches,
        atomic.open_text(out / "trace.jsonl") if trace else Nowhere() as traces,
    ):
        writer = csv.writer(matches, lineterminator="\n")
        writer.writerow(("map", *match_columns(rules)))
        for label, records in chunks:
            for r in sorted(records, key=lambda r: (r.round, r.match)):
                writer.writerow([label, *r.row()])
                rounds.setdefault((label, r.round), SummaryRow(r.round, map=label)).add(r)
                per_map.setdefault(label, SummaryRow(ALL, map=label)).add(r)
                pooled.add(r)
                if trace:
                    entry = {"map": label, **{k: getattr(r, k) for k in keys}}
                    traces.write(json.dumps(entry, separators=(",", ":")) + "\n")
    summary = []
    for label, whole in per_map.items():  # in play order: dicts keep it
        summary += [rounds[k] for k in sorted(k for k in rounds if k[0] == label)] + [whole]
    summary.append(pooled)
    atomic.write_csv(
        out / "summary.csv", SUITE_SUMMARY_COLUMNS, ([s.map, *s.row()] for s in summary)
    )
    return summary
