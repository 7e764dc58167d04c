"""Time keeping: a fixed-rate loop on absolute deadlines, and the scheduling it runs under.

Deadline k is ``t0 + k * period``, computed from the start time, never from the
previous wake-up, so the loop cannot drift however late one frame is. A frame
that starts more than one period late is an overrun: the missed deadlines are
skipped (not run in a burst) and counted, and the frame index keeps counting
real time. Lateness (wake-up minus deadline) is kept for p50/p99/max.

Waiting is an absolute sleep (``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)``
on Linux: being preempted just before the call cannot stretch it) to `spin`
before the deadline, then a poll of the clock. The spin is short on purpose:
spinning a whole period burns a core, and under SCHED_FIFO runs into the
kernel's real-time throttling. How precisely the sleep wakes is the
scheduler's business: `use_realtime()` asks for SCHED_FIFO where permitted
and otherwise shrinks the timer slack, and says which it got.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..realtime import libc

# ---------------------------------------------------------------- scheduling

PR_SET_TIMERSLACK = 29  # <linux/prctl.h>
CLOCK_MONOTONIC = 1  # <linux/time.h>
TIMER_ABSTIME = 1
EINTR = 4
RT_PRIORITY = 20  # above every normal task, below the kernel's interrupt threads (50)


@dataclass(frozen=True)
class Scheduling:
    """What `use_realtime()` obtained for this process."""

    realtime: bool  # SCHED_FIFO granted
    priority: int  # its priority (0 when not real-time)
    timer_slack_ns: int | None  # the timer slack set (None: left as it was)
    note: str  # one line for the user: what was asked, what was granted, and how to get it

    def line(self) -> str:
        return self.note


def set_timer_slack(ns: int) -> bool:
    """prctl(PR_SET_TIMERSLACK): how late the kernel may fire this thread's timers
    to batch wake-ups (50 µs by default; a real-time thread has none)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        return libc().prctl(PR_SET_TIMERSLACK, int(ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def use_realtime(priority: int = RT_PRIORITY, slack_ns: int = 1000) -> Scheduling:
    """Ask for SCHED_FIFO at `priority` for the calling process; where that is not
    permitted, keep the normal policy with a `slack_ns` timer slack. Never raises."""
    slack = slack_ns if set_timer_slack(slack_ns) else None
    if not hasattr(os, "sched_setscheduler"):
        return Scheduling(False, 0, slack, f"motor loop: normal scheduling (no SCHED_FIFO on {sys.platform})")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as e:
        why = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        return Scheduling(False, 0, slack, (
            f"motor loop: normal scheduling, SCHED_FIFO refused ({why}); timing at 1 kHz may jitter by a "
            "millisecond under load. To allow it: run as a user with an `rtprio` limit "
            "(/etc/security/limits.conf, `ulimit -r`), or give python CAP_SYS_NICE"))
    return Scheduling(True, priority, slack, f"motor loop: SCHED_FIFO priority {priority}")


class _AbsoluteSleep:
    """Sleep until a CLOCK_MONOTONIC time, or None where that call is missing."""

    def __init__(self):
        import ctypes

        self._fn = libc().clock_nanosleep
        self._ts_type = type("timespec", (ctypes.Structure,), {"_fields_": [("s", ctypes.c_long), ("ns", ctypes.c_long)]})
        self._ts = self._ts_type()
        self._ref = ctypes.byref(self._ts)

    def __call__(self, until: float) -> None:
        s = int(until)
        self._ts.s, self._ts.ns = s, int((until - s) * 1e9)
        while self._fn(CLOCK_MONOTONIC, TIMER_ABSTIME, self._ref, None) == EINTR:
            pass  # a signal: Python runs its handler (Ctrl-C raises) at the next bytecode; then sleep on

    @classmethod
    def for_clock(cls, clock) -> "_AbsoluteSleep | None":
        """Only for a clock that reads CLOCK_MONOTONIC (perf_counter and monotonic on Linux)."""
        if not sys.platform.startswith("linux") or clock not in (time.perf_counter, time.monotonic):
            return None
        if "CLOCK_MONOTONIC)" not in time.get_clock_info(clock.__name__).implementation:
            return None
        try:
            return cls()
        except (OSError, AttributeError):
            return None


def percentiles(x: np.ndarray, qs: tuple[float, ...]) -> tuple[float, ...]:
    """``np.percentile(x, qs)`` (its linear method) of a finite 1-D `x`, value for value, without
    np.percentile's np.unique: that imports numpy.ma (12-30 ms of CPU), which a motor loop would do
    at its first statistics -- at real-time priority, while its show robot is still starting."""
    n = len(x)
    v = (n - 1) * (np.asarray(qs, dtype=np.float64) / 100)  # numpy's virtual indexes
    lo = np.clip(np.floor(v), 0, n - 1).astype(np.intp)
    hi = np.minimum(lo + 1, n - 1)
    part = np.partition(x, sorted({0, n - 1, *lo.tolist(), *hi.tolist()}))
    a, b = part[lo], part[hi]
    t = v - lo
    d = b - a
    return tuple(float(r) for r in np.where(t >= 0.5, b - d * (1 - t), a + d * t))  # numpy's _lerp


@dataclass(frozen=True)
class LoopStats:
    frames: int
    overruns: int
    skipped: int
    p50: float  # seconds
    p99: float
    max: float

    def line(self) -> str:
        return (f"late p50 {self.p50 * 1e3:.2f} ms p99 {self.p99 * 1e3:.2f} ms max {self.max * 1e3:.2f} ms"
                f"  overruns {self.overruns}")


class LatenessStats:
    """Lateness samples in a bounded ring (the last `keep` frames) plus an all-time max.

    `percentiles()` sorts up to `keep` samples (0.2-0.6 ms): the motor loop publishes its stats
    every frame, so they are recomputed only every `refresh` samples. That CPU is not free on a
    machine running many aligned motor loops — they all wake at the same instants (a show)."""

    def __init__(self, keep: int = 20000, refresh: int = 32):
        self.buf = np.zeros(keep, dtype=np.float64)
        self.n = 0
        self.max = 0.0
        self.refresh = refresh
        self._cached: tuple[int, tuple[float, float]] = (-refresh, (0.0, 0.0))  # (n when computed, value)

    def add(self, late: float) -> None:
        self.buf[self.n % len(self.buf)] = late
        self.n += 1
        if late > self.max:
            self.max = late

    def percentiles(self) -> tuple[float, float]:
        """(p50, p99) of the ring, at most `refresh` samples old."""
        at, value = self._cached
        if self.n - at < self.refresh:
            return value
        m = min(self.n, len(self.buf))
        if m == 0:
            return 0.0, 0.0
        p50, p99 = percentiles(self.buf[:m], (50, 99))
        self._cached = (self.n, (float(p50), float(p99)))
        return self._cached[1]


class WakeMargin:
    """How long before a deadline to stop sleeping: a little more than the sleep's
    recent p99 oversleep, between `floor` and `cap`.

    Under SCHED_FIFO a sleep wakes within ~10 µs, so the spin (and its CPU) can
    shrink to tens of µs; on a loaded machine with normal scheduling it stays
    at the cap. It starts at the cap, and is re-estimated every `window` sleeps."""

    def __init__(self, cap: float, floor: float = 20e-6, window: int = 512):
        self.cap = cap
        self.floor = min(floor, cap)
        self.value = cap
        self._errors = np.zeros(window)
        self._n = 0

    def observe(self, oversleep: float) -> None:
        self._errors[self._n] = oversleep
        self._n += 1
        if self._n == len(self._errors):
            self._n = 0
            self.value = float(np.clip(1.25 * percentiles(self._errors, (99,))[0], self.floor, self.cap))


ALIGN_SLEW = 0.05  # most of a period by which `align` may shorten one frame interval


class FixedRateClock:
    """``wait()`` returns at each deadline. Up to `spin` seconds before a deadline
    it stops sleeping and polls the clock (a sleep alone wakes tens of µs late, or
    more on a loaded machine without real-time scheduling); the window adapts
    to how late this machine's sleeps actually wake (`WakeMargin`).

    `align(instant)` puts the deadlines on the grid ``instant + n * period`` (a
    show's frame instants) from the next wait on. A small move (within
    `ALIGN_SLEW` of a period) is taken at once; a larger one only ever delays
    the next deadline, to the next grid instant: no frame interval is ever
    shorter than (1 - ALIGN_SLEW) periods, so nothing downstream moves faster."""

    def __init__(self, rate: float, *, spin: float = 0.0002, clock=time.perf_counter):
        if not rate > 0:
            raise ValueError("rate must be > 0")
        self.rate = float(rate)
        self.period = 1.0 / self.rate
        self.spin = min(spin, self.period / 2)  # never spin most of a period
        self.margin = WakeMargin(self.spin)
        self.clock = clock
        self._sleep_until = _AbsoluteSleep.for_clock(clock)
        self.t0 = None
        self.k = 0  # index of the next deadline
        self.frames = 0
        self.overruns = 0
        self.skipped = 0
        self.lateness = LatenessStats()
        self._grid: float | None = None  # an instant on the grid to align to (same clock)
        self.realigned = 0  # deadlines delayed to reach a new grid

    def align(self, instant: float | None) -> None:
        """Deadlines on ``instant + n * period`` from the next wait (None: keep the current ones)."""
        self._grid = None if instant is None else float(instant)

    def _realign(self) -> None:
        target = self.deadline()
        p = self.period
        err = (self._grid - target + p / 2) % p - p / 2  # nearest grid instant minus the deadline, in [-p/2, p/2)
        if err < -ALIGN_SLEW * p:
            err += p  # earlier by more than the slew: wait for the grid instant after
            self.realigned += 1
        elif err > ALIGN_SLEW * p:
            self.realigned += 1
        self.t0 += err

    def start(self, t0: float | None = None) -> float:
        self.t0 = self.clock() if t0 is None else t0
        self.k = 0
        return self.t0

    def deadline(self, k: int | None = None) -> float:
        return self.t0 + (self.k if k is None else k) * self.period

    def upcoming(self) -> float:
        """The next deadline (on this clock), on the grid `align` asked for."""
        if self.t0 is None:
            self.start()
        if self._grid is not None:
            self._realign()
        return self.deadline()

    def sleep_until(self, when: float) -> None:
        """Sleep (no spin, no statistics) until `when` on this clock: a point between deadlines."""
        if self._sleep_until is not None:
            if self.clock() < when:
                self._sleep_until(when)
        elif (remaining := when - self.clock()) > 0:
            time.sleep(remaining)

    def wait(self) -> float:
        """Sleep until the next deadline; returns its nominal time (seconds since start)."""
        if self.t0 is None:
            self.start()
        if self._grid is not None:
            self._realign()
        target = self.deadline()
        wake = target - self.margin.value
        if self.clock() < wake:
            if self._sleep_until is not None:
                self._sleep_until(wake)
            elif (remaining := wake - self.clock()) > 0:
                time.sleep(remaining)
            self.margin.observe(self.clock() - wake)
        while (now := self.clock()) < target:
            pass
        late = now - target
        self.lateness.add(late)
        k = self.k
        if late > self.period:
            self.overruns += 1
            missed = int(late // self.period)
            self.skipped += missed
            k += missed  # this frame stands for the latest deadline passed
        self.k = k + 1
        self.frames += 1
        return k * self.period

    def stats(self) -> LoopStats:
        p50, p99 = self.lateness.percentiles()
        return LoopStats(self.frames, self.overruns, self.skipped, p50, p99, self.lateness.max)
