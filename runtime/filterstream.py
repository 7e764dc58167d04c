"""Streaming the filterbank with look-ahead (zero delay) and inertialized source changes.

The filterbank is symmetric: output frame n needs 8.47 s of future motion.  Our motion is
an explicit function of time, so the stream asks its `source` for the future and filters
that; as long as the source does not change, `next()` equals `FilterBank.apply_future` of
the whole signal, frame for frame.

Work is done in blocks of `block` frames.  A block fetches `block` new source frames (at
the far end of the look-ahead window), extends each of the seven levels of the cascade by
`block` frames, and combines the levels for `block` output frames; nothing computed is
ever recomputed.  The levels are pipelined one block apart (level k+1 reads only level-k
frames computed in earlier blocks), so one block is a fixed handful of numpy calls: a
single gather and a batched dot product for all seven levels, whatever the rate.

When a command changes the source, the new filtered output generally jumps (the low bands
average seconds of future).  `invalidate()` records the old prediction first; after the
rebuild an offset (old - new, in position and velocity) is added and decays to zero along
a cubic Hermite over `blend_time` seconds, so position and velocity stay continuous.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, NamedTuple, Union

import numpy as np

from .staged import Staged

if TYPE_CHECKING:
    from .filterbank import FilterBank

N_COEFFS = 8  # G_0 .. G_7

Source = Callable[[int, int], np.ndarray]
GainSource = Callable[[int, int], np.ndarray]


class Inertialization:
    """An offset starting at (dp, dv) at frame `start` that eases to (0, 0) over `length` frames.

    Cubic Hermite: off(s) = h00(s) dp + h10(s) L dv with s = (n - start) / L;
    dv is per frame, so d off / dn = dv at the start, and offset and slope vanish at the end.
    """

    def __init__(self, start: int, dp: np.ndarray, dv: np.ndarray, length: float) -> None:
        self.start, self.dp, self.dv, self.length = start, dp, dv, float(length)

    def done(self, frame: int) -> bool:
        return frame - self.start >= self.length

    def offset(self, frame: int) -> np.ndarray:
        s = (frame - self.start) / self.length
        if s >= 1.0:
            return np.zeros_like(self.dp)
        h00 = (2.0 * s - 3.0) * s * s + 1.0
        h10 = ((s - 2.0) * s + 1.0) * s
        return h00 * self.dp + (h10 * self.length) * self.dv

    def offsets(self, start: int, stop: int) -> np.ndarray:
        """offset(n) for frames start..stop-1 at once → [stop - start, D] (the batch render's)."""
        s = np.minimum((np.arange(start, stop) - self.start) / self.length, 1.0).reshape((-1,) + (1,) * self.dp.ndim)
        h00 = (2.0 * s - 3.0) * s * s + 1.0
        h10 = ((s - 2.0) * s + 1.0) * s
        return h00 * self.dp + (h10 * self.length) * self.dv


def switch_blend(
    start: int, old_prev: np.ndarray, old_f: np.ndarray, new_prev: np.ndarray, new_f: np.ndarray, length: float
) -> Inertialization | None:
    """The offset that carries a signal from its old prediction onto the new one at frame `start`.

    old_prev: what it was at start - 1; old_f: what it was going to be at start;
    new_prev / new_f: the new values at start - 1 / start.  Velocity is the step from
    start - 1 to start, so a signal unchanged before `start` and continuous at it gets
    dp = dv = 0 exactly.
    """
    dp = old_f - new_f
    dv = (old_f - old_prev) - (new_f - new_prev)
    return Inertialization(start, dp, dv, length) if length > 0 else None


def switch_blends(
    start: int,
    old: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    new: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    coeffs: tuple[np.ndarray, np.ndarray],
    length: float,
    passthrough: np.ndarray,
) -> tuple[Inertialization | None, Inertialization | None]:
    """The two offsets of a change at frame `start` (shared by the stream and the batch render).

    old = (output emitted at start - 1, output predicted at start, levels [8, D] at start - 1
    and at start, each with its offsets); new = (unblended output at start - 1 and start,
    levels at start - 1 and start); coeffs = (c at start - 1, c at start).

    The *level* offset carries each band level G_1 .. G_7 from its old course onto its new
    one; it is weighted by the gains like the level itself, so where the gains are 1 (no
    filter) the output is the source exactly, blend or not.  G_0 is the source: its change
    is the new motion itself and is never blended.  The *output* offset takes up what is
    left: nothing when the gains are continuous, the step when they jump (a gain step
    announced with invalidate()).  DOFs in `passthrough` are the source and get neither.
    """
    old_prev, old_f, lo_p, lo_f = old
    new_prev, new_f, ln_p, ln_f = new
    c_prev, c_f = coeffs
    levels = switch_blend(start, lo_p, lo_f, ln_p, ln_f, length)
    if levels is None:
        return None, None
    levels.dp[0] = levels.dv[0] = 0.0
    levels.dp[:, passthrough] = levels.dv[:, passthrough] = 0.0
    # the level offset's share of the output at start - 1 and start, and the source's own change
    lift_p, lift_f = c_prev[1:] @ (lo_p - ln_p)[1:], c_f[1:] @ levels.dp[1:]
    moved_p, moved_f = c_prev[0] * (ln_p[0] - lo_p[0]), c_f[0] * (ln_f[0] - lo_f[0])
    out = switch_blend(start, old_prev + moved_p, old_f + moved_f, new_prev + lift_p, new_f + lift_f, length)
    out.dp[passthrough] = out.dv[passthrough] = 0.0
    return levels, out


# A deferred rebuild's work items: source fetches of `Slices.fetch` frames, then the cascade
# `Slices.levels` levels at a time.  The runtime's source has a large fixed cost per call
# (pet.act on the 120 Hz grid just after a command: ~0.4 ms, plus ~0.8 µs a frame while its
# channels move), so thin slices multiply the work and thick ones fill a frame: the ~1280
# frames of a rebuild are five fetches and four cascade items at 100 Hz (a 10 ms frame,
# 12 frames to the switch).  At 1 kHz (25 frames to the switch) the fetches run in stages
# (`source_staged`) and the cascade a level an item: no item is more than ~0.3 ms.
class Slices(NamedTuple):
    fetch: int = 256
    levels: int = 2


THIN = Slices(256, 1)  # for callers with many short frames before a switch (with source_staged)


class _Deferred:
    """A rebuild in progress: the switch happens at frame `deadline`; until then the stream
    keeps handing out its old prediction while `work()` fetches the new source and runs the
    cascade a slice at a time.  `first`: the frame of the first change it takes in (later
    ones restart it), `stale`: the first frame whose source changed."""

    def __init__(self, first: int, deadline: int, stale: int, lo: int, stop: int, ring: np.ndarray,
                 slices: Slices) -> None:
        self.first, self.deadline, self.stale, self.lo = first, deadline, stale, lo
        self.slices = slices
        self.ring = ring  # the levels go into this spare ring; the switch swaps it in
        self.ranges = [(a, min(a + slices.fetch, stop)) for a in range(lo, stop, slices.fetch)]
        self.xs: list[np.ndarray] = []  # source frames lo .. (fetched so far)
        self.cs: list[np.ndarray] = []  # their gain coefficients (callable gains only)
        self.levels: list[np.ndarray] = []  # G_0 (the window), G_1 .. as computed (and put in `ring`)
        self.cascade = None  # the iterator computing G_1 .. G_7
        self.fetching: tuple[int, int, Staged] | None = None  # a source fetch under way, in stages

    def remaining(self, n_levels: int, fetch_items: int = 1) -> int:
        """Work items left (fetches, then cascade slices); a fetch is `fetch_items` items
        where the source is evaluated in stages (one a item)."""
        left = n_levels + 1 - len(self.levels)  # the window (G_0) is an item too
        fetching = 0 if self.fetching is None else max(1, fetch_items - self.fetching[2].stages)
        return len(self.ranges) * fetch_items + fetching + -(-left // self.slices.levels)


class FilterStream:
    """Zero-delay streaming filter over a deterministic source.

    source(start, stop) -> [stop - start, D]: unfiltered motion, start >= 0 (frames < 0
    are held at frame 0).  gains: gains(start, stop) -> [stop - start, 8] (or a constant
    [8] / [7]); row n applies at output frame n; it is asked for the same frame ranges as
    the source (never past frame + horizon), so a caller can compute both at once.  mask [D] bool: filtered DOFs (None:
    all); the others pass through untouched.  A change to source or gains must be
    announced with invalidate() before it is made.  `deferred`: the caller will defer its
    changes (invalidate(defer=…)); the spare ring their rebuilds fill is then allocated at
    setup, not in the live frame of the first one.
    """

    def __init__(
        self,
        bank: "FilterBank",
        source: Source,
        gains: Union[GainSource, np.ndarray],
        mask: np.ndarray | None = None,
        block: int | None = None,
        blend_time: float = 0.5,
        deferred: bool = False,
    ) -> None:
        from .filterbank import gains_to_coeffs  # here, not at import time: filterbank imports us

        self.bank = bank
        self.source = source
        self._coeffs = gains_to_coeffs
        self.gains = gains
        self.block = int(block) if block is not None else max(32, round(bank.rate / 30.0))
        if self.block < 1:
            raise ValueError("block must be at least 1 frame")
        self.blend_time = float(blend_time)
        # a caller that defers its changes (invalidate(defer=…)) gets the spare ring they fill
        # at setup, so its ~MB of first page faults land in prime(), not in a live frame
        self._reserve_spare = bool(deferred)
        #: the work items of a deferred rebuild (see Slices)
        self.slices = Slices()
        self._mask_arg = None if mask is None else np.asarray(mask, dtype=bool)
        self._frame = 0
        #: heavy operations done so far (block advances, rebuilds, switches, rebuild slices): a
        #: real-time caller skips optional work in a frame that already did one
        self.heavy = 0
        #: source_staged(start, stop): the source's frames as a staged computation
        #: (runtime/staged.py), for a caller that spreads a rebuild's fetches over frames
        self.source_staged: Callable | None = None
        self._fetch_stages = 6  # stages a staged fetch took last time (the work estimate)
        self._last: np.ndarray | None = None  # the last emitted frame
        self._blend: Inertialization | None = None  # offset of the output [D]
        self._lblend: Inertialization | None = None  # offset of the levels [8, D], weighted by the gains
        # at a pending change: emitted f - 1, predicted f, and the levels (with offsets) at f - 1 and f
        self._old: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._stale: int | None = None  # a pending change's first changed frame, if before it
        self._deferred: _Deferred | None = None  # a rebuild spread over the frames before its switch
        self._built = False
        self._prefetched: int | None = None  # the far frame prefetch() last asked for
        self._prefetching: tuple[int, Staged] | None = None  # (that frame, its staged fetch) under way
        self._buffers: tuple[np.ndarray, list[np.ndarray]] | None = None  # see _rebuild_buffers
        m, n = self.block, bank.n_levels
        # While the current block starts at frame a, G_k is known for frames < a + lead[k]:
        # level 7 just covers the block, each lower level is its kernel's width and one
        # block (the pipeline stage) further ahead.  lead[0] - block = lookahead + 7 blocks.
        self._lead = [m * (1 + n - k) + r for k, r in enumerate(bank.reach)]
        # Ring of "slots": frame n of G_k lives in slot n - lead[k], so each block's new
        # frames of all eight levels fill the same `block` slots (one row write).  Mirrored:
        # slot s is stored at rows s % cap and s % cap + cap, so any run of <= cap slots
        # is contiguous and the per-tap indices need no modulo.
        self._cap = 2 * bank.lookahead + (n + 3) * m + 4

    @property
    def frame(self) -> int:
        """The frame the next call to next() returns."""
        return self._frame

    @property
    def horizon(self) -> int:
        """The source is never asked for frames >= frame + horizon (look-ahead + 8 blocks;
        `prefetch()`, called on purpose, asks up to one block further)."""
        return self._lead[0]

    @property
    def switch_frame(self) -> int | None:
        """The frame a deferred change switches at (None: none pending)."""
        return None if self._deferred is None else self._deferred.deadline

    @property
    def pending_work(self) -> int:
        """Work items a deferred change still needs before its switch (0: none)."""
        d = self._deferred
        return 0 if d is None else d.remaining(self.bank.n_levels, self._fetch_stages if self.source_staged else 1)

    @property
    def gains(self) -> Union[GainSource, np.ndarray]:
        return self._gains_arg

    @gains.setter
    def gains(self, gains: Union[GainSource, np.ndarray]) -> None:
        """Replace the gains (call invalidate() first, as for any change)."""
        self._gains_arg = gains
        # constant gains: the coefficients once, [1, 8], broadcast over a block
        self._const = None if callable(gains) else self._coeffs(np.asarray(gains, dtype=np.float64))[None, :]

    # ------------------------------------------------------------ public
    def next(self) -> np.ndarray:
        """The filtered frame `frame` (all D DOFs), then advance."""
        if not self._built or self._deferred is not None or self._old is not None:
            self._due()
        n = self._frame
        i = n - self._a
        if 0 <= i < len(self._y) and self._blend is None and self._lblend is None:
            # settled (the common frame): a row of the block's copy for callers, which nothing reads again
            self._last = self._y[i]
            self._frame = n + 1
            return self._out[i]
        row = self._take(n)
        self._last = row
        self._frame = n + 1
        return row.copy()  # the caller may keep or change it; _last stays ours

    def next_levels(self) -> tuple[np.ndarray, np.ndarray]:
        """The levels of frame `frame` with their offsets [8, D], and its output offset [D]; then advance.

        For a caller that combines the levels itself, with gains and G_0 of another rate:
        its output is sum_k c_k levels[k] + offset.  Unfiltered DOFs get offsets 0."""
        self._due()
        n = self._frame
        row = self._take(n)  # also retires finished blends
        levels = self._levels_at(n, blended=True)
        off = self._blend.offset(n) if self._blend is not None else np.zeros(len(row))
        self._last = row
        self._frame += 1
        return levels, off

    def invalidate(self, frame: int | None = None, stale_from: int | None = None, defer: int = 0) -> None:
        """The source (and/or gains) is about to change for all frames >= frame (= self.frame).

        Call it before making the change: the stream records its current prediction for
        `frame` now, and on the next next() rebuilds from the new source and blends from
        the old prediction to the new one (position, and velocity as the step from frame - 1).
        `stale_from`: the change began earlier, at that frame (a caller that hands out frames
        ahead of its own output, like the coarse bands): the rebuild fetches the source's past
        from there again instead of keeping what it had.
        `defer` > 0: switch `defer` frames later, at `switch_frame`; until then the old
        prediction goes on and `work()` spreads the rebuild over the frames in between.  A
        change while one is deferred restarts it (both are taken in together) and moves the
        switch to `defer` frames after it, but never past 2 · defer after the first.
        """
        f = self._frame if frame is None else int(frame)
        if f != self._frame:
            raise ValueError(f"invalidate({f}): the next frame to output is {self._frame}")
        if not self._built or self._last is None:  # nothing emitted yet: nothing to keep continuous
            self._built, self._old, self._blend, self._lblend, self._deferred = False, None, None, None, None
            return
        if self._old is not None:  # a second change before next(): make the first one now
            self._switch()
        d = self._deferred
        if d is not None and f >= d.deadline:  # its switch is due at this very frame: make it
            self._finish()
            d = None
        stale = f if stale_from is None else min(f, max(1, int(stale_from)))
        if d is not None:  # taken in together with the deferred one
            stale = min(stale, d.stale)
        if defer > 0:
            defer = int(defer)
            if 2 * defer > 7 * self.block:
                # the old prediction's frames before the switch must not read the source
                # fetched after the change (7 blocks of pipeline lie between them)
                raise ValueError(f"defer = {defer} frames: at most {7 * self.block // 2} with blocks of {self.block}")
            first = f if d is None else d.first
            deadline = min(f + defer, first + 2 * defer)
            lo = max(stale, deadline - 1 - self.bank.lookahead)
            if self._spare is None:
                self._spare = np.zeros_like(self._ring)
            self._deferred = _Deferred(first, deadline, stale, lo, deadline + self._lead[0], self._spare, self.slices)
            return
        self._deferred = None
        self._stale = None if stale_from is None and d is None else stale
        self._record_old(f)

    def start_at(self, f: int) -> None:
        """Start (again) at frame f as this stream would be there had it output frames
        0 .. f - 1 of the current source with no change for `trace_frames()` before f: the
        cascade of the source's past and look-ahead (frames < 0 held at frame 0), no blend,
        and the output at f - 1 as the one a next change blends from.  For a late joiner's
        catch-up (Runtime.catch_up): frames before f are never output, equal within rounding."""
        self._built = False
        self._old = self._blend = self._lblend = self._deferred = self._stale = None
        self._prefetched = self._prefetching = None
        self._frame = int(f)
        last = self._rebuild(self._frame)
        self._last = last if f > 0 else None  # at 0 nothing was output: nothing to keep continuous

    def trace_frames(self, defer: int = 0) -> int:
        """Frames after `invalidate(f, defer=defer)` until nothing the stream outputs or keeps
        depends on its prediction before the change: the switch (at most 2 · defer after
        f), then the blend.  From then on it is as `start_at` leaves it."""
        return 2 * int(defer) + int(np.ceil(self.blend_time * self.bank.rate)) + 1

    def work(self, items: int = 1) -> int:
        """Do up to `items` slices of a deferred rebuild (each one source fetch or a couple of
        cascade levels); returns the items left.  Changes no output: what is not done by the
        switch is done then."""
        d = self._deferred
        while d is not None and items > 0 and self._work_item(d):
            items -= 1
        return self.pending_work

    def prefetch(self) -> bool:
        """Ask the source now for the frames the next block will fetch, so that a caller
        caching them (the runtime does) has them ready when the block comes; changes no
        output.  With `source_staged`, one stage of it a call.  False: nothing to ask (not
        built, or asked already)."""
        if not self._built:
            return False
        far = self._a + self._lead[0]  # what _advance fetches next
        going = self._prefetching
        if going is not None and going[0] != far:  # a block came in between: that one is moot
            going = self._prefetching = None
        if going is None:
            if self._prefetched == far:
                return False
            self._prefetched = far
            if self.source_staged is None:
                self.source(far, far + self.block)
                if self._const is None:
                    self._gains_arg(far, far + self.block)
                return True
            going = self._prefetching = (far, Staged(self.source_staged(far, far + self.block)))
        if going[1].advance():
            self._prefetching = None
            if self._const is None:
                self._gains_arg(far, far + self.block)
        return True

    def prime(self) -> None:
        """Do the work the next next() would do first (fill or rebuild the look-ahead) now,
        and all of a deferred rebuild's slices (its switch still comes at its frame)."""
        self._due()
        while self._deferred is not None and self._work_item(self._deferred):
            pass

    def _due(self) -> None:
        """What must happen before frame `frame` is output: the first fill, or a change's switch."""
        if not self._built:
            self._rebuild(self._frame)
        elif self._deferred is not None and self._frame >= self._deferred.deadline:
            self._finish()
        elif self._old is not None:
            self._switch()

    # ------------------------------------------------------------ inputs
    def _gains(self, start: int, stop: int) -> np.ndarray:
        """Coefficients [stop - start, 8] (or [1, 8] for constant gains) for output frames start..stop-1."""
        if self._const is not None:
            return self._const
        c = self._coeffs(np.asarray(self._gains_arg(start, stop), dtype=np.float64))
        if c.shape != (stop - start, N_COEFFS):
            raise ValueError(f"gains({start}, {stop}) returned {c.shape[0]} rows")
        return c

    def _fetch(self, start: int, stop: int) -> np.ndarray:
        return self._checked(self.source(start, stop), start, stop)

    def _checked(self, x, start: int, stop: int) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if x.shape[0] != stop - start:
            raise ValueError(f"source({start}, {stop}) returned {x.shape[0]} frames")
        return x

    # ------------------------------------------------------------ ring
    def _setup(self, d: int) -> None:
        bank, m, cap = self.bank, self.block, self._cap
        mask = np.ones(d, dtype=bool) if self._mask_arg is None else self._mask_arg
        if mask.shape != (d,):
            raise ValueError(f"mask has shape {mask.shape}, the source has {d} DOFs")
        self._pass = np.flatnonzero(~mask)  # DOFs passed through untouched
        self._ring = np.zeros((2 * cap, N_COEFFS, d))
        # a second ring for deferred rebuilds, swapped in at their switch
        self._spare: np.ndarray | None = np.zeros_like(self._ring) if self._reserve_spare else None
        if self._reserve_spare:  # and their window and cascade buffers, written once: faulted in now
            window, cascade = self._rebuild_buffers(bank.lookahead + 1 + self._lead[0], (d,))
            for buf in (window, *cascade):
                buf.fill(0.0)
        # per-frame gain coefficients, fetched with the source (same frame ranges, so a
        # caller computing both at once computes each frame once), in the level-0 slots
        self._cring = np.zeros((2 * cap, N_COEFFS))
        self._cring_filled = False
        self._flat = self._ring.reshape(-1, d)  # row (slot row) * 8 + level
        ar = np.arange(m)
        self._ar = ar
        # Level k+1's new frames read G_k at slots a - block - 2 w_k + j (a = current block
        # start, j < block + 2 w_k): gather rows for tap t, frame i; padded taps weigh 0.
        ntap = max(len(offs) for offs, _ in bank.taps)
        rel = np.zeros((bank.n_levels, ntap, m), dtype=np.int64)
        self._wts = np.zeros((bank.n_levels, 1, ntap))
        for k, (offs, w) in enumerate(bank.taps):
            o = np.concatenate([offs, np.zeros(ntap - len(offs), dtype=np.int64)])
            rel[k] = ((o + bank.widths[k])[:, None] + ar) * N_COEFFS + k
            self._wts[k, 0, : len(w)] = w
        self._rel = rel
        self._read_back = [m + 2 * w for w in bank.widths]
        self._out_rel = ar[None, :] * N_COEFFS + np.arange(N_COEFFS)[:, None]  # [8, block]

    def _put(self, level: int | slice, slot: int, values: np.ndarray, ring: np.ndarray | None = None) -> None:
        """Write values [n, ...] of one level (slice(None): all) into slots slot .. slot + n - 1."""
        ring = self._ring if ring is None else ring
        cap, n = self._cap, len(values)
        p = slot % cap
        head = min(n, cap - p)  # slots before the ring wraps
        for at in (p, p + cap):
            ring[at : at + head, level] = values[:head]
        if head < n:
            ring[: n - head, level] = values[head:]
            ring[cap : cap + n - head, level] = values[head:]

    def _take(self, n: int) -> np.ndarray:
        """The output frame n as emitted (with the blend offset); n >= the current block start."""
        while n >= self._a + self.block:
            self._advance()
        row = self._y[n - self._a]  # a view: each block's outputs are a new array, never written again
        if self._lblend is not None:
            if self._lblend.done(n):
                self._lblend = None
            else:
                row = row + self._coeff_at(n) @ self._lblend.offset(n)
        if self._blend is not None:
            if self._blend.done(n):
                self._blend = None
            else:
                row = row + self._blend.offset(n)
        return row

    def _levels_at(self, n: int, blended: bool = False) -> np.ndarray:
        """G_0 .. G_7 at frame n [8, D], read from the ring (with the level offset if `blended`)."""
        slots = (n - np.asarray(self._lead)) % self._cap
        g = self._ring[slots, np.arange(N_COEFFS)]
        if blended and self._lblend is not None and not self._lblend.done(n):
            g = g + self._lblend.offset(n)
        return g

    def _coeff_at(self, n: int) -> np.ndarray:
        """The coefficients c [8] of output frame n (fetched with the source)."""
        return self._const[0] if self._const is not None else self._cring[(n - self._lead[0]) % self._cap]

    def _output(self, g: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Combine levels g [8, n, D] with coefficients c [n, 8] or [1, 8]; unfiltered DOFs pass."""
        if len(c) == 1:
            y = np.dot(c[0], g.reshape(N_COEFFS, -1)).reshape(g.shape[1:])
        else:
            y = np.einsum("nk,knd->nd", c, g)
        if len(self._pass):
            y[:, self._pass] = g[0][:, self._pass]
        return y

    # ------------------------------------------------------------ blocks
    def _rebuild(self, f: int, pre: tuple | None = None, placed: bool = False) -> np.ndarray:
        """(Re)start the cascade with the block at output frame f, from the current source.

        Frames < f come from the ring (the source is unchanged there) or, at f = 0, are
        held at frame 0.  `pre`: the levels and coefficients a deferred rebuild computed
        already (`placed`: and put in the ring).  Returns the (unblended) output at frame f - 1.
        """
        self.heavy += 1
        if pre is None:
            window, c_prev, c_new = self._gather(f)
            pre = (self.bank.levels(window), c_prev, c_new)
        return self._install(f, *pre, placed=placed)

    def _gather(self, f: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """The window of source frames [f - 1 - lookahead, f + lead[0]) a rebuild at f filters,
        and the coefficients at f - 1 and from f on (None for constant gains)."""
        bank, lead = self.bank, self._lead
        h = bank.lookahead
        if not self._built:  # a start (at 0, or `start_at`): the past is the source's, held before frame 0
            lo = f - 1 - h
            x = self._fetch(max(0, lo), f + lead[0])  # one call: the past and the look-ahead
            self._setup(x.shape[1])
            window = np.concatenate([np.repeat(x[:1], max(0, -lo), axis=0), x])
            if self._const is not None:
                return window, None, None
            c_new = self._gains(f, f + lead[0])
            return window, (c_new[:1] if f == 0 else self._gains(f - 1, f)), c_new  # frame -1: frame 0's gains
        new = self._fetch(f, f + lead[0])
        stale = self._stale if self._stale is not None and self._stale < f else None
        a = f if stale is None else max(stale, f - 1 - h)  # the source changed there too: fetch it again
        past = self._ring_source(f - 1 - h, a)
        if a < f:
            past = np.concatenate([past, self._fetch(a, f)])
        if self._const is not None:
            return np.concatenate([past, new]), None, None
        c_new = self._gains(f, f + lead[0])
        if self._cring_filled and stale is None:  # unchanged before f, as promised
            p = (f - 1 - lead[0]) % self._cap
            c_prev = self._cring[p : p + 1].copy()
        else:  # the gains were constant until now
            c_prev = self._gains(f - 1, f)
        return np.concatenate([past, new]), c_prev, c_new

    def _place(self, ring: np.ndarray, f: int, k: int, g: np.ndarray) -> None:
        """Level k of a rebuild's window at f into `ring`: its frames f - 1 - reach[k] .. < f + lead[k]."""
        first = f - 1 - self.bank.reach[k]
        self._put(k, first - self._lead[k], g[: f + self._lead[k] - first], ring)

    def _ring_source(self, start: int, stop: int) -> np.ndarray:
        """The source frames start..stop-1 kept in the ring (G_0), a copy."""
        p = (start - self._lead[0]) % self._cap
        return self._ring[p : p + max(0, stop - start), 0].copy()

    def _install(
        self, f: int, lv: list[np.ndarray], c_prev: np.ndarray | None, c_new: np.ndarray | None, placed: bool = False
    ) -> np.ndarray:
        """Put a rebuild's levels (of the window at f; unless `placed` already) and coefficients
        into the ring and combine the first block; returns the output at f - 1."""
        bank, m, lead = self.bank, self.block, self._lead
        if not placed:
            for k, g in enumerate(lv):
                self._place(self._ring, f, k, g)
        g = np.stack([lv[k][r : r + m + 1] for k, r in enumerate(bank.reach)])  # frames f - 1 .. f + m - 1
        if self._const is not None:
            c = self._const
        else:
            p = (f - 1 - lead[0]) % self._cap
            self._put(slice(None), f - 1 - lead[0], np.concatenate([c_prev, c_new]), self._cring)
            c = self._cring[p : p + m + 1]
        self._cring_filled = self._const is None
        y = self._output(g, c)
        self._a, self._y = f, y[1:]
        self._out = self._y.copy()  # next()'s rows: the caller may change them, _y stays ours
        self._built = True
        return y[0]

    def _work_item(self, d: _Deferred) -> bool:
        """One slice of a deferred rebuild: a source fetch, or a few cascade levels. False: all done."""
        self.heavy += 1
        if d.fetching is None and d.ranges and self.source_staged is not None:
            a, b = d.ranges.pop(0)
            d.fetching = (a, b, Staged(self.source_staged(a, b)))
        if d.fetching is not None:  # one stage of the fetch
            a, b, fetch = d.fetching
            if fetch.advance():
                d.fetching = None
                self._fetch_stages = max(1, fetch.stages)
                d.xs.append(self._checked(fetch.result(), a, b))
                if self._const is None:
                    d.cs.append(self._gains(a, b))
            return True
        if d.ranges:
            a, b = d.ranges.pop(0)
            d.xs.append(self._fetch(a, b))
            if self._const is None:
                d.cs.append(self._gains(a, b))
            return True
        if not d.levels:  # the window: the kept past, then the new source (an item of its own)
            h, f = self.bank.lookahead, d.deadline
            parts = [self._ring_source(f - 1 - h, d.lo), *d.xs]
            rows = sum(len(x) for x in parts)
            window, scratch = self._rebuild_buffers(rows, parts[0].shape[1:])
            d.levels = [np.concatenate(parts, out=window[:rows])]
            d.cascade = self.bank.iter_levels(d.levels[0], scratch)
            self._place(d.ring, f, 0, d.levels[0])
            return True
        if len(d.levels) > self.bank.n_levels:
            return False
        for _ in range(d.slices.levels):
            nxt = next(d.cascade, None)
            if nxt is not None:
                self._place(d.ring, d.deadline, len(d.levels), nxt)
                d.levels.append(nxt)
        return True

    def _rebuild_buffers(self, rows: int, shape: tuple[int, ...]) -> tuple[np.ndarray, list[np.ndarray]]:
        """A deferred rebuild's window and cascade buffers, kept from one rebuild to the next:
        ~2 MB a rebuild, fresh memory each time, was page faults worth ~0.3 ms of a frame per
        level.  One rebuild at a time uses them, until its switch installs (copies) its levels."""
        bufs = self._buffers
        if bufs is None or len(bufs[0]) < rows or bufs[0].shape[1:] != shape:
            rows = max(rows, 0 if bufs is None else len(bufs[0])) + 256  # room for a longer window next time
            bufs = self._buffers = (np.zeros((rows,) + shape), [np.zeros((rows,) + shape) for _ in range(self.bank.n_levels + 1)])
        return bufs

    def _finish(self) -> None:
        """A deferred change's switch, at its frame: the rest of its work, then the blend."""
        d = self._deferred
        while self._work_item(d):
            pass
        self._deferred = None
        f = self._frame
        pre = None
        if self._const is None:
            c = np.concatenate(d.cs)
            pre = (d.levels, c[f - 1 - d.lo : f - d.lo], c[f - d.lo :])
        else:
            pre = (d.levels, None, None)
        self._record_old(f)  # from the old ring, then the new one takes its place
        self._ring, self._spare = d.ring, self._ring
        self._flat = self._ring.reshape(-1, self._ring.shape[2])
        self._switch(pre, placed=True)

    def _record_old(self, f: int) -> None:
        """Keep what the stream was going to output at f (and output at f - 1), before a change."""
        predicted = self._take(f)
        self._old = (self._last, predicted, self._levels_at(f - 1, True), self._levels_at(f, True))

    def _advance(self) -> None:
        """The next block: extend levels 1..7 and the source by `block` frames, combine `block` outputs."""
        self.heavy += 1
        m, cap, a = self.block, self._cap, self._a
        bases = np.array([(a - back) % cap for back in self._read_back]) * N_COEFFS
        vals = self._flat.take((self._rel + bases[:, None, None]).ravel(), axis=0)
        nlev, ntap = self._wts.shape[0], self._wts.shape[2]
        new = np.matmul(self._wts, vals.reshape(nlev, ntap, -1)).reshape(nlev, m, -1)
        rows = np.empty((m, N_COEFFS, new.shape[2]))
        far = a + self._lead[0]  # the source's new frames far..far+m-1 go to slots a..a+m-1
        rows[:, 0] = self._fetch(far, far + m)
        rows[:, 1:] = new.transpose(1, 0, 2)
        self._put(slice(None), a, rows)
        if self._const is None:
            self._put(slice(None), a, self._gains(far, far + m), self._cring)
        a += m
        outs = np.array([(a - ld) % cap for ld in self._lead]) * N_COEFFS
        g = self._flat.take((self._out_rel + outs[:, None]).ravel(), axis=0).reshape(N_COEFFS, m, -1)
        if self._const is None:
            p = (a - self._lead[0]) % cap
            c = self._cring[p : p + m]
        else:
            c = self._const
        self._y = self._output(g, c)
        self._out = self._y.copy()
        self._a = a

    def _switch(self, pre: tuple | None = None, placed: bool = False) -> None:
        """Rebuild from the changed source and blend from the old prediction to the new."""
        old = self._old
        self._old = None
        self._prefetched = self._prefetching = None  # of the old source: ask the new one
        # older offsets are part of the old prediction, hence of the new ones
        self._blend = self._lblend = None
        f = self._frame
        new_prev = self._rebuild(f, pre, placed)
        self._stale = None
        new = (new_prev, self._y[0], self._levels_at(f - 1), self._levels_at(f))
        coeffs = (self._coeff_at(f - 1), self._coeff_at(f))
        self._lblend, self._blend = switch_blends(f, old, new, coeffs, self.blend_time * self.bank.rate, self._pass)
