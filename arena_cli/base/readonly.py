"""Arrays that policies are handed but must not change: the arena's tables, observations."""

from __future__ import annotations

import numpy as np


def read_only(array: np.ndarray) -> np.ndarray:
    """A copy backed by immutable bytes: nobody, a plugin included, can make it writable.

    (`flags.writeable = False` alone can be set back to True by whoever holds the array.)
    """
    array = np.ascontiguousarray(array)
    return np.frombuffer(array.tobytes(), dtype=array.dtype).reshape(array.shape)
