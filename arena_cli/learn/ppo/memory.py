"""What a PPO learner remembers of each match it plays, beside this step's view: the views of
the steps before (`frames` - 1 of them, oldest first, zeros before the match began) and, with
`still`, how long each enemy has stood where it is. One view cannot tell a team that never
moves from one that has only just stopped; the count can, and a learner that sees it can
attack `stop` and still wait for a team that comes. With `clock`, the steps the match has
left: a match ends at max_steps, and a learner that cannot see the clock cannot know that
waiting has stopped paying (with it, a timeout is the end of its episode, not a cut). The
training's groups and the `ppo:` player keep it the same way, so a match is played as it
was learnt."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena_cli.learn.views import HORIZON, View

STILL_HORIZON = 32  # steps of standing at which the count reads 1


@dataclass(frozen=True)
class Inputs:
    """What a learner's network reads each step: `frames` team views in `view`, then, with
    `still`, the 2 standing counts, then, with `clock`, the steps left (recorded in its
    checkpoint)."""

    view: View
    frames: int = 1
    still: bool = False
    clock: bool = False
    unmoved: bool = False

    @property
    def view_size(self) -> int:
        """One team view's numbers: both robots'."""
        return 2 * self.view.robot_size

    @property
    def width(self) -> int:
        extra = (2 if self.still else 0) + (1 if self.clock else 0) + (2 if self.unmoved else 0)
        return self.frames * self.view_size + extra

    def memory(self, n: int) -> Memory:
        return Memory(n, self.frames, self.view_size, self.still, self.clock, self.unmoved)


class Memory:
    """For `n` matches: the input of each step, `frames` views of `view_size` numbers, then,
    with `still`, 2 numbers: the steps each enemy has been seen on the same cell as the step
    before, in a row (0 when it moved or was not seen), over STILL_HORIZON, capped at 1;
    with `clock`, 1 number: the steps the match has left, over the views' HORIZON (the
    scale of their path distances), capped at 1; with `unmoved`, 2 numbers: 1 for an enemy
    seen at least once and only ever on the cell it was first seen on, else 0."""

    def __init__(
        self,
        n: int,
        frames: int,
        view_size: int,
        still: bool,
        clock: bool = False,
        unmoved: bool = False,
    ) -> None:
        self.frames, self.still, self.clock, self.unmoved = frames, still, clock, unmoved
        self.first = np.zeros((n, 2), dtype=np.int64)  # each enemy's cell when first seen
        self.ever = np.zeros((n, 2), dtype=bool)  # seen at least once
        self.moved = np.zeros((n, 2), dtype=bool)  # seen on another cell since
        self.history = np.zeros((n, frames - 1, view_size), dtype=np.float32)
        self.cells = np.zeros((n, 2), dtype=np.int64)  # the enemies' cells as last remembered
        self.seen = np.zeros((n, 2), dtype=bool)
        self.count = np.zeros((n, 2), dtype=np.int64)
        self._shown: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
        self._shown = None

    def reset(self, rows: np.ndarray) -> None:
        """New matches in `rows`: nothing before them."""
        self.history[rows] = 0.0
        self.seen[rows] = False
        self.count[rows] = 0
        self.ever[rows] = False
        self.moved[rows] = False

    def show(
        self,
        rows: np.ndarray,
        now: np.ndarray,
        cells: np.ndarray,
        seen: np.ndarray,
        left: np.ndarray | None = None,
    ) -> np.ndarray:
        """(len(rows), Inputs.width) the input of `rows` for this step's (k, view_size) views, the
        enemies' (k, 2) known cells, whether each is seen now and, with `clock`, (k,) the
        steps each match has left; `remember` keeps it."""
        parts = [self.history[rows].reshape(len(rows), -1), now]
        count = self.count[rows]
        if self.still:
            same = seen & self.seen[rows] & (cells == self.cells[rows])
            count = np.where(same, count + 1, 0)
            parts.append((np.minimum(count, STILL_HORIZON) / STILL_HORIZON).astype(np.float32))
        if self.clock:
            if left is None:
                raise ValueError("a learner with the clock needs each match's steps left")
            clock = np.clip(np.asarray(left, dtype=np.float64), 0, HORIZON) / HORIZON
            parts.append(clock.astype(np.float32)[:, None])
        if self.unmoved:
            ever = self.ever[rows]
            first = np.where(ever, self.first[rows], cells)
            moved = self.moved[rows] | (seen & ever & (cells != first))
            ever = ever | seen
            parts.append((ever & ~moved).astype(np.float32))
            self._unmoved = (first, ever, moved)
        self._shown = (rows, now, cells, seen, count)
        return np.concatenate(parts, axis=1) if len(parts) > 1 else now

    def remember(self) -> None:
        """The step last shown goes into the memory (before the robots move)."""
        if self._shown is None:
            return
        rows, now, cells, seen, count = self._shown
        if self.frames > 1:
            self.history[rows] = np.concatenate([self.history[rows, 1:], now[:, None]], axis=1)
        self.cells[rows], self.seen[rows], self.count[rows] = cells, seen, count
        if self.unmoved:
            self.first[rows], self.ever[rows], self.moved[rows] = self._unmoved
        self._shown = None
