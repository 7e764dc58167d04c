"""A small cache of recent targets giving numerical 1st and 2nd derivatives.

The paper's motor layer queues target values "in a small cache to compute
numerical first and higher order derivatives – required signals that ensure
smooth motor movements". Drivers use them: the Maestro's per-frame Set Speed is
the first derivative, so a servo glides to the new target in one frame period
instead of stepping there at full speed.
"""
from __future__ import annotations

import numpy as np


class TargetCache:
    """Ring of the last `depth` frames of targets (any units) and their times."""

    def __init__(self, n: int, depth: int = 4):
        if depth < 3:
            raise ValueError("a second derivative needs at least 3 samples")
        self.values = np.zeros((depth, n), dtype=np.float64)
        self.times = np.zeros(depth, dtype=np.float64)
        self.count = 0
        self._head = -1

    def push(self, t: float, x: np.ndarray) -> None:
        self._head = (self._head + 1) % len(self.times)
        self.values[self._head] = x
        self.times[self._head] = t
        self.count += 1

    def mark(self) -> tuple:
        """Where the ring is, for `rewind` (undo the pushes since: only the next slot is saved,
        so at most one push)."""
        nxt = (self._head + 1) % len(self.times)
        return self._head, self.count, nxt, self.values[nxt].copy(), self.times[nxt]

    def rewind(self, mark: tuple) -> None:
        self._head, self.count, nxt, row, t = mark
        self.values[nxt] = row
        self.times[nxt] = t

    def _at(self, back: int) -> tuple[float, np.ndarray]:
        i = (self._head - back) % len(self.times)
        return self.times[i], self.values[i]

    def latest(self) -> np.ndarray:
        return self._at(0)[1]

    def velocity(self) -> np.ndarray:
        """Backward difference (x0 - x1) / (t0 - t1); zeros until two samples exist."""
        if self.count < 2:
            return np.zeros(self.values.shape[1])
        (t0, x0), (t1, x1) = self._at(0), self._at(1)
        dt = t0 - t1
        return (x0 - x1) / dt if dt > 0 else np.zeros_like(x0)

    def acceleration(self) -> np.ndarray:
        """Second backward difference on (possibly uneven) sample times."""
        if self.count < 3:
            return np.zeros(self.values.shape[1])
        (t0, x0), (t1, x1), (t2, x2) = self._at(0), self._at(1), self._at(2)
        if t0 <= t1 or t1 <= t2:
            return np.zeros_like(x0)
        v01 = (x0 - x1) / (t0 - t1)
        v12 = (x1 - x2) / (t1 - t2)
        return (v01 - v12) / ((t0 - t2) * 0.5)
