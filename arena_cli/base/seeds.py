"""Match seeds (docs/rules.md section 6): a match's randomness derives from the base seed alone."""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum

import numpy as np


def match_seed(base_seed: int, round_index: int, match_index: int) -> int:
    """The seed of one match: a 63-bit integer that depends on nothing but its coordinates."""
    seq = np.random.SeedSequence(base_seed, spawn_key=(round_index, match_index))
    return int(seq.generate_state(1, np.uint64)[0] >> np.uint64(1))


class SeedChild(IntEnum):
    """The children of a match's SeedSequence, one for each thing the match draws: each draws
    alone, so that one drawing more (a policy, the sensing noise) never shifts another's."""

    SPAWN = 0
    BLUE = 1  # the blue policy's generator
    RED = 2
    SENSING = 3  # the lidar noise
    COMBAT = 4  # the combat rules' hits


def child_sequence(seed: int, child: SeedChild) -> np.random.SeedSequence:
    """Child `child` of the match seed's SeedSequence (what `SeedSequence(seed).spawn` gives)."""
    return np.random.SeedSequence(seed, spawn_key=(int(child),))


def match_sequences(seed: int) -> list[np.random.SeedSequence]:
    """Independent seed sequences for a match's spawn, its blue policy and its red policy
    (indexed by SeedChild.SPAWN, BLUE and RED)."""
    return [child_sequence(seed, c) for c in (SeedChild.SPAWN, SeedChild.BLUE, SeedChild.RED)]


class LazyGenerators(Sequence[np.random.Generator]):
    """One generator per match, made on first use: a policy that draws nothing pays nothing."""

    def __init__(self, sequences: list[np.random.SeedSequence]) -> None:
        self._sequences = sequences
        self._made: dict[int, np.random.Generator] = {}

    def __len__(self) -> int:
        return len(self._sequences)

    def __getitem__(self, index):  # type: ignore[override]
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        index = range(len(self))[index]
        if index not in self._made:
            self._made[index] = np.random.default_rng(self._sequences[index])
        return self._made[index]
