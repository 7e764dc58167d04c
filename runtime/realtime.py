"""What a process does before it steps frames in real time, or renders many of them."""
from __future__ import annotations

import gc
import os
import time
from functools import cache

# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
KEEP_MMAP_ABOVE = 32 << 20  # bytes: blocks this big still get their own mapping (glibc's own ceiling)
KEEP_TRIM_ABOVE = 512 << 20  # bytes: free memory at the heap's top beyond this goes back to the kernel


@cache
def libc():
    """This process's C library through ctypes, errno kept (the motor clock's sleeps and
    timer slack, the allocator's settings): one loader for every call into it."""
    import ctypes

    return ctypes.CDLL(None, use_errno=True)


def is_glibc() -> bool:
    """Whether this process runs on glibc (whose allocator `keep_heap` tunes)."""
    try:
        return bool(os.confstr("CS_GNU_LIBC_VERSION"))
    except (AttributeError, ValueError, OSError):  # not glibc, or no confstr (Windows)
        return False


def keep_heap() -> bool:
    """Keep freed memory in the process for the next allocation, rather than handing it back
    to the kernel and faulting it in again page by page.

    glibc maps each block over its threshold (128 KiB at start; it rises as they are freed)
    on its own and unmaps it when freed, and trims the heap's top when over 128 KiB is free.
    numpy's temporaries are such blocks: a render of 1 h at 1 kHz faulted in ~730 MB this way
    (187 k minor faults, ~0.5–0.9 s of system time in a 2 s process), and a live frame that
    allocates after one that freed pays the faults inside its budget.  This sets both
    thresholds high (the usual recipe for a real-time process); the peak memory is unchanged.
    Returns whether it applied (glibc only; elsewhere the allocator is left as it is)."""
    if not is_glibc():
        return False
    c = libc()
    return bool(c.mallopt(_M_MMAP_THRESHOLD, KEEP_MMAP_ABOVE)) and bool(c.mallopt(_M_TRIM_THRESHOLD, KEEP_TRIM_ABOVE))


def freeze_heap() -> None:
    """Collect now, then keep every object alive at this moment out of the cyclic garbage
    collector's reach (`gc.freeze`).  A live session holds its program, compiler and
    parser objects (~40 k for pet.act); a full collection walked them all, a 70 ms pause
    in one step — seventy frames at 1 kHz.  After this, collections walk only what the
    session makes.  Call it once, after `Runtime.prime()`, in a process that runs a live
    loop (not in a library or a test: frozen objects' cycles are never collected)."""
    gc.collect()
    gc.freeze()


class LiveHeap:
    """The cyclic garbage collector of a live loop: between frames, never inside one.

    `start()` collects, freezes what lives now (`freeze_heap`) and turns automatic
    collection off; the loop calls `idle(spent)` after each frame went out, with the
    seconds its step took. CPython collects whenever allocations outnumber frees by 700,
    wherever that happens: a puppeteer at 1 kHz had one young collection of 1.7-2.5 ms (the
    objects made since the freeze that still live: plans, states, blocks) inside a step
    every ~8 s, over the 1 ms frame budget. The runtime makes no cyclic garbage (none in
    60 s of that session; tests/test_realtime_schedule.py), so collecting later loses
    nothing; other parts of the process (a web server's threads, an exception's traceback)
    may, and their cycles are still collected: the young generations every `young_every`
    s, in the first frame after that whose step took under a quarter of a period (after a
    command's frames, which have work to do; at most `young_every` s more), everything
    every `full_every` s (the survivors since the freeze: ~2 ms at 1 kHz, so rare).
    `stop()` turns automatic collection back on if it was on."""

    QUIET = 0.25  # of a period: a step under this is a quiet frame, after which a collection fits

    def __init__(self, period: float, *, young_every: float = 1.0, full_every: float = 300.0, clock=time.monotonic) -> None:
        self.period, self.young_every, self.full_every, self.clock = float(period), young_every, full_every, clock
        self.collections = [0, 0]  # young, full: done by idle()
        self.longest = 0.0  # the longest of them, seconds
        self._was_enabled = self._started = False
        self._young = self._full = 0.0

    @property
    def started(self) -> bool:
        return self._started

    def start(self, collect: bool = True) -> "LiveHeap":
        """`collect=False`: freeze without collecting first (after `defer_collection`, a
        start-up's hundred thousand objects, most of them kept: a full collection is ~70 ms)."""
        self._was_enabled = gc.isenabled()
        if collect:
            freeze_heap()
        else:
            gc.freeze()
        gc.disable()
        self._young = self._full = self.clock()
        self._started = True
        return self

    def idle(self, spent: float = 0.0) -> bool:
        """After a frame went out (its step took `spent` s): collect if one is due. True: it did."""
        if not self._started:
            return False
        now = self.clock()
        due = now - self._young
        if due < self.young_every or (spent > self.QUIET * self.period and due < 2 * self.young_every):
            return False
        full = now - self._full >= self.full_every
        t0 = time.perf_counter()
        gc.collect(2 if full else 1)
        self.longest = max(self.longest, time.perf_counter() - t0)
        self.collections[1 if full else 0] += 1
        self._young = now
        if full:
            self._full = now
        return True

    def stop(self) -> None:
        if self._started and self._was_enabled:
            gc.enable()
        self._started = False

    def __enter__(self) -> "LiveHeap":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def defer_collection():
    """Keep the cyclic garbage collector from running for a while (a show robot's start-up, up to
    its first show frame: its imports alone make ~100 collections, ~5 % of their CPU, and a
    collection in the catch-up delays the join). Returns the undo (`resume_collection`); idempotent."""
    gc.disable()
    done = []

    def undo() -> None:
        if not done:
            done.append(True)
            resume_collection()

    return undo


def resume_collection() -> None:
    """After `defer_collection` (in its process, or in a process forked meanwhile, which inherits
    it): what exists now is frozen without a collection (gc.freeze: later collections walk only
    what is made from now on -- the frame loop's, the motor loop's -- not the imports' hundred
    thousand objects), and the collector runs again. Where it was not deferred, nothing."""
    if not gc.isenabled():
        gc.freeze()
        gc.enable()


def hurry(by: int = 5):
    """Run ahead of the machine's other normal-priority work for a while (a show robot restarting
    mid-show: its start-up is CPU-bound on cores the running robots keep busy): niceness lowered
    by `by` where permitted (CAP_SYS_NICE or an rlimit, as for the motor loop's SCHED_FIFO), else
    nothing. On Linux a niceness is a thread's own, inherited by the threads it starts (DDS's):
    the undo puts back every thread of this process still at the lowered niceness (always
    permitted), so nothing runs hurried after it; a process forked meanwhile is its own.
    Returns the undo; idempotent."""
    try:
        before = os.getpriority(os.PRIO_PROCESS, 0)
        os.setpriority(os.PRIO_PROCESS, 0, before - by)
    except (AttributeError, OSError):  # not permitted, or no such call (Windows)
        return lambda: None
    hurried = os.getpriority(os.PRIO_PROCESS, 0)  # clamped at -20
    done = []

    def undo() -> None:
        if done:
            return
        done.append(True)
        for tid in _threads():
            try:
                if os.getpriority(os.PRIO_PROCESS, tid) == hurried:
                    os.setpriority(os.PRIO_PROCESS, tid, before)
            except OSError:  # ended meanwhile
                pass

    return undo


def _threads() -> list[int]:
    """This process's thread ids for setpriority (Linux); elsewhere 0: the call's own process."""
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]
