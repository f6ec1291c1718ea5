"""The opponent pool of a PPO training: policy specs with weights, and `self`, the learner's
own frozen past copies (snapshots), drawn uniformly or by how often they beat the learner."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from arena_cli.base.errors import UsageError
from arena_cli.learn.ppo.config import SelfPlay

SELF = "self"
_WEIGHT = re.compile(r"(.+):(\d+(?:\.\d+)?)")
MAX_ENTRIES = 64


@dataclass(frozen=True)
class Entry:
    spec: str  # a policy spec, or SELF
    weight: float


def parse_pool(text: str) -> tuple[Entry, ...]:
    """`SPEC:WEIGHT` entries, comma-separated. A spec may hold commas and colons itself
    (`search:depth=1,nodes=5000:2`): an entry ends at the first piece that ends in `:W`. A
    pool of one spec may leave its weight out."""
    pieces, entries, held = str(text).split(","), [], []
    for piece in pieces:
        held.append(piece)
        found = _WEIGHT.fullmatch(",".join(held).strip())
        if found:
            entries.append(Entry(found.group(1).strip(), float(found.group(2))))
            held = []
    if held:
        rest = ",".join(held).strip()
        if entries or not rest:
            raise UsageError(
                f"--opponents: {rest or 'an empty entry'!r} has no weight; write each entry "
                "as SPEC:WEIGHT, such as stop:1,scripted:focus:2,self:1"
            )
        entries.append(Entry(rest, 1.0))
    if len(entries) > MAX_ENTRIES:
        raise UsageError(f"--opponents: at most {MAX_ENTRIES} entries, got {len(entries)}")
    if not any(e.weight > 0 for e in entries):
        raise UsageError("--opponents: some entry needs a weight above 0")
    specs = [e.spec for e in entries]
    twice = sorted({s for s in specs if specs.count(s) > 1})
    if twice:
        raise UsageError(f"--opponents: {twice[0]} is named twice; give it one weight")
    return tuple(entries)


@dataclass
class Snapshot:
    """A frozen copy of the learner: its file, the step it was taken at, and the learner's
    points against it so far (win 1, draw or timeout 0.5)."""

    path: str
    step: int
    points: float = 0.0
    games: int = 0

    def score(self) -> float:
        """The learner's mean points, 0.5 before any game (neither stronger nor weaker)."""
        return self.points / self.games if self.games else 0.5


@dataclass
class Pool:
    entries: tuple[Entry, ...]
    self_play: SelfPlay
    snapshots: list[Snapshot] = field(default_factory=list)

    def draw(self, rng: np.random.Generator) -> tuple[str, str]:
        """(label, spec) of one opponent: an entry by weight; for `self`, a snapshot by the
        self-play rule (its label is `self`, its spec `ppo:FILE`)."""
        weights = np.array([e.weight for e in self.entries], dtype=np.float64)
        if not self.snapshots:  # no snapshot yet: `self` waits for the first
            weights = np.where([e.spec == SELF for e in self.entries], 0.0, weights)
        entry = self.entries[int(rng.choice(len(weights), p=weights / weights.sum()))]
        if entry.spec != SELF:
            return entry.spec, entry.spec
        return SELF, f"ppo:{self.snapshot(rng).path}"

    def snapshot(self, rng: np.random.Generator) -> Snapshot:
        if self.self_play is SelfPlay.UNIFORM:
            return self.snapshots[int(rng.integers(len(self.snapshots)))]
        hard = np.array([(1.0 - s.score()) ** 2 for s in self.snapshots]) + 1e-3
        return self.snapshots[int(rng.choice(len(hard), p=hard / hard.sum()))]

    def record(self, spec: str, points: float, games: int) -> None:
        """The learner's points over `games` finished against the snapshot `spec` plays."""
        for s in self.snapshots:
            if spec == f"ppo:{s.path}":
                s.points += points
                s.games += games

    def named(self) -> list[str]:
        """The specs the evaluations play: every entry but `self`."""
        return [e.spec for e in self.entries if e.spec != SELF]

    @property
    def plays_self(self) -> bool:
        return any(e.spec == SELF and e.weight > 0 for e in self.entries)
