"""What a process does before it steps frames in real time, or renders many of them."""
from __future__ import annotations

import gc
import os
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
