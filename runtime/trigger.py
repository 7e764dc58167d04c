"""Random-triggered shapes (the paper's rTrigSin), made frame-rate independent.

The paper's pseudo-code draws a random number every frame, so how often a blink
fires depends on the frame rate. Here events are a seeded Poisson process in
continuous (local) time: the first starts after an Exp(rate) wait, each next one
`length + gap + Exp(rate)` after the previous start. Event times are generated
in fixed blocks from keyed streams, so they are the same however far ahead, in
whatever order, and at whatever rate they are asked for.

The events repeat after one cycle of about TRIGGER_PERIOD seconds of local time
(as the noise tables repeat): the cycle ends `length + gap` after its first
start past TRIGGER_PERIOD, exactly where the process may start its next event,
so the repetition is seamless and a refractory gap is never broken. That makes
the work and memory of a trigger bounded by construction, however long a run
lasts or however fast its local time runs: one cycle holds at most
TRIGGER_PERIOD · MAX_TRIGGER_EVENTS_PER_SECOND + 1 events (runtime/bounds.py).
"""
from __future__ import annotations

import numpy as np

from . import rng
from .bounds import DURATION, GAP, TRIGGER_PERIOD, TRIGGER_RATE

_BLOCK = 256


class TriggerEvents:
    def __init__(self, rate: float, gap: float, length: float, run_seed: int, trig_seed: int):
        self.rate, self.gap, self.length = float(rate), float(gap), float(length)
        if not (TRIGGER_RATE.contains(self.rate) and GAP.contains(self.gap) and DURATION.contains(self.length)):
            raise ValueError(f"trigger rate {rate} /s, gap {gap} s, length {length} s: outside the bounds of runtime/bounds.py")
        self._key = rng.key(0x74726967, run_seed, trig_seed)
        self._buf = np.zeros(_BLOCK)  # starts, in a buffer that doubles as it fills
        self._n = 0
        self._next_block = 0
        self._last = -(self.length + self.gap)  # "previous event" ending before t = 0 minus gap
        self.cycle: float | None = None  # seconds of local time after which the events repeat, once known

    def _extend(self, until: float) -> None:
        """Starts known past `until`, or the whole cycle. Each step is ≥ length ≥ MIN_DURATION,
        so this makes at most TRIGGER_PERIOD / (MIN_DURATION · _BLOCK) + 1 blocks."""
        while self.cycle is None and (self._n == 0 or self._last <= until):
            u = rng.uniform(self._key, self._next_block * _BLOCK, _BLOCK)
            waits = -np.log1p(-u) / self.rate  # Exp(rate)
            steps = waits + (self.length + self.gap)
            starts = self._last + np.cumsum(steps)
            self._last = starts[-1]
            self._next_block += 1
            if self._n + _BLOCK > len(self._buf):
                self._buf = np.concatenate([self._buf[: self._n], np.zeros(self._n + _BLOCK)])
            self._buf[self._n : self._n + _BLOCK] = starts
            self._n += _BLOCK
            if self._last >= TRIGGER_PERIOD:
                n = int(np.searchsorted(self._starts, TRIGGER_PERIOD, side="left"))  # the first start past it
                self._n = n + 1
                self.cycle = float(self._buf[n]) + self.length + self.gap

    @property
    def _starts(self) -> np.ndarray:
        return self._buf[: self._n]

    def _wrap(self, t: np.ndarray) -> np.ndarray:
        """Local times (finite, ≥ 0) folded into the first cycle."""
        if float(np.max(t)) >= TRIGGER_PERIOD:
            self._extend(np.inf)
            t = np.where(t >= self.cycle, np.mod(t, self.cycle), t)
        return t

    def starts_until(self, until: float) -> np.ndarray:
        """Every start in [0, until], the cycle repeated as often as needed."""
        self._extend(min(until, TRIGGER_PERIOD))
        if self.cycle is None or until < self.cycle:
            return self._starts[self._starts <= until]
        reps = int(until // self.cycle) + 1
        tiled = (self._starts[None, :] + self.cycle * np.arange(reps)[:, None]).ravel()
        return tiled[tiled <= until]

    def phase(self, t: np.ndarray) -> np.ndarray:
        """u in [0, 1) inside an event, 0 outside (where the shape is held at its start);
        0 before local time 0 and at non-finite times."""
        t = np.asarray(t, dtype=np.float64)
        if t.size:
            lo, hi = float(t.min()), float(t.max())
            if lo >= 0.0 and hi < TRIGGER_PERIOD:  # the common case (NaN fails both tests): no mask, no fold
                self._extend(hi)
                k = np.searchsorted(self._starts, t, side="right") - 1
                since = t - self._starts[np.maximum(k, 0)]
                inside = (k >= 0) & (since < self.length)
                return np.where(inside, since / self.length, 0.0)
        out = np.zeros_like(t)
        ok = np.isfinite(t) & (t >= 0.0)
        if not ok.any():
            return out
        tt = self._wrap(t[ok])
        self._extend(float(np.max(tt)))
        k = np.searchsorted(self._starts, tt, side="right") - 1
        since = tt - self._starts[np.maximum(k, 0)]
        inside = (k >= 0) & (since < self.length)
        out[ok] = np.where(inside, since / self.length, 0.0)
        return out
