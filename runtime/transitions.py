"""Smooth transitions of many scalar channels toward discrete targets.

The paper integrates discrete weight targets with an exponential filter; a
first-order filter starts with a jump in velocity. Here each change of target
starts a cubic Hermite segment from the channel's current position *and
velocity* to the target, reached with zero velocity after the channel's
duration: position and velocity stay continuous (ease-in/ease-out, as the
animators' principle asks), the target is reached exactly in the stated time,
and after that the channel is exactly the target — so a faded-out action has
weight exactly 0 and costs nothing to skip.

Every channel is a closed-form function of time between commands. That is what
lets batch rendering, stepwise rendering and look-ahead share one formula.
"""
from __future__ import annotations

import numpy as np


class Channels:
    """C channels, each on its own Hermite segment (start time, p0, v0, target, duration)."""

    __slots__ = ("t0", "p0", "v0", "target", "dur")

    def __init__(self, initial: np.ndarray, dur: np.ndarray):
        self.p0 = np.asarray(initial, dtype=np.float64).copy()
        self.v0 = np.zeros(len(self.p0))
        self.target = self.p0.copy()
        self.dur = np.maximum(np.asarray(dur, dtype=np.float64), 1e-9).copy()
        self.t0 = -self.dur  # at rest from the start: the initial "segment" has ended by t = 0

    def copy(self) -> "Channels":
        c = Channels.__new__(Channels)
        c.t0, c.p0, c.v0, c.target, c.dur = self.t0.copy(), self.p0.copy(), self.v0.copy(), self.target.copy(), self.dur.copy()
        return c

    def _s(self, t: np.ndarray, idx) -> np.ndarray:
        s = np.subtract(t[..., None], self.t0[idx])
        s /= self.dur[idx]
        return np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s)  # np.clip's values, in fewer µs

    def _moving(self, t: np.ndarray, idx) -> tuple[np.ndarray, np.ndarray]:
        """Channel indices (into idx) still on their ramp somewhere in t, and all of idx."""
        sel = np.arange(len(self.t0))[idx]
        if len(t) == 0:
            return sel[:0], sel
        return sel[self.t0[sel] + self.dur[sel] > t[0]], sel

    def position(self, t: np.ndarray, idx=slice(None)) -> np.ndarray:
        """Positions at sorted times t[N] → [N, C] (t must not precede a segment's start).

        Channels whose ramp ended before t[0] are exactly their target; only
        the few still moving are evaluated (most are settled at any time)."""
        t = np.asarray(t, dtype=np.float64)
        if isinstance(idx, slice) and idx == slice(None) and len(t):  # all channels: the common case
            moving = (self.t0 + self.dur > t[0]).nonzero()[0]
            out = np.empty((len(t), len(self.t0)))
            out[:] = self.target
            cols = moving
        else:
            moving, sel = self._moving(t, idx)
            out = np.empty((len(t), len(sel)))
            out[:] = self.target[sel]
            if len(moving):
                cols = np.searchsorted(sel, moving) if not np.array_equal(moving, sel) else slice(None)
        if len(moving):
            s = self._s(t, moving)
            one_s = 1.0 - s
            h00 = (1.0 + 2.0 * s) * one_s * one_s
            h10 = s * one_s * one_s
            h01 = s * s * (3.0 - 2.0 * s)
            out[:, cols] = h00 * self.p0[moving] + h10 * (self.dur[moving] * self.v0[moving]) + h01 * self.target[moving]
        return out

    def velocity(self, t: np.ndarray, idx=slice(None)) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        sel = np.arange(len(self.t0))[idx]
        s = self._s(t, sel)
        d00 = 6.0 * s * (s - 1.0)
        d10 = (1.0 - s) * (1.0 - 3.0 * s)
        d01 = 6.0 * s * (1.0 - s)
        return (d00 * self.p0[sel] + d01 * self.target[sel]) / self.dur[sel] + d10 * self.v0[sel]

    def state(self, t: float, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities of channels idx at one time t (a command's start):
        `position` and `velocity` at [t], computed together (the same operations)."""
        t0, dur = self.t0[idx], self.dur[idx]
        s = np.minimum(np.maximum((t - t0) / dur, 0.0), 1.0)
        p0, v0, target = self.p0[idx], self.v0[idx], self.target[idx]
        one_s = 1.0 - s
        pos = (1.0 + 2.0 * s) * one_s * one_s * p0 + s * one_s * one_s * (dur * v0) + s * s * (3.0 - 2.0 * s) * target
        settled = t0 + dur <= t  # exactly the target, as `position` gives
        pos = np.where(settled, target, pos)
        vel = (6.0 * s * (s - 1.0) * p0 + 6.0 * s * (1.0 - s) * target) / dur + (1.0 - s) * (1.0 - 3.0 * s) * v0
        return pos, vel

    def retarget(self, t: float, idx: np.ndarray, target: np.ndarray, dur: np.ndarray | float | None = None,
                 now: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """From time t, move channels `idx` toward `target` (over `dur`, else their own).
        `now`: their `state(t, idx)`, if the caller has it already."""
        idx = np.atleast_1d(np.asarray(idx, dtype=np.intp))
        target = np.asarray(target, dtype=np.float64)
        if target.shape != idx.shape:
            target = np.full(idx.shape, target)
        # A target that is already being approached keeps its segment: re-issuing
        # "HAPPY" every frame from a puppet must not keep restarting the ease.
        change = target != self.target[idx]
        if dur is not None:
            dur = np.maximum(np.asarray(dur, dtype=np.float64), 1e-9)
            if dur.shape != idx.shape:
                dur = np.full(idx.shape, dur)
            change |= dur != self.dur[idx]
        if not change.any():
            return
        sel = idx[change]
        # where each changed channel is now: its new segment's start
        p, v = self.state(t, sel) if now is None else (now[0][change], now[1][change])
        self.t0[sel] = t
        self.p0[sel] = p
        self.v0[sel] = v
        self.target[sel] = target[change]
        if dur is not None:
            self.dur[sel] = dur[change]

    def settled_by(self, t0: float) -> bool:
        """True when no channel moves at or after time t0 (all are at their targets)."""
        return bool(np.all(self.t0 + self.dur <= t0))



def follow(times: np.ndarray, targets: np.ndarray, dur: float, initial: float) -> np.ndarray:
    """One channel of `Channels` retargeted at each of the sorted `times` to `targets`
    there (a no-op where the target is unchanged), from rest at `initial`: its positions
    at those times. The same segments as `Channels.retarget`, for one channel over many
    commands at once (what a recorder measures a take with; tests check they agree)."""
    times = np.asarray(times, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    dur = max(float(dur), 1e-9)
    change = np.flatnonzero(np.r_[targets[:1] != initial, targets[1:] != targets[:-1]])
    n = len(change)
    t0s, p0s, v0s, gs = np.empty(n), np.empty(n), np.empty(n), targets[change]
    t0, p0, v0, g = -dur, float(initial), 0.0, float(initial)
    for m, j in enumerate(change.tolist()):
        t = float(times[j])
        s = min(max((t - t0) / dur, 0.0), 1.0)
        om = 1.0 - s
        p = (1.0 + 2.0 * s) * om * om * p0 + s * om * om * (dur * v0) + s * s * (3.0 - 2.0 * s) * g
        v = (6.0 * s * (s - 1.0) * p0 + 6.0 * s * (1.0 - s) * g) / dur + om * (1.0 - 3.0 * s) * v0
        t0, p0, v0, g = t, p, v, float(gs[m])
        t0s[m], p0s[m], v0s[m] = t0, p0, v0
    seg = np.searchsorted(change, np.arange(len(times)), side="right") - 1
    out = np.full(len(times), float(initial))
    on = seg >= 0
    k = seg[on]
    s = np.clip((times[on] - t0s[k]) / dur, 0.0, 1.0)
    om = 1.0 - s
    out[on] = (1.0 + 2.0 * s) * om * om * p0s[k] + s * om * om * (dur * v0s[k]) + s * s * (3.0 - 2.0 * s) * gs[k]
    return out
