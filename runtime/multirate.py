"""The filter's bands on a coarse grid, for high runtime rates.

Level k >= 1 of the bank reads the motion only at multiples of 1/30 s from its own frame
(taps 2^k / 30 s apart), so on a grid of `COARSE_RATE` (a multiple of 30 Hz) every tap is
a grid point: the levels there are exact — the motion is a closed-form function of time
and is simply evaluated at the grid's own times, nothing is resampled.  The bands' share
of the output, B = y - c_0 G_0 (bands and blends), is then interpolated to the output
frame with the cubic interpolant of its four nearest grid values (Catmull-Rom: C¹), while G_0 stays
the motion at the frame itself: unit gains still return the motion bit for bit, and at a
grid instant the output is exactly the coarse bank's.

Why: a rebuild after a command evaluates ~1100 grid frames instead of ~8700 output frames
at 1 kHz, and the cascade runs 8x fewer frames.  The switch to a new prediction happens
`defer` grid frames after the stream's next one (the frames already handed to the
interpolation stay as they were), the same frame for a scene event and for the same command
given live; the rebuild is done in slices over the frames in between (`work`).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .filterbank import FilterBank, FilterStream, gains_to_coeffs
from .filterstream import THIN

COARSE_RATE = 120.0  # Hz: the bands' grid (4 samples per 1/30 s tap)
COARSE_FROM = 60.0  # Hz: runtimes faster than this filter their bands on the grid
# A change switches the bands DEFER_GRID grid frames (25 ms) after it, or DEFER_FRAMES output
# frames at low rates, its rebuild (9 slices: 5 source fetches, 4 of the cascade) spread over
# the frames between: longer would lag the low bands behind a command more (a fast move
# filtered LUGUBRIOUS is 0.07 off 30 Hz's after 80 ms), shorter would crowd the slices.
DEFER_GRID = 3
DEFER_FRAMES = 12


def uses_coarse_grid(rate: float) -> bool:
    """Runtimes faster than COARSE_FROM filter their bands on the grid: there a rebuild
    after a command is spread over the frames before its switch (at 100 Hz the per-frame
    bank's rebuild of 850 frames took one 7 ms step)."""
    return rate > COARSE_FROM


def catmull_rom(phi: np.ndarray) -> np.ndarray:
    """Catmull-Rom weights [len(phi), 4] on nodes -1, 0, 1, 2 for points phi in [0, 1].

    Interpolating, local (4 nodes) and C¹ across nodes — a Lagrange cubic's slope would jump
    at every grid frame, a velocity kink the motor would feel at 120 Hz."""
    p = np.asarray(phi, dtype=np.float64)[:, None]
    p2, p3 = p * p, p * p * p
    return np.concatenate(
        [(-p3 + 2.0 * p2 - p) / 2.0, (3.0 * p3 - 5.0 * p2 + 2.0) / 2.0, (-3.0 * p3 + 4.0 * p2 + p) / 2.0, (p3 - p2) / 2.0],
        axis=1,
    )


class CoarseBands:
    """The band levels G_1 .. G_7 (with their blend offsets) on the coarse grid, interpolated
    to output frames; the output frame combines them with its own gains and G_0.

    source(m0, m1) / gains(m0, m1): the motion and gains at grid times m / COARSE_RATE
    (asked for the same ranges).  Grid frames are pulled as the output frames need them
    (up to `need(n)`), so `invalidate()` (before the source changes) switches at the next
    grid frame not yet pulled.
    """

    def __init__(self, rate: float, source: Callable, gains: Callable, mask: np.ndarray, blend_time: float = 0.5) -> None:
        self.rate = float(rate)
        self.grid_rate = COARSE_RATE
        self.bank = FilterBank(COARSE_RATE)
        self.stream = FilterStream(self.bank, source, gains, mask=mask, blend_time=blend_time, deferred=True)
        #: DOFs the filter leaves alone: the output there is the motion itself
        self.stream_pass = np.flatnonzero(~np.asarray(mask, dtype=bool))
        # pulled grid frames [8, D] (G_1 .. G_7 and the output offset): _base .. _base + _count - 1
        # at rows _off .. of _buf
        self._buf: np.ndarray | None = None
        self._off = self._count = self._base = 0
        #: grid frames between a change and its switch
        self.defer = max(DEFER_GRID, math.ceil(DEFER_FRAMES * COARSE_RATE / self.rate))
        # many short frames before the switch (1 kHz: 25 of 1 ms): thinner work items
        if self.defer * self.rate / COARSE_RATE >= 20:
            self.stream.slices = THIN

    def need(self, n: int) -> int:
        """The last grid frame output frame n reads."""
        return math.floor(n * COARSE_RATE / self.rate + 1e-9) + 2

    def invalidate(self, since: float) -> None:
        """The motion changes after time `since` (call before it does). Grid frames after it
        that were already pulled stay as they were handed out, but the new prediction
        re-reads the motion there.  The switch comes `defer` grid frames later (see
        FilterStream.invalidate); `work()` spreads the rebuild over the frames before it."""
        stale = math.floor(since * COARSE_RATE + 1e-9) + 1
        self.stream.invalidate(self.stream.frame, stale_from=stale, defer=self.defer)

    def start_at(self, n: int) -> None:
        """Start (again) at output frame n as bands with no change for `settle` s before it
        would be (FilterStream.start_at on the grid), with the grid frames frame n - 1 read pulled."""
        first = max(0, int(self.weights(n - 1, n)[1][0]))  # the first grid frame frame n - 1 reads
        self.stream.start_at(first)
        self._off = self._count = 0
        self._base = first
        while self.stream.frame <= self.need(n - 1):
            self._push(self.pull())

    @property
    def settle(self) -> float:
        """Seconds after a change enters (at an output frame) until no output frame's grid
        frames carry a trace of it: its switch and blend on the grid (`trace_frames`), the
        grid frames an output frame reads around it, and the grid frame it is invalidated at."""
        return (self.stream.trace_frames(self.defer) + 6) / COARSE_RATE + 1.0 / self.rate

    def work(self, n: int, busy: bool = False) -> bool:
        """After output frame n: one share of a pending rebuild, so that it is done by the
        output frame that pulls its switch.  `busy`: this frame computed motion already —
        skip it while the other frames left can take the work.  Changes no output.
        True: a share was done here."""
        left = self.stream.pending_work
        if not left:
            return False
        # output frames after n that still come before the one pulling the switch frame
        frames = max(1, math.ceil((self.stream.switch_frame - 2) * self.rate / COARSE_RATE - 1e-9) - n - 1)
        if busy and left < frames:
            return False
        self.stream.work(-(-left // frames))
        return True

    def prefetch(self) -> bool:
        """In a frame with time to spare: the source of the stream's next block, ahead of it."""
        return self.stream.prefetch()

    def pull(self) -> np.ndarray:
        """The next grid frame: [8, D] = levels G_1 .. G_7 with their offsets, then the output offset."""
        levels, off = self.stream.next_levels()
        return np.concatenate([levels[1:], off[None, :]])

    def output(self, x: np.ndarray, gains: np.ndarray, nodes: np.ndarray, passthrough: np.ndarray | None = None) -> np.ndarray:
        """y = c_0 x + sum_{k>=1} c_k G_k + offset from interpolated nodes [..., 8, D], the
        frames' own motion x [..., D] and gains [..., 8]; DOFs in `passthrough` are x."""
        c = gains_to_coeffs(gains)
        y = c[..., :1] * x + np.einsum("...k,...kd->...d", c[..., 1:], nodes[..., :-1, :]) + nodes[..., -1, :]
        keep = self.stream_pass if passthrough is None else passthrough
        y[..., keep] = x[..., keep]
        return y

    @staticmethod
    def coeffs(gains: np.ndarray) -> np.ndarray:
        """Gains [n, 8] -> the coefficients [n, 8] `at` takes a row of."""
        return gains_to_coeffs(gains)

    def weights(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """For output frames start..stop-1: their Catmull-Rom weights [n, 4] and first grid
        nodes i0 - 1 [n] (`at` takes one row of each; a block computes them at once)."""
        u = np.arange(start, stop) * COARSE_RATE / self.rate
        i0 = np.floor(u + 1e-9).astype(np.int64)
        return catmull_rom(np.maximum(0.0, u - i0)), i0 - 1

    def at(self, n: int, x: np.ndarray, coeffs: np.ndarray, weights: np.ndarray, first: int) -> np.ndarray:
        """The filtered frame n (frames in order) from its motion x [D], gain coefficients
        [8] and `weights(n, n + 1)` (weights [4], first node)."""
        while self.stream.frame <= first + 3:  # = need(n)
            self._push(self.pull())
        drop = first - self._base  # grid frames no later frame reads
        if drop > 0:
            self._off += drop
            self._count -= drop
            self._base += drop
        if first >= 0:
            rows = self._buf[self._off : self._off + 4]
        else:  # before grid frame 0: held
            rows = self._buf[[self._off + max(i, 0) - self._base for i in range(first, first + 4)]]
        lv = np.dot(weights, rows.reshape(4, -1)).reshape(rows.shape[1:])
        y = coeffs[0] * x
        y += np.dot(coeffs[1:], lv[:-1])
        y += lv[-1]
        y[self.stream_pass] = x[self.stream_pass]
        return y

    def _push(self, node: np.ndarray) -> None:
        """Keep a pulled grid frame (a few at a time: `at` drops the ones behind it)."""
        if self._buf is None:
            self._buf = np.empty((64,) + node.shape)
        if self._off + self._count == len(self._buf):  # at the end: move the few held to the front
            self._buf[: self._count] = self._buf[self._off : self._off + self._count]
            self._off = 0
        self._buf[self._off + self._count] = node
        self._count += 1

    def interpolate(self, nodes: np.ndarray, base: int, start: int, stop: int) -> np.ndarray:
        """Nodes [M, 8, D] (grid frames base ..) interpolated to output frames start..stop-1 (the batch's)."""
        u = np.arange(start, stop) * COARSE_RATE / self.rate
        i0 = np.floor(u + 1e-9).astype(np.int64)
        w = catmull_rom(np.maximum(0.0, u - i0))
        out = np.zeros((stop - start,) + nodes.shape[1:])
        for j in range(4):
            out += w[:, j, None, None] * nodes[np.maximum(i0 - 1 + j, 0) - base]
        return out
