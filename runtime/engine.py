"""The runtime: a Plan in, frames of DOF targets out — stepwise or in batch.

Both modes run the same code: frames are computed in blocks by evaluating the
closed-form state (see `timeline.py`) at the frame times ``i / rate``. Stepwise
mode computes a block ahead and serves it frame by frame (the paper's "compute
ahead"; a live command drops what was computed ahead of it), batch mode asks
for all frames at once. Because every value is a function of time alone, a 30
Hz and a 1 kHz run agree at their common times, and stepwise equals batch.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Generator

import numpy as np

from animotion.diagnostics import CommandError, suggest

from . import bounds
from . import commands as C
from . import events as E
from .compositor import Compositor, Frames
from .events import Event, Kind, idle_events
from .keyframes import evaluate as curve_at
from .plan import Plan
from .programs import Programs
from .staged import Staged, drain
from .status import RuntimeStatus, snapshot
from .timeline import DEFAULT_TEMPO_WARP, Dynamics, Timeline

CHUNK = 16384  # frames per batch block: big enough for numpy, small enough for memory
# At high rates a live command acts this long after the frame it follows (8 frames at 1 kHz),
# so that its evaluation is done in stages over the frames before it shows (runtime/staged.py):
# evaluating a block of a moving state is ~0.6 ms, most of a 1 ms frame.
LEAD_TIME = 0.008
LEAD_FROM = 500.0  # Hz: slower runtimes act on a command at once (a frame has time for it)
STAGE_BUDGET = 0.3  # of a frame period: a step advances a staged block while under it
# frames between trims of the command history (`_forget`): what it frees (a few hundred small
# arrays a second of puppeteering) costs a frame ~0.04 ms this often, ~0.35 ms at 4096
FORGET_EVERY = 512
# seconds: what the next stage is taken to cost at least (stages differ: after a few short ones
# of a plan's numbering may come one of ~0.3 ms, which "as long as the last" let run past the budget)
STAGE_GUESS = 0.15e-3
STREAM_BLOCK = 128  # frames a block of the per-frame stream (rates up to 60 Hz): docs/filterbank.md


def frame_count(duration: float, rate: float) -> int:
    """Frames in [0, duration): t = i / rate for i < duration · rate."""
    return max(0, int(np.floor(duration * rate + 1e-9)))


def default_block(rate: float) -> int:
    """Most frames computed ahead per refill: 64 at 1 kHz and above, up to 16 times more
    (same cost per refill relative to the frame period) at lower rates."""
    return 64 * int(min(16, max(1, round(1000.0 / rate))))


def entry_frame(t: float, rate: float) -> int:
    """The frame at which an event at time t enters the filter's look-ahead: the first
    frame after t (a live command at the time of frame i acts from frame i + 1); events
    at or before 0 are the initial state, frame 0."""
    if t <= 0.0:
        return 0
    f = int(np.floor(t * rate)) + 1
    while f > 1 and (f - 1) / rate > t:
        f -= 1
    while f / rate <= t:
        f += 1
    return f


def seen_from(t: float, rate: float) -> int:
    """The first frame that sees an event at time t (each frame sees the events at or
    before its own time)."""
    f = max(0, math.ceil(t * rate - 1e-9))
    while f > 0 and (f - 1) / rate >= t:
        f -= 1
    while f / rate < t:
        f += 1
    return f


def scene_events(plan: Plan, scene: str | None, behaviour: str | None, idle: bool = False,
                 rate: float | None = None) -> list[Event]:
    """The events a run starts with: a scene's, or a behaviour selected at 0. With
    `idle`, a run without `behaviour` starts in the robot's idle behaviour (at 0,
    before the scene's events); a behaviour given by name replaces it. With `rate`,
    a scene's curve events become `set` events on that frame grid (`curve_events`)."""
    if scene is not None and behaviour is not None:
        raise CommandError("choose a scene or a behaviour, not both")
    if idle and behaviour is None:
        return idle_events(plan, 0.0) + scene_events(plan, scene, None, rate=rate)
    if scene is not None:
        s = _lookup(plan, "scene", scene)
        sl = plan.scene_events(s)
        events = [
            Event(float(plan.ev_time[e]), int(plan.ev_kind[e]), int(plan.ev_target[e]), float(plan.ev_a[e]), float(plan.ev_b[e]))
            for e in range(sl.start, sl.stop)
        ]
        return curve_events(plan, events, float(plan.scene_duration[s]), rate) if rate is not None else events
    if behaviour is not None:
        return [Event(0.0, Kind.SELECT, _lookup(plan, "behaviour", behaviour), 1.0)]
    return []


def curve_events(plan: Plan, events: list[Event], end: float, rate: float) -> list[Event]:
    """Each `curve` event replaced by the `set` events of its input's target following the
    curve on the frame grid i / rate — the input is steered as a puppeteer's stick steers
    it, one retarget per frame where the curve moves — from the event's time until the
    curve ends (a looping one: until the scene's last event), or another `set` of the input."""
    out: list[Event] = []
    budget = bounds.MAX_CURVE_SETS
    for n, ev in enumerate(events):
        if ev.kind != Kind.CURVE:
            out.append(ev)
            continue
        knots, coef, period = plan.curve(int(ev.a))
        stop = ev.time + (knots[-1] if not period else max(end - ev.time, knots[-1]))
        later = [e.time for e in events[n + 1 :] if e.kind in (Kind.SET, Kind.CURVE) and e.target == ev.target]
        stop = min([stop, *later])
        first, last = int(np.floor(ev.time * rate)) + 1, int(np.floor(stop * rate))
        budget -= max(0, last - first + 2)
        if budget < 0:  # counted before anything is allocated: a week-long curve must not hang a start
            raise CommandError(
                f"the scene's curves need more than {bounds.MAX_CURVE_SETS:,} retargets at {rate:g} Hz (one a frame"
                f" while a curve moves; {plan.input_names[ev.target]}'s from {ev.time:g} s runs to {stop:g} s):"
                " shorten the curves or lower --rate")
        times = np.concatenate([[ev.time], np.arange(first, last + 1) / rate])
        times = times[times < stop] if later and later[0] == stop else times
        values = curve_at(knots, coef, period, times - ev.time)
        moved = np.r_[True, np.diff(values) != 0.0]
        out.extend(Event(float(t), Kind.SET, ev.target, float(v)) for t, v in zip(times[moved], values[moved]))
    out.sort(key=lambda e: e.time)  # stable: source order kept at equal times
    return out


def _lookup(plan: Plan, table: str, name: str) -> int:
    try:
        return plan.index(table, name)
    except KeyError:
        names = getattr(plan, f"{table}_names")
        close = suggest(name, names)
        hint = (f"; did you mean {close!r}?" if close else "") + (f" (it has: {', '.join(names)})" if names else f" (it has no {table}s)")
        raise CommandError(f"the program has no {table} named {name!r}{hint}") from None


@dataclass
class Render:
    times: np.ndarray  # [N] = i / rate
    values: np.ndarray  # [N, D] DOF targets (normalized, after compositor and filterbank)
    activations: np.ndarray | None  # [N, B] effective behaviour activations
    dof_names: list[str] = field(default_factory=list)
    behaviour_names: list[str] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)


class Runtime:
    """One running program. `step()` gives the next frame; `command()` steers it."""

    def __init__(
        self,
        plan: Plan,
        *,
        rate: float = 30.0,
        seed: int = 0,
        scene: str | None = None,
        behaviour: str | None = None,
        filter: str | None = None,
        tempo_warp: float = DEFAULT_TEMPO_WARP,
        block: int | None = None,
        idle: bool = False,
    ):
        if not rate > 0:
            raise CommandError(f"the frame rate must be positive, not {rate}")
        self.plan, self.rate, self.seed = plan, float(rate), int(seed)
        self.period = 1.0 / self.rate
        self.programs = Programs(plan, self.seed)
        self.compositor = Compositor(plan, self.programs)
        initial_filter = _lookup(plan, "filter", filter) if filter is not None else -1
        events = scene_events(plan, scene, behaviour, idle, rate=self.rate)  # idle: a live session (puppet, run, preview, demo)
        self.timeline = Timeline(Dynamics(plan, tempo_warp=tempo_warp, initial_filter=initial_filter), events)
        self.scene_end = max((e.time for e in events), default=0.0)
        self.filtering = len(plan.filter_names) > 0
        # Frames computed ahead per refill. A refill costs a fixed call overhead (~0.5 ms)
        # plus ~1.5 µs a frame, so: 64 frames right after a command (a puppet may send
        # one every frame, and a command drops what was computed ahead), then doubling
        # while no command comes, up to `block` — 64 at 1 kHz (a refill fits in a frame
        # period), more at lower rates, where a frame period is longer (1024 at 30 Hz).
        self.block = int(block) if block else default_block(self.rate)
        self._span = min(64, self.block)  # the next refill's size
        self.frame = 0  # index of the next frame step() returns
        self.time = 0.0  # time of the last frame returned
        self._cache: tuple[int, int, Frames] | None = None  # frames served to the filter stream
        self._block_start = 0
        self._stream = None
        self._bank = None
        self._coarse = None  # the bands on a coarse grid (runtimes above COARSE_RATE)
        self._coarse_cache: list[tuple[int, int, Frames]] | None = None
        self._block_fr: Frames | None = None  # frames computed ahead (unfiltered plans, and the coarse path)
        self._block_c = self._block_w = None  # coarse path: the block's coefficients and weights
        self._next_block: tuple | None = None  # the block after it, computed in a quiet frame
        self._staged: tuple[int, Staged] | None = None  # (start, its evaluation in stages): the next block
        self._block_stages = [0] * 8  # stages the last blocks' evaluations took
        self._usual_stages = 0  # their median (pacing the next one), updated as each is done
        # plans built ahead for commands that may come: (state, its behaviours' targets,
        # behaviours left, time); see _foresee
        self._foreseen: tuple | None = None
        self._foreseen_done: set[tuple[bytes, int]] = set()  # (behaviours' targets, behaviour) foreseen
        self._commanded = False  # a command was filed ahead since the last step (see step)
        # the per-frame filter's past holds frames before this one that a command acts on but went
        # without it (it came late): the timeline says otherwise until they leave the look-ahead
        self._past_differs: int | None = None
        self._foresight = True  # off while catching up (`catch_up`): no command comes in the past
        # The filter's look-ahead is causal: it extrapolates the state as it is at frame
        # `_present` (events before that frame's time) and never reads a later event;
        # `_pending` is the time of the first event it has not seen yet (None: not known).
        self._present = 0
        self._pending: float | None = None
        self._epoch = 0  # counts the changes of the present (commands, entries): a staged fetch's validity
        self._computed = 0  # evaluations begun (compute_staged): a step that began one does no optional work
        # called with the events each live command resolves to (a recorder: runtime/recorder.py)
        self.listeners: list[Callable[[list[Event]], None]] = []
        #: a live command (`command`) acts this many frames after the last frame returned
        #: (0: at it, as below LEAD_FROM Hz)
        self.lead_frames = math.ceil(LEAD_TIME * self.rate - 1e-9) if self.rate >= LEAD_FROM else 0
        if self.filtering:
            from .filterbank import FilterBank, FilterStream
            from .multirate import CoarseBands, uses_coarse_grid

            mask = plan.dof_filtered.astype(bool)
            if uses_coarse_grid(self.rate):
                self._coarse = CoarseBands(self.rate, self._coarse_x, self._coarse_gains, mask)
                self._bank, self._stream = self._coarse.bank, self._coarse.stream
                if self.rate >= LEAD_FROM:
                    self._stream.source_staged = self._coarse_x_staged  # a rebuild's fetches in stages too
            else:
                self._bank = FilterBank(self.rate)
                self._stream = FilterStream(self._bank, self._source_x, self._source_gains, mask=mask, block=STREAM_BLOCK)

    @property
    def _blocks_ahead(self) -> bool:
        """Frames are computed ahead in blocks (`_ahead`): unfiltered plans, and the bands on
        the coarse grid; below COARSE_FROM Hz a filtered plan's frames come from its stream."""
        return self._stream is None or self._coarse is not None

    # ------------------------------------------------------------ computing frames
    def compute(self, start: int, stop: int, out: np.ndarray | None = None, before: float | None = None) -> Frames:
        """Unfiltered frames start..stop-1 (DOF targets written into `out` if given).

        `before`: the present state extrapolated — only events earlier than that time count."""
        return self.compute_at(np.arange(start, stop, dtype=np.float64) / self.rate, out, before)

    def compute_at(self, t: np.ndarray, out: np.ndarray | None = None, before: float | None = None) -> Frames:
        """Unfiltered frames at the sorted times t (any times: the motion is a function of time)."""
        return drain(self.compute_staged(t, out, before))

    def compute_staged(self, t: np.ndarray, out: np.ndarray | None = None,
                       before: float | None = None) -> Generator[None, None, Frames]:
        """`compute_at` in stages of ~0.1 ms (runtime/staged.py): the state the frames see
        (replaying the events before them), then each state's evaluation."""
        D, B = self.plan.n_dofs, self.plan.n_behaviours
        self._computed += 1
        x = np.empty((len(t), D)) if out is None else out
        act = np.empty((len(t), B))
        gains = np.empty((len(t), 8)) if self.filtering else None
        yield from self.timeline.materialize_staged(t, before)
        for sl, dyn in self.timeline.segments(t, before):
            if sl.start == 0:
                yield  # the states are made: a stage of their own after a command
            fr = yield from self.compositor.frames_staged(dyn, t[sl], self.filtering)
            x[sl], act[sl] = fr.x, fr.activations
            if gains is not None:
                gains[sl] = fr.gains
        return Frames(x, act, gains)

    def _cached(self, start: int, stop: int) -> Frames:
        """Frames for the filter stream, which asks in small blocks: compute at least
        `self.block` frames at a time and serve slices (valid until a command)."""
        c = self._cache
        if c is None or not (c[0] <= start and stop <= c[1]):
            span = max(stop - start, self._refill())
            c = self._cache = (start, start + span, self.compute(start, start + span, before=self._cutoff(self._present)))
        i, j = start - c[0], stop - c[0]
        fr = c[2]
        return Frames(fr.x[i:j], fr.activations[i:j], None if fr.gains is None else fr.gains[i:j])

    def _refill(self) -> int:
        """Frames to compute ahead now; the next refill doubles it, up to `self.block`."""
        n = self._span
        self._span = min(2 * n, self.block)
        return n

    def _cutoff(self, frame: int) -> float:
        """The look-ahead at `frame` sees the events before the frame's time (at frame 0: those at 0)."""
        return frame / self.rate if frame > 0 else float(np.nextafter(0.0, 1.0))

    def _coarse_frames(self, start: int, stop: int) -> Frames:
        """The motion at grid times m / COARSE_RATE for the coarse bands (present state extrapolated)."""
        return drain(self._coarse_frames_staged(start, stop))

    def _coarse_frames_staged(self, start: int, stop: int) -> Generator[None, None, Frames]:
        """`_coarse_frames` in stages (a rebuild's fetch at high rates, runtime/staged.py)."""
        # the last two ranges: a rebuild asks for the past again between its source and gains
        cached = self._coarse_cache or []
        c = next((c for c in cached if c[0] <= start and stop <= c[1]), None)
        if c is None:
            span = max(stop - start, 64)
            t = np.arange(start, start + span, dtype=np.float64) / self._coarse.grid_rate
            epoch = self._epoch
            c = (start, start + span, (yield from self.compute_staged(t, before=self._cutoff(self._present))))
            if epoch == self._epoch:  # no command or event came in between: still the present's
                self._coarse_cache = [c] + (self._coarse_cache or [])[:1]
        i, j = start - c[0], stop - c[0]
        return Frames(c[2].x[i:j], c[2].activations[i:j], c[2].gains[i:j])

    def _coarse_x(self, start: int, stop: int) -> np.ndarray:
        return self._coarse_frames(start, stop).x

    def _coarse_x_staged(self, start: int, stop: int) -> Generator[None, None, np.ndarray]:
        return (yield from self._coarse_frames_staged(start, stop)).x

    def _coarse_gains(self, start: int, stop: int) -> np.ndarray:
        return self._coarse_frames(start, stop).gains

    def _source_x(self, start: int, stop: int) -> np.ndarray:
        return self._cached(start, stop).x

    def _source_gains(self, start: int, stop: int) -> np.ndarray:
        return self._cached(start, stop).gains

    # ------------------------------------------------------------ stepwise
    def step(self, dt: float | None = None) -> np.ndarray:
        """The next frame (DOF targets, float64[D]); frames lie on the grid i / rate."""
        if dt is not None and abs(dt - self.period) > 1e-9 * self.period:
            raise ValueError(f"this runtime steps at {self.rate:g} Hz (dt = {self.period:g} s); make one with rate = 1 / dt")
        n = self.frame
        # a command filed ahead since the last step: this frame paid for filing it, so its
        # block's stages start in the next one (lead_frames - 2 more follow)
        commanded, self._commanded = self._commanded, False
        if self._stream is not None:
            if self._pending is None:
                self._pending = self.timeline.first_event_from(self._cutoff(self._present))
            if self._pending < n / self.rate:  # a scheduled (or drive's) event has happened: it enters now
                self._enter(n)
            if self._coarse is not None:
                t0 = time.perf_counter()
                stream = self._stream
                heavy = self._computed + stream.heavy  # heavy work so far: motion computed, the bands' blocks and switches
                fr = self._ahead(n)
                i = n - self._block_start
                w, first = self._block_w
                y = self._coarse.at(n, fr.x[i], self._block_c[i], w[i], int(first[i]))
                # the next block's evaluation under way comes first: it cannot wait past its start
                # (after a switch or a block in this frame, only what its pacing cannot leave)
                staged = self._staged is not None and self._compute_ahead(n, t0, busy=self._computed + stream.heavy != heavy)
                # a command's rebuild, a slice a frame (a frame that did other heavy work skips it while it can)
                busy = self._coarse.work(n, busy=staged or self._computed + stream.heavy != heavy) or staged
                # then at most one optional piece of work, in a frame that did none: the bands' next
                # block's motion, the next block of frames, a plan a command may need
                if not busy and self._computed + stream.heavy == heavy:
                    busy = self._coarse.prefetch()
                if not busy and self._computed + stream.heavy == heavy and not commanded:
                    busy = self._compute_ahead(n, t0)
                if not busy and self._computed + stream.heavy == heavy and self._foresight:  # nothing else: a plan a command may need
                    self._foresee(n, t0)
            else:
                y = self._stream.next()
        else:
            fr, i = self._block_fr, n - self._block_start
            if fr is None or not 0 <= i < len(fr.x):  # (inline: this is all an unfiltered step does)
                fr = self._ahead(n)
                i = n - self._block_start
            elif self.lead_frames and not commanded:  # a quiet frame: the next block, in stages
                self._compute_ahead(n, time.perf_counter())
            y = fr.x[i]  # a row of a block never read again: the caller's
        self.time = n / self.rate
        self.frame = n + 1
        if n % FORGET_EVERY == FORGET_EVERY - 1:
            self._forget()
        return y  # float64[D] that nothing else holds: the caller may keep or change it

    def _forget(self) -> None:
        """Keep a long puppet session's command history bounded (every FORGET_EVERY frames): what
        no frame from now on reads, the filter's history included, goes."""
        keep = (self._bank.history / self._bank.rate if self._bank is not None else 0.0) + 1.0
        self.timeline.forget_before(self.time - keep)

    def catch_up(self, frame: int) -> None:
        """Reach `frame` as the next frame without the frames before it (a show's late joiner
        reaching the show's present, or a stall): the state `frame - self.frame` `step()`s
        reach, every later frame equal within rounding (tests/test_catch_up.py).

        Without a filter a frame is a function of its time alone: it jumps there. With one,
        what the frames before carry is the filter's: its look-ahead (the motion's past and
        the present state extrapolated, both functions of the timeline) and the blends that
        carry it from one prediction to the next after a change. So it starts the filter
        afresh at the last frame where no change is under way (`_quiet_frame`: at `frame`
        itself when the last change is `settle` s older) and steps only from there, without
        the plans foreseen for commands (none will come in the past). The cost is that of the
        last changes, not of the show's length."""
        q = self._quiet_frame(frame)
        if q > self.frame:
            self._start_at(q)
        self._foresight = False
        try:
            while self.frame < frame:
                self.step()
        finally:
            self._foresight = True

    def _entries(self, until: int) -> Generator[int, None, None]:
        """The frames before `until`, from the next, at which `step()` takes events into the
        filter's look-ahead (as it does: at the first frame after the pending event's time)."""
        t = self.timeline.first_event_from(self._cutoff(self._present))
        while t < until / self.rate and (e := max(self.frame, entry_frame(t, self.rate))) < until:
            yield e
            t = self.timeline.first_event_from(self._cutoff(e))

    def _settle(self) -> float:
        """Seconds from a change's entry until nothing the filter outputs or keeps depends on
        what it predicted before (its switch and blend), with a frame's margin."""
        if self._coarse is not None:
            return self._coarse.settle + 1.0 / self.rate
        return (self._stream.trace_frames() + 1) / self.rate

    def _quiet_frame(self, frame: int) -> int:
        """The latest frame q <= `frame` before which no change is under way: the last one
        (an event's entry, or whatever is under way now, begun by the next frame) entered
        `_settle()` s or more before q - 1, and the filter's past holds no frame that went
        without a late command. The next frame if there is none after it."""
        if frame <= self.frame:
            return self.frame
        if self._stream is None:
            return frame
        settle = math.ceil(self._settle() * self.rate)
        changes = [self.frame, *self._entries(frame)]
        q = frame
        for c in reversed(changes):  # q: `frame`, then the entries from the last one back
            if q - 1 - c >= settle:
                break
            q = c
        else:
            return self.frame
        if self._past_differs is not None and q - 1 - self._past_differs < settle + self._bank.lookahead:
            return self.frame  # started afresh, its past would be the timeline's, not the frames that went out
        return q

    def _start_at(self, q: int) -> None:
        """Make frame q the next one, the filter started afresh there (`_quiet_frame` found
        no change under way before it): what q steps would leave, within rounding."""
        skipped = self.frame
        present = self._present
        for e in self._entries(q):
            present = e
        self.frame, self.time = q, (q - 1) / self.rate
        self._present, self._pending = present, None
        self._cache = self._coarse_cache = None
        self._block_fr = self._next_block = self._staged = self._foreseen = None
        self._span = min(64, self.block)
        self._epoch += 1
        if self._coarse is not None:
            self._coarse.start_at(q)
        elif self._stream is not None:
            self._stream.start_at(q)
        if q // FORGET_EVERY > skipped // FORGET_EVERY:  # a step on the way would have forgotten the old history
            self._forget()

    def _enter(self, n: int, since: float | None = None) -> None:
        """Events have entered the look-ahead at frame n, the first at time `since` (default:
        the pending one): switch the filter to the present state."""
        if self._coarse is not None:
            self._coarse.invalidate(since=self._pending if since is None else since)
        else:
            self._stream.invalidate(n)
        self._present, self._pending, self._cache, self._coarse_cache = n, None, None, None
        self._foreseen = None
        self._epoch += 1

    def _ahead(self, n: int) -> Frames:
        """The block of frames computed ahead that holds frame n (the coarse path's with what
        its frames combine their bands with)."""
        fr = self._block_fr
        if fr is None or not (self._block_start <= n < self._block_start + len(fr.x)):
            staged = self._staged
            if staged is not None and staged[0] == n:  # computed ahead, in stages: what is left now
                self._next_block, self._staged = staged[1].result(), None
            nxt = self._next_block
            if nxt is not None and nxt[0] == n:  # computed ahead in a quiet frame
                self._block_start, fr, self._block_c, self._block_w = nxt
            else:
                self._block_start, fr, self._block_c, self._block_w = drain(self._block_staged(n))
            self._block_fr, self._next_block, self._staged = fr, None, None
        return fr

    def _block_staged(self, start: int) -> Generator[None, None, tuple]:
        """The block of frames from `start` (`_refill()` of them) with what its frames combine
        their bands with: (start, frames, coefficients, weights), in stages."""
        fr = yield from self.compute_staged(np.arange(start, start + self._refill(), dtype=np.float64) / self.rate)
        if self._coarse is None:
            return start, fr, None, None
        return start, fr, self._coarse.coeffs(fr.gains), self._coarse.weights(start, start + len(fr.x))

    def _compute_ahead(self, n: int, t0: float, busy: bool = False) -> bool:
        """In a quiet frame: the block after the current one, if it is due within 16 frames
        (so that its refill does not land in a frame that already has work: a rebuild's
        switch, a slice), in stages while this step is under STAGE_BUDGET of a frame
        (started at perf_counter `t0`).  The same frames a refill would compute; a
        command drops them.  `busy`: this frame did heavy work already — only the stages
        the frames left could not take at the same pace.  True: it did some, or is under
        way and skipped a busy frame."""
        fr = self._block_fr
        if fr is None or self._next_block is not None:
            return False
        start = self._block_start + len(fr.x)
        if self._staged is None:
            if start - n > 16:
                return False
            self._staged = (start, Staged(self._block_staged(start)))
        staged = self._staged[1]
        # paced to be done by its start (what is left then runs in that frame): the stages
        # left over the frames before it, the block taken to have as many as the recent ones
        # usually take (their median), or past that twice what it has had (a plan is being built)
        expect = max(self._usual_stages, 2 * staged.stages)
        left, frames = expect - staged.stages, max(1, start - n)
        pace = -(-left // frames)
        if busy and frames > 1 and -(-left // (frames - 1)) <= pace:
            return True
        if self._advance_within(staged, t0, at_least=pace):
            self._block_stages = self._block_stages[1:] + [staged.stages]
            self._usual_stages = sorted(self._block_stages)[len(self._block_stages) // 2]
            self._next_block, self._staged = staged.result(), None
        return True

    def _foresee(self, n: int, t0: float) -> None:
        """In a quiet frame: build the evaluation plan that a Select of a behaviour not
        selected now would need (its crossfade's), so that the step taking such a command
        in does not build it: a new plan is ~0.2-1.7 ms of that step.  Once per set of
        selected behaviours (a Look or a Drive leaves it as it is), one behaviour after the
        other, each in stages (`_foresee_staged`) while this step is under STAGE_BUDGET of
        a frame (started at perf_counter `t0`): at 1 kHz a stage or two a frame (a big plan
        built whole filled a frame), at 100 Hz a whole plan in one.  The plans after a
        crossfade settles come in later refills, as before.  No output changes."""
        if self._foreseen is None:  # after a command: the state it left
            t = n / self.rate
            state = self.timeline.state_at(t)
            base = state.act.target.tobytes()
            if len(self._foreseen_done) > 4096:
                self._foreseen_done.clear()
            todo = [b for b in range(self.plan.n_behaviours)
                    if state.act.target[b] <= 0.0 and (base, b) not in self._foreseen_done]
            self._foreseen = (state, base, todo, t, None)
            return
        state, base, todo, t, job = self._foreseen
        if job is None:
            if not todo:
                return
            b = todo.pop(0)
            self._foreseen_done.add((base, b))
            job = Staged(self._foresee_staged(state, t, b))
        self._foreseen = (state, base, todo, t, None if self._advance_within(job, t0) else job)

    def _foresee_staged(self, state, t: float, b: int) -> Generator[None, None, None]:
        """The plan a Select of behaviour `b` at time `t` would lead to, built if not cached:
        the hypothetical state, the plan's key, the plan, in stages."""
        try:
            events = self._resolve(C.Select(self.plan.behaviour_names[b]), t)
        except CommandError:  # not one a Select can name: nothing to foresee
            return
        yield
        hypo = state.copy()  # the state a Select of b would lead to
        for ev in events:
            hypo.apply(ev)
        yield
        key = yield from self.compositor.plan_key_staged(hypo, t + self.period, self.block, self.rate)
        if key is not None and not self.compositor.has_plan(key):
            yield
            yield from self.compositor.build_plan_staged(key)

    def _advance_within(self, staged: Staged, t0: float, at_least: int = 1) -> bool:
        """Advance `staged` `at_least` stages (one at least), then while the next stage (as
        long as the last, and at least STAGE_GUESS) still ends within STAGE_BUDGET of this
        frame (the step began at perf_counter `t0`). True when it is done."""
        budget = STAGE_BUDGET * self.period
        while True:
            s0 = time.perf_counter()
            if staged.advance():
                return True
            at_least -= 1
            now = time.perf_counter()
            if at_least <= 0 and now + max(now - s0, STAGE_GUESS) - t0 > budget:
                return False

    def command(self, cmd: C.Command) -> None:
        """Apply a live command: at the time of the last frame returned, or at high rates
        `lead_frames` frames later (its evaluation is spread over the frames before)."""
        if self.lead_frames and self.frame > 0:
            self.command_at(cmd, (self.frame - 1 + self.lead_frames) / self.rate)
        else:
            self.command_at(cmd, self.time)

    def command_at(self, cmd: C.Command, time: float) -> None:
        """Apply a command that takes effect at `time` (seconds on this runtime's clock,
        past or future): a lockstep show's commands carry the show time they act at.
        A time that is not a finite number is refused (CommandError): a show's log comes
        over the network."""
        if not math.isfinite(float(time)):
            raise CommandError(f"a command's time must be a finite number of seconds, not {time}")
        events = self._resolve(cmd, float(time))
        for listener in self.listeners:
            listener(events)
        first = seen_from(float(time), self.rate)
        if self._blocks_ahead and first > self.frame and self._block_fr is not None:
            self._command_ahead(events, first)
            return
        if self._coarse is not None:  # before the source changes; an event not yet entered enters too
            pending = self.timeline.first_event_from(self._cutoff(self._present)) if self._pending is None else self._pending
            self._coarse.invalidate(since=min(self.time, float(time), pending))
        elif self._stream is not None:
            self._stream.invalidate(self.frame)
            if first < self.frame - 1:  # frames computed went without it (a late one): the filter's past keeps them so
                self._past_differs = self.frame
        for ev in events:
            self.timeline.insert(ev)
        self._cache = self._coarse_cache = None
        self._block_fr = self._next_block = self._staged = self._foreseen = None
        self._present, self._pending = self.frame, None
        self._epoch += 1
        self._span = min(64, self.block)

    def _command_ahead(self, events: list[Event], first: int) -> None:
        """Events that no frame before `first` sees (a later frame than the next): frames
        computed ahead before it stay, the rest are computed again; the filter's
        look-ahead, which never reads a future event, takes them in when their time has
        come (as a scene's), so it changes nothing now."""
        for ev in events:
            self.timeline.insert(ev)
        fr = self._block_fr
        keep = first - self._block_start
        if keep <= 0:
            self._block_fr = None
        elif keep < len(fr.x):
            self._block_fr = Frames(fr.x[:keep], fr.activations[:keep], None if fr.gains is None else fr.gains[:keep])
            if self._block_w is not None:
                w, nodes = self._block_w
                self._block_c, self._block_w = self._block_c[:keep], (w[:keep], nodes[:keep])
        self._next_block = self._staged = self._foreseen = None
        self._pending = None  # it may come first
        self._commanded = True
        self._span = min(64, self.block)

    def prime(self) -> None:
        """Do now the work the next `step()` would do first: fill the filter's look-ahead
        (or the first block), or rebuild it after a command.  Call it before a motor
        process starts watching the frame timing; it changes no output."""
        if self._stream is not None:
            if self._pending is None:
                self._pending = self.timeline.first_event_from(self._cutoff(self._present))
            self._stream.prime()
        if self._blocks_ahead:
            self._ahead(self.frame)
            if self._staged is not None:  # the next block, under way in stages: all of it
                self._next_block, self._staged = self._staged[1].result(), None

    def _resolve(self, cmd: C.Command, t: float) -> list[Event]:
        plan = self.plan
        return E.events_of(plan, cmd, t, lambda table, name: _lookup(plan, table, name))

    # ------------------------------------------------------------ inspection
    def activations(self) -> np.ndarray:
        """Effective behaviour activations at the last frame returned."""
        t = np.array([self.time])
        return self.compositor.effective(self.timeline.state_at(self.time), t)[0]

    def drives(self) -> dict[str, float]:
        """Each drive's level at the last frame returned."""
        levels = self.timeline.state_at(self.time).drives(np.array([self.time]))[0]
        return dict(zip(self.plan.drive_names, levels.tolist()))

    def status(self) -> RuntimeStatus:
        """What the program is doing at the last frame returned: behaviours with their
        levels, inputs (gaze, drive), drives, the filter, counters (runtime/status.py)."""
        dyn = self.timeline.state_at(self.time)
        levels = self.compositor.effective(dyn, np.array([self.time]))[0]
        return snapshot(self.plan, dyn, self.time, self.frame, levels, self.compositor.nonfinite)

    def current_behaviours(self, threshold: float = 0.05) -> list[str]:
        act = self.activations()
        order = np.argsort(-act, kind="stable")
        return [self.plan.behaviour_names[b] for b in order if act[b] > threshold]

    @property
    def done(self) -> bool:
        """A scene has played out: its last event is past and everything has settled."""
        settle = float(np.max(np.concatenate([self.plan.behaviour_rise, self.plan.behaviour_fall, [0.0]])))
        return self.time >= self.scene_end + settle + 1.0

    # ------------------------------------------------------------ batch
    def render_frames(self, n: int, *, with_activations: bool = True, progress: Callable[[int, int], None] | None = None) -> Render:
        """Frames 0..n-1 in one go (equal to n calls of step(), within 1e-9)."""
        plan = self.plan
        x = np.empty((n, plan.n_dofs))
        act = np.empty((n, plan.n_behaviours)) if with_activations else None
        gains = np.empty((n, 8)) if self.filtering else None
        for start in range(0, n, CHUNK):
            stop = min(n, start + CHUNK)
            fr = self.compute(start, stop, out=x[start:stop])
            if act is not None:
                act[start:stop] = fr.activations
            if gains is not None:
                gains[start:stop] = fr.gains
            if progress is not None:
                progress(stop, n)
        self._cache = None
        if self._coarse is not None and n:
            self._filter_coarse(x, gains)
        elif self._bank is not None and n:
            self._filter_causal(x, gains)
        times = np.arange(n, dtype=np.float64) / self.rate
        events = [(e.time, E.label(plan, e)) for e in self.timeline.events if e.time < n / self.rate]
        return Render(times, x, act, list(plan.dof_names), list(plan.behaviour_names), events)

    def _filter_coarse(self, x: np.ndarray, gains: np.ndarray) -> None:
        """Coarse-grid bands in batch, by running the very stream step() runs: grid frames
        are pulled in order and each event entry switches it at the grid frame where
        step() would (the first one the frame before the entry did not pull)."""
        co, n = self._coarse, len(x)
        cols = np.flatnonzero(self.plan.dof_filtered.astype(bool))
        if not len(cols):
            return
        first: dict[int, float] = {}  # entry frame -> the earliest event entering there
        for e in self.timeline.events:
            f = entry_frame(e.time, self.rate)
            if 0 < f < n:
                first[f] = min(first.get(f, np.inf), e.time)
        switch = [(co.need(f - 1) + 1, f, first[f]) for f in sorted(first)]  # (grid frame, frame, time)
        none = np.zeros(0, dtype=np.intp)
        nodes: list[np.ndarray] = []  # grid frames base .. base + len - 1
        base, k = 0, 0
        for a in range(0, n, CHUNK):
            b = min(n, a + CHUNK)
            while base + len(nodes) <= co.need(b - 1):
                m = base + len(nodes)
                while k < len(switch) and switch[k][0] == m:
                    self._enter(switch[k][1], since=switch[k][2])
                    k += 1
                nodes.append(co.pull())
            lv = co.interpolate(np.stack(nodes)[:, :, cols], base, a, b)
            x[a:b, cols] = co.output(x[a:b][:, cols], gains[a:b], lv, passthrough=none)
            keep = max(0, math.floor(b * co.grid_rate / self.rate) - 1 - base)  # the next chunk starts there
            del nodes[:keep]
            base += keep

    def _filter_causal(self, x: np.ndarray, gains: np.ndarray) -> None:
        """Filter the filtered DOFs of x [n, D] (all events applied) in place, as step() would.

        Between two frames at which events enter, the look-ahead sees the actual motion up
        to the next entry and, past it, the state extrapolated from the segment's start;
        at each entry the output is carried from the old prediction to the new one by the
        stream's own inertialization (`switch_blends`)."""
        from .filterbank import gains_to_coeffs, switch_blends

        bank, n = self._bank, len(x)
        cols = np.flatnonzero(self.plan.dof_filtered.astype(bool))
        if not len(cols):
            return
        h = bank.lookahead
        entries = sorted({entry_frame(e.time, self.rate) for e in self.timeline.events} - {0})
        bounds = [0] + [f for f in entries if f < n] + [n]
        ext = np.empty((h + n + h + 1, len(cols)))  # frame r at row h + r; frames < 0 held at frame 0
        ext[:h] = x[0, cols]
        ext[h : h + n] = x[:, cols]
        length = self._stream.blend_time * self.rate
        none = np.zeros(0, dtype=np.intp)
        blends: tuple = (None, None)  # (level offset, output offset) of the last entry
        old = None  # the old prediction at the next entry: (emitted e-1, predicted e, levels at e-1, e)
        for i, (s, e) in enumerate(zip(bounds[:-1], bounds[1:])):
            lo = s - 1 if i else 0  # frame s - 1 gives the new prediction's step into s
            hi = e + 1 if e < n else e  # and frame e the old prediction at the next entry
            tail = self.compute(e, hi + h, before=self._cutoff(s))
            saved = ext[h + e : h + hi + h].copy()
            ext[h + e : h + hi + h] = tail.x[:, cols]  # the extrapolated future past the segment
            g = gains[lo:hi] if hi == e else np.concatenate([gains[lo:e], tail.gains[:1]])  # old gains at e

            def into(a: int, b: int, y: np.ndarray, lo: int = lo, s: int = s, e: int = e) -> None:
                a0, b0 = max(lo + a, s), min(lo + b, e)  # frames of this segment: its output
                if a0 < b0:
                    x[a0:b0, cols] = y[a0 - lo - a : b0 - lo - a]

            keep = tuple(r - lo for r in (s - 1, s, e - 1, e) if lo <= r < hi)
            kept = bank.combine_into(ext[lo : hi + 2 * h], g, hi - lo, into, keep)
            ext[h + e : h + hi + h] = saved
            end = min(e, s + int(np.ceil(length)) + 1)  # the offsets are 0 after the blend
            c = gains_to_coeffs(g[: max(end, s + 1) - lo])
            if i:
                (y_p, lv_p), (y_f, lv_f) = kept[s - 1 - lo], kept[s - lo]
                blends = switch_blends(s, old, (y_p, y_f, lv_p, lv_f), (c[0], c[1]), length, none)
            lb, ob = blends
            out = x[s:end, cols]
            if lb is not None:
                out += np.einsum("nk,nkd->nd", c[s - lo : end - lo], lb.offsets(s, end))
            if ob is not None:
                out += ob.offsets(s, end)
            x[s:end, cols] = out
            if e < n:
                def blended(r: int) -> tuple[np.ndarray, np.ndarray]:
                    y, lv = kept[r - lo]
                    if r < end:  # the final output, offsets included
                        return x[r, cols], lv + (lb.offsets(r, r + 1)[0] if lb is not None else 0.0)
                    return y, lv

                y_e, lv_e = kept[e - lo]
                ce = gains_to_coeffs(g[e - lo])
                if lb is not None and not lb.done(e):  # the old prediction at e, with its offsets
                    lo_off = lb.offsets(e, e + 1)[0]
                    y_e, lv_e = y_e + ce @ lo_off, lv_e + lo_off
                if ob is not None and not ob.done(e):
                    y_e = y_e + ob.offsets(e, e + 1)[0]
                y_p, lv_p = blended(e - 1)
                old = (x[e - 1, cols].copy(), y_e, lv_p, lv_e)

def render(
    plan: Plan,
    *,
    duration: float,
    rate: float,
    scene: str | None = None,
    behaviour: str | None = None,
    seed: int = 0,
    filter: str | None = None,
    tempo_warp: float = DEFAULT_TEMPO_WARP,
    with_activations: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> Render:
    """Render `duration` seconds at `rate` Hz: deterministic for (plan, scene, seed, rate, duration)."""
    rt = Runtime(plan, rate=rate, seed=seed, scene=scene, behaviour=behaviour, filter=filter, tempo_warp=tempo_warp)
    return rt.render_frames(frame_count(duration, rate), with_activations=with_activations, progress=progress)
