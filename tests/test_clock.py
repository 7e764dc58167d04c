"""The motor loop's clock: absolute sleeps that never wake early, an adaptive spin
window, and real-time scheduling where permitted (a note where not).

No test asserts how precisely anything wakes (this machine is shared): only
what must hold on any machine — never before a deadline, no drift, overruns
skipped and counted, signals handled, the scheduling actually applied.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from animotion.runtime.motor import clock as clk
from animotion.runtime.motor.clock import FixedRateClock, WakeMargin, use_realtime
from animotion.runtime.motor.process import MotorProcess
from animotion.runtime.motor.rig import default_rig

from emulators.plans import pet_plan

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="clock_nanosleep and prctl are Linux's")


@linux
def test_absolute_sleep_is_used_only_for_a_monotonic_clock():
    assert clk._AbsoluteSleep.for_clock(time.perf_counter) is not None
    assert clk._AbsoluteSleep.for_clock(time.monotonic) is not None
    assert clk._AbsoluteSleep.for_clock(lambda: time.perf_counter()) is None  # unknown: relative time.sleep
    assert FixedRateClock(100, clock=lambda: time.perf_counter())._sleep_until is None


@linux
def test_absolute_sleep_never_wakes_early():
    sleep = clk._AbsoluteSleep.for_clock(time.perf_counter)
    for dt in (0.0, 0.0005, 0.003, 0.01):
        target = time.perf_counter() + dt
        sleep(target)
        assert time.perf_counter() >= target
    sleep(time.perf_counter() - 1.0)  # a time already past returns at once


@linux
def test_a_signal_during_the_sleep_runs_its_handler_and_the_sleep_resumes():
    sleep = clk._AbsoluteSleep.for_clock(time.perf_counter)
    fired = []
    old = signal.signal(signal.SIGALRM, lambda *a: fired.append(time.perf_counter()))
    try:
        target = time.perf_counter() + 0.08
        signal.setitimer(signal.ITIMER_REAL, 0.02)
        sleep(target)
        assert fired and fired[0] < target  # it came during the sleep
        assert time.perf_counter() >= target  # and did not cut the sleep short
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@linux
def test_an_exception_from_a_handler_ends_the_sleep_as_ctrl_c_must():
    sleep = clk._AbsoluteSleep.for_clock(time.perf_counter)

    class Stop(Exception):
        pass

    def handler(*a):
        raise Stop

    old = signal.signal(signal.SIGALRM, handler)
    try:
        target = time.perf_counter() + 5.0
        signal.setitimer(signal.ITIMER_REAL, 0.02)
        with pytest.raises(Stop):
            sleep(target)
        assert time.perf_counter() < target
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("make", [lambda r: FixedRateClock(r), lambda r: FixedRateClock(r, clock=lambda: time.perf_counter())],
                         ids=["absolute", "relative"])
def test_wait_returns_at_or_after_each_deadline_without_drift(make):
    c = make(500.0)
    t0 = c.start()
    got = []
    for _ in range(100):
        nominal = c.wait()
        assert time.perf_counter() >= t0 + nominal  # never early
        got.append(nominal)
    # nominal times are k / rate on the start's grid: a late frame never shifts later ones
    k = np.rint(np.array(got) * 500.0)
    np.testing.assert_allclose(np.array(got), k / 500.0, atol=1e-12)
    assert np.all(np.diff(k) >= 1)
    assert c.stats().frames == 100


def test_an_overrun_skips_the_missed_deadlines_and_counts_them():
    c = FixedRateClock(1000.0)
    c.start()
    first = c.wait()
    time.sleep(0.0045)  # a frame's work took 4.5 periods
    after = c.wait()
    st = c.stats()
    assert st.overruns >= 1 and st.skipped >= 3
    assert round((after - first) * 1000) == 1 + st.skipped  # the index kept counting real time


def test_the_spin_window_never_exceeds_half_a_period():
    assert FixedRateClock(4000.0, spin=0.001).spin == pytest.approx(0.000125)
    assert FixedRateClock(30.0).spin == 0.0002


def test_wake_margin_follows_the_observed_oversleep_between_floor_and_cap():
    m = WakeMargin(cap=200e-6, floor=20e-6, window=100)
    assert m.value == 200e-6  # starts cautious
    for _ in range(100):
        m.observe(60e-6)
    assert m.value == pytest.approx(75e-6)  # 1.25 x the p99
    for _ in range(100):
        m.observe(5e-6)
    assert m.value == 20e-6  # precise wake-ups: down to the floor, never below
    for i in range(100):
        m.observe(3e-3 if i % 10 == 0 else 5e-6)  # 10 % of sleeps badly late
    assert m.value == 200e-6  # never above the cap: the spin stays short


def test_a_refused_real_time_request_keeps_normal_scheduling_and_says_why():
    before = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else None
    sched = use_realtime(priority=10_000)  # no such priority: the kernel refuses
    assert not sched.realtime and sched.priority == 0
    assert "SCHED_FIFO refused" in sched.note and "rtprio" in sched.note
    if before is not None:
        assert os.sched_getscheduler(0) == before


CHILD = textwrap.dedent(
    """
    import ctypes, os
    from animotion.runtime.motor.clock import use_realtime
    s = use_realtime()
    libc = ctypes.CDLL(None)
    print(s.realtime, os.sched_getscheduler(0) == os.SCHED_FIFO, s.timer_slack_ns, libc.prctl(30, 0, 0, 0, 0))
    print(s.note)
    """
)


@linux
def test_real_time_where_permitted_applies_to_the_process():
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    granted, is_fifo, slack, read_back = out.stdout.splitlines()[0].split()
    assert granted == is_fifo  # what it reports is what the kernel applied
    assert slack == "1000"
    # PR_GET_TIMERSLACK reads it back; recent kernels report 0 for a real-time task, which has none
    assert int(read_back) in ((0, 1000) if is_fifo == "True" else (1000,))
    note = out.stdout.splitlines()[1]
    assert ("SCHED_FIFO priority 20" in note) if granted == "True" else ("SCHED_FIFO refused" in note)


@linux
def test_the_motor_process_runs_real_time_or_says_why_not():
    mp = MotorProcess(default_rig(pet_plan()), 100.0).start()
    try:
        deadline = time.monotonic() + 5.0
        events: list[str] = []
        fifo = False
        while time.monotonic() < deadline and not fifo and not events:
            fifo = os.sched_getscheduler(mp.proc.pid) == os.SCHED_FIFO
            events = [e for e in mp.events() if "scheduling" in e]
            time.sleep(0.05)
        assert fifo or any("SCHED_FIFO refused" in e for e in events)
    finally:
        mp.stop()


def test_percentiles_are_numpys_value_for_value_without_numpy_ma():
    # the motor loop's statistics (LatenessStats, WakeMargin) without np.percentile, whose np.unique
    # imports numpy.ma: the same doubles, for any length, ties and all
    import subprocess
    import sys

    from animotion.runtime.motor.clock import percentiles

    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 4, 7, 100, 513, 20000):
        for x in (rng.exponential(1e-4, n), np.round(rng.uniform(0, 1e-3, n), 5), np.zeros(n)):
            qs = (0, 1, 25, 50, 99, 99.9, 100)
            assert percentiles(x, qs) == tuple(float(v) for v in np.percentile(x, qs)), n
    probe = ("import sys, numpy as np; from animotion.runtime.motor.clock import LatenessStats; s = LatenessStats(refresh=1);"
             " [s.add(i * 1e-6) for i in range(50)]; s.percentiles(); print('numpy.ma' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.strip() == "False"


def test_hurry_lowers_the_niceness_where_permitted_and_its_undo_puts_it_back():
    # in a child: a failure must not leave the test process at another niceness
    import subprocess
    import sys

    probe = ("import os; from animotion.runtime.realtime import hurry; p = lambda: os.getpriority(os.PRIO_PROCESS, 0);"
             " a = p(); undo = hurry(3); b = p(); undo(); undo(); c = p(); print(a, b, c)")
    a, b, c = map(int, subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.split())
    assert c == a  # put back, once however often undone
    assert b in (a, a - 3)  # lowered by 3 where permitted, else left alone
    if b == a:
        pytest.skip("lowering the niceness is not permitted here (no CAP_SYS_NICE, RLIMIT_NICE)")


def test_hurrys_undo_puts_back_the_threads_started_meanwhile():
    # a niceness is a thread's own on Linux and a new thread inherits its creator's: DDS's threads,
    # started while a joining robot hurries, must not stay hurried after its first show frame
    if not sys.platform.startswith("linux"):
        pytest.skip("per-thread niceness is Linux's")
    probe = textwrap.dedent(
        """
        import os, threading
        from animotion.runtime.realtime import hurry
        nice = lambda tid: os.getpriority(os.PRIO_PROCESS, tid)
        base = nice(0)
        undo = hurry(4)
        tids, go = [], threading.Event()
        t = threading.Thread(target=lambda: (tids.append(threading.get_native_id()), go.wait(10)))
        t.start()
        while not tids:
            pass
        during = nice(tids[0])
        undo()
        print(base, during, nice(tids[0]), nice(0))
        go.set()
        t.join()
        """
    )
    base, during, after, main = map(int, subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                                                         check=True).stdout.split())
    if during == base:
        pytest.skip("lowering the niceness is not permitted here (no CAP_SYS_NICE, RLIMIT_NICE)")
    assert during == base - 4  # inherited
    assert after == base and main == base  # both put back
