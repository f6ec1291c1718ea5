"""Prioritized experience replay on a sum-tree, sampled and updated a whole batch at a time."""

from __future__ import annotations

import numpy as np


class SumTree:
    """Leaf priorities in a complete binary tree of sums; every operation is batched numpy."""

    def __init__(self, capacity: int) -> None:
        self.leaves = 1 << max(0, int(capacity - 1).bit_length())
        self.depth = self.leaves.bit_length() - 1
        self.tree = np.zeros(2 * self.leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def get(self, index: np.ndarray) -> np.ndarray:
        return self.tree[self.leaves + np.asarray(index)]

    def set(self, index: np.ndarray, value: np.ndarray) -> None:
        """Set leaves (a repeated index keeps its last value), then re-add their ancestors.

        A parent shared by several leaves is written several times with the same sum, which
        is cheaper than making the parents unique at every level.
        """
        node = self.leaves + np.asarray(index, dtype=np.int64)
        self.tree[node] = value
        for _ in range(self.depth):
            node >>= 1
            self.tree[node] = self.tree[2 * node] + self.tree[2 * node + 1]

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Leaf index where each cumulative `mass` (0 <= mass < total) falls."""
        node = np.ones(len(mass), dtype=np.int64)
        mass = np.asarray(mass, dtype=np.float64).copy()
        for _ in range(self.depth):
            left = self.tree[2 * node]
            right = mass >= left
            mass = np.where(right, mass - left, mass)
            node = 2 * node + right
        return node - self.leaves


class PrioritizedReplay:
    """Transitions (obs, action, reward, next_obs, done) with priorities p^alpha.

    New transitions enter at the highest priority seen so far; sampling is stratified (one
    draw in each of `batch` equal slices of the total mass); importance weights are
    (n * P(i))^-beta, normalized by the batch's largest weight.
    """

    def __init__(self, capacity: int, obs_dim: int, alpha: float, eps: float = 1e-6) -> None:
        self.capacity, self.alpha, self.eps = int(capacity), float(alpha), float(eps)
        self.tree = SumTree(self.capacity)
        self.obs = np.zeros((self.capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, obs_dim), dtype=np.float32)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.done = np.zeros(self.capacity, dtype=np.float32)
        self.size = 0
        self.cursor = 0
        self.max_priority = 1.0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
    ) -> None:
        """Store n transitions, each at the highest priority yet (so each is replayed soon)."""
        n = len(action)
        index = (self.cursor + np.arange(n)) % self.capacity
        self.obs[index], self.next_obs[index] = obs, next_obs
        self.action[index], self.reward[index], self.done[index] = action, reward, done
        self.tree.set(index, np.full(n, self.max_priority**self.alpha))
        self.cursor = int((self.cursor + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def sample(
        self, batch: int, beta: float, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """(indices, importance weights, (obs, action, reward, next_obs, done)): one draw
        from each of `batch` equal slices of the total priority."""
        total = self.tree.total
        edges = np.arange(batch) * (total / batch)
        mass = np.minimum(edges + rng.random(batch) * (total / batch), np.nextafter(total, 0))
        index = np.minimum(self.tree.find(mass), self.size - 1)
        prob = self.tree.get(index) / total
        weights = (self.size * prob) ** (-beta)
        weights = (weights / weights.max()).astype(np.float32)
        return (
            index,
            weights,
            (
                self.obs[index],
                self.action[index],
                self.reward[index],
                self.next_obs[index],
                self.done[index],
            ),
        )

    def update(self, index: np.ndarray, td_error: np.ndarray) -> None:
        priority = np.abs(td_error) + self.eps
        self.max_priority = max(self.max_priority, float(priority.max()))
        self.tree.set(index, priority**self.alpha)
