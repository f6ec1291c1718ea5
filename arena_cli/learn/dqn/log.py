"""A training's CSV log: its columns, and reading one back when a training is resumed."""

from __future__ import annotations

import csv
import io
import os
import stat
from pathlib import Path

from arena_cli.base.limits import MAX_LOG_BYTES

LOG_COLUMNS = (
    "steps",
    "episodes",
    "mean_episode_reward",
    "mean_loss",
    "mean_td_error",
    "epsilon",
    "eval_2v1_rate",
    "updates",
    "elapsed_s",
)


def is_training_log(path: Path, columns: tuple[str, ...] = LOG_COLUMNS) -> bool:
    """Whether `path` is a regular file that starts as arena's training log does (a DQN's,
    or one with these `columns`)."""
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False
        with open(path, "rb") as handle:
            first = handle.readline(4096)
    except OSError:
        return False
    return first.decode("utf-8", "replace").strip() == ",".join(columns)


def rows_up_to(path: Path, steps: int, columns: tuple[str, ...] = LOG_COLUMNS) -> list[list[str]]:
    """The rows of a training log with at most `steps` steps (what a resumed checkpoint had
    trained when it was saved); none if it is not a training log."""
    if not is_training_log(path, columns):
        return []
    with open(path, "rb") as handle:
        raw = handle.read(MAX_LOG_BYTES + 1)
    if len(raw) > MAX_LOG_BYTES:
        return []
    rows = list(csv.reader(io.StringIO(raw.decode("utf-8", "replace"))))[1:]
    kept = []
    for row in rows:
        if len(row) != len(columns) or not row[0].isdigit() or int(row[0]) > steps:
            continue
        kept.append(row)
    return kept
