"""Estimating the conductor's clock from ping/pong time samples, NTP-style.

A robot sends t1 (its clock); the conductor answers with t2 (receipt) and t3
(reply) on its clock; the robot notes t4. Then, as in NTP,
    offset = ((t2 - t1) + (t3 - t4)) / 2   (conductor = robot + offset)
    delay  = (t4 - t1) - (t3 - t2)
and a sample's error is at most delay / 2. Only the lowest-delay samples of a
recent window are kept (a loaded machine delays some replies a lot), each
weighted by 1 / delay (a sample's error bound); when they span long enough and
their drift is more than noise, a line through them follows a drifting local
clock. (On a loaded machine, 10 robots: the plain median of the kept samples and
an unconditional line put the robots' estimates ~1.0 ms apart, p50; weighted,
with the drift only where significant, 0.3 ms; benchmarks/show.py.)
"""
from __future__ import annotations

from collections import deque

import numpy as np

WINDOW = 96  # recent samples considered
BEST = 0.35  # fraction of them (lowest delay) kept
MIN_SPAN = 1.0  # seconds the kept samples must span before a drift is fitted
MAX_DRIFT = 1e-3  # |drift| above 1000 ppm is noise, not a clock
SIGNIFICANT = 3.0  # a fitted drift is used only beyond this many standard errors (else it adds noise)


class ClockSync:
    def __init__(self, window: int = WINDOW):
        self.samples: deque[tuple[float, float, float]] = deque(maxlen=window)  # (t4, offset, delay)
        self._fit: tuple[float, float, float] | None = None  # (t ref, offset at ref, drift)

    def add(self, t1: float, t2: float, t3: float, t4: float) -> None:
        delay = (t4 - t1) - (t3 - t2)
        if delay < 0 or t4 < t1:
            return  # impossible: a mangled or foreign sample
        self.samples.append((t4, ((t2 - t1) + (t3 - t4)) / 2.0, delay))
        self._fit = None

    def reset(self) -> None:
        self.samples.clear()
        self._fit = None

    @property
    def ready(self) -> bool:
        return len(self.samples) >= 3

    @property
    def delay(self) -> float:
        """The lowest round-trip delay seen in the window (seconds)."""
        return min((s[2] for s in self.samples), default=float("inf"))

    def offset(self, local: float) -> float:
        """Conductor clock minus local clock, at local time `local`."""
        if not self.samples:
            raise ValueError("no clock samples yet")
        if self._fit is None:
            self._fit = self._estimate()
        tref, off, drift = self._fit
        return off + drift * (local - tref)

    def _estimate(self) -> tuple[float, float, float]:
        a = np.array(self.samples)
        keep = a[np.argsort(a[:, 2], kind="stable")[: max(3, int(np.ceil(len(a) * BEST)))]]
        t, off = keep[:, 0], keep[:, 1]
        w = 1.0 / np.maximum(keep[:, 2], 1e-6)  # a sample's error is at most delay / 2
        tref = float(np.average(t, weights=w * w))
        w2 = w * w
        if len(keep) >= 6 and float(t.max() - t.min()) >= MIN_SPAN:
            # the weighted least-squares line off = at + drift * x (np.polyfit(x, off, 1, w=w) in closed
            # form: a 2x2 system, not an SVD -- this runs at every clock sample, 10 a second)
            x = t - tref
            s0, sx, sxx = float(w2.sum()), float(w2 @ x), float(w2 @ (x * x))
            sy, sxy = float(w2 @ off), float(w2 @ (x * off))
            det = s0 * sxx - sx * sx
            if det > 0:
                drift, at = (s0 * sxy - sx * sy) / det, (sxx * sy - sx * sxy) / det
                residual = w * (off - at - drift * x)
                stderr = float(np.sqrt(s0 / det * float(residual @ residual) / (len(t) - 2)))  # cov[0, 0] = s0 / det
                if SIGNIFICANT * stderr < abs(drift) <= MAX_DRIFT:
                    return tref, float(at), float(drift)
        return tref, float(np.average(off, weights=w2)), 0.0

    def to_local(self, conductor: float, local_now: float) -> float:
        """The local time at which the conductor's clock reads `conductor`, using the
        offset at `local_now` (so ask about times near now: a drift acts between them)."""
        return conductor - self.offset(local_now)
