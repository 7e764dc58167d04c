"""The motor loop on a given frame grid (a show's frame instants): FixedRateClock.align
and MotorProcess(aligned=True), with tagged frames and the loop's send log.

No timing is asserted beyond what must hold on any machine: deadlines on the grid,
no frame interval shortened by more than the slew, a frame never sent before its
instant, and each tagged frame sent at its own instant rather than a later one."""
from __future__ import annotations

import time

import numpy as np
import pytest

from animotion.runtime.motor.clock import ALIGN_SLEW, FixedRateClock
from animotion.runtime.motor.process import FrameSlot, MotorProcess
from animotion.runtime.motor.rig import default_rig
from animotion.show.trace import read_sent

from emulators.plans import pet_plan

RATE = 200.0
P = 1.0 / RATE


def deadlines(c: FixedRateClock, n: int) -> np.ndarray:
    """[n, 2]: each wait's nominal time (k / rate) and the absolute deadline it was for."""
    out = []
    for _ in range(n):
        nominal = c.wait()
        out.append((nominal, c.t0 + nominal))
        assert time.monotonic() >= out[-1][1] - 1e-9  # never early
    return np.array(out)


def shifts(d: np.ndarray) -> np.ndarray:
    """How far each deadline moved from where the previous one's grid put it (an overrun
    on a loaded machine skips whole periods: those are taken out)."""
    steps = np.rint(np.diff(d[:, 0]) / P)
    return np.diff(d[:, 1]) - steps * P


def on_grid(d: np.ndarray, grid: float) -> np.ndarray:
    return np.abs((d - grid + P / 2) % P - P / 2)


@pytest.mark.parametrize("shift", [0.3 * ALIGN_SLEW, -0.3 * ALIGN_SLEW, 0.4, -0.4, 0.2, -0.2])
def test_align_puts_deadlines_on_the_grid_and_never_shortens_an_interval_beyond_the_slew(shift):
    c = FixedRateClock(RATE, clock=time.monotonic)
    c.start()
    before = deadlines(c, 5)
    grid = before[-1, 1] + 1000 * P + shift * P  # far away on the same grid, then shifted by `shift` periods
    c.align(grid)
    after = deadlines(c, 20)
    np.testing.assert_array_less(on_grid(after[:, 1], grid), 1e-9)
    moved = shifts(np.concatenate([before, after]))
    assert moved.min() >= -ALIGN_SLEW * P - 1e-9  # never shortened beyond the slew
    # a small move is taken at once; a large one delays the next deadline (less than a period)
    assert moved.max() < (P if abs(shift) > ALIGN_SLEW else ALIGN_SLEW * P) + 1e-9
    assert c.realigned == (1 if abs(shift) > ALIGN_SLEW else 0)


def test_align_follows_a_drifting_grid_in_small_steps():
    c = FixedRateClock(RATE, clock=time.monotonic)
    c.start()
    grid = c.t0 + 0.25 * P
    deadlines(c, 3)
    c.align(grid)
    deadlines(c, 2)
    for i in range(20):  # an estimate moving by 1 % of a period a frame
        grid += 0.01 * P
        c.align(grid)
        (d,) = deadlines(c, 1)
        assert on_grid(d[1:], grid)[0] < 1e-9
    assert c.realigned == 1  # only the first, large move


def test_the_slot_carries_its_frames_tag():
    slot = FrameSlot(2)
    slot.write(np.array([0.1, 0.2]), 17.0)
    seq, frame = slot.read(0.0)
    assert frame.tolist() == [0.1, 0.2] and slot.tag == 17.0
    slot.write(np.array([0.3, 0.4]))
    seq, frame = slot.read(seq)
    assert frame.tolist() == [0.3, 0.4] and np.isnan(slot.tag)  # untagged


def test_an_aligned_motor_process_sends_each_tagged_frame_at_its_instant(tmp_path):
    """The parent puts the loop on a grid and hands each frame over half a period before
    its instant (as a show robot does): the loop sends frame k at grid + k / rate, never before."""
    rate = 50.0
    period = 1 / rate
    plan = pet_plan()
    log = tmp_path / "sent.csv"
    rest = np.array([d.rest for d in default_rig(plan).dofs])
    with MotorProcess(default_rig(plan), rate, aligned=True, send_log=str(log)) as motor:
        grid = time.monotonic() + 0.2 + 0.37 * period  # any phase: not the loop's own
        motor.align(grid)
        for k in range(60):
            while (rem := grid + (k - 0.5) * period - time.monotonic()) > 0:
                time.sleep(rem)
            motor.send(rest, float(k))
    with pytest.raises(ValueError, match="aligned=True"):
        MotorProcess(default_rig(plan), rate).align(0.0)
    sent = read_sent(log)
    assert len(sent) > 40
    k = np.array(sorted(sent))
    t = np.array([sent[i] for i in k])
    phase = t - (grid + k * period)
    assert phase.min() >= 0  # never before its instant
    # at its own instant, not the next one (the loop wakes late on a loaded machine, rarely by half a period)
    assert np.median(phase) < period / 2, phase
    print(f"\naligned motor loop at {rate:g} Hz: send after the frame's instant p50 {np.median(phase) * 1e3:.3f} ms"
          f" p99 {np.percentile(phase, 99) * 1e3:.3f} ms")


def test_after_a_large_move_of_the_grid_frames_go_out_on_the_new_grid_from_on_grid_from(tmp_path):
    """A join moves the grid by much more than the loop follows at once: the loop keeps the deadline
    it already took (on the old grid) until it has written it. From `on_grid_from` on, every frame
    handed over goes out at the new grid's instants -- never at an old one, which comes earlier
    here (each move is later by 0.3-0.7 of a period) -- and that wait is at most a period."""
    rate = 50.0
    period = 1 / rate
    plan = pet_plan()
    log = tmp_path / "sent.csv"
    rest = np.array([d.rest for d in default_rig(plan).dofs])
    rng = np.random.default_rng(5)
    instants: dict[int, float] = {}
    waits = []
    with MotorProcess(default_rig(plan), rate, aligned=True, send_log=str(log)) as motor:
        grid = time.monotonic() + 0.1
        motor.align(grid)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:  # on that grid, the watchdog fed
            motor.send(rest)
            time.sleep(period / 4)
        for trial in range(10):
            time.sleep(float(rng.uniform(0, period)))  # any moment of the loop's period
            grid += float(rng.uniform(0.3, 0.7)) * period
            asked = time.monotonic()
            motor.align(grid)
            start = motor.on_grid_from(asked)
            waits.append(start - asked)
            k0 = int(np.ceil((asked - grid) / period)) + 1
            for k in range(k0, k0 + 6):
                handover = grid + (k - 0.75) * period
                while (rem := handover - time.monotonic()) > 0:
                    time.sleep(rem)
                if handover >= start:
                    instants[trial * 100 + k - k0] = grid + k * period
                    motor.send(rest, float(trial * 100 + k - k0))
    sent = read_sent(log)
    tags = sorted(set(sent) & set(instants))
    assert len(tags) > 40
    phase = np.array([sent[tag] - instants[tag] for tag in tags])
    assert phase.min() >= 0, phase  # none at an old grid's (earlier) instant
    assert np.median(phase) < period / 2, phase
    assert max(waits) <= period * 1.1 and min(waits) >= 0, waits
    # a loop that has not said where it is heading yet: a whole period, as before
    assert MotorProcess(default_rig(plan), rate, aligned=True).on_grid_from(10.0) == 10.0 + period
