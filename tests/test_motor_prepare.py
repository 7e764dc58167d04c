"""A frame prepared ahead of its instant (an aligned motor loop: limits, slew, calibration
done before the instant, only the write at it) sends exactly what an unprepared step would
have sent, and whatever arrives between the prepare and the instant -- a kill, a fault, a
newer frame, the parent going, the watchdog -- wins: the prepared frame is withdrawn and
prepared again from the state before it (MotorLayer.prepare/withdraw, process._Cycle)."""
from __future__ import annotations

import multiprocessing as mp
import os

import numpy as np
import pytest

from animotion.runtime.motor.drivers.sim import SimDriver
from animotion.runtime.motor.events import EventWriter
from animotion.runtime.motor.faults import Sample
from animotion.runtime.motor.health import HealthBoard
from animotion.runtime.motor.layer import MotorLayer
from animotion.runtime.motor.loop import Mode, MotorLoop
from animotion.runtime.motor.process import FrameSlot, _Cycle, prepare_ahead
from animotion.runtime.motor.rig import default_rig

from emulators.plans import pet_plan

RATE = 100.0
P = 1.0 / RATE
WD = 0.1


class Recording(SimDriver):
    """The sim driver, keeping every command it was given (what would go on the wire)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.writes: list[tuple[str, list, list]] = []

    def send(self, dev, rate=None, *, event="frame"):
        self.writes.append((event, np.asarray(dev).tolist(), None if rate is None else np.asarray(rate).tolist()))
        super().send(dev, rate, event=event)


class Rig:
    """A cycle on a real slot, command pipe and event pipe, driven by hand (no process, no clock)."""

    def __init__(self):
        rig = default_rig(pet_plan())
        self.rig = rig
        self.driver = Recording(rig, RATE)
        self.driver.open()
        self.layer = MotorLayer(rig, RATE, self.driver)
        self.slot = FrameSlot(len(rig.dofs))
        self.cmd_r, self.cmd_w = mp.Pipe(duplex=False)
        self.evt_r, evt_w = os.pipe()
        self.machine = MotorLoop(rig, WD, 0.0)
        self.cycle = _Cycle(self.layer, self.driver, self.slot, self.cmd_r, EventWriter(evt_w), self.machine,
                            HealthBoard(rig, None))
        self.gone = False
        self.modes: list[tuple[Mode, bool]] = []  # per period written: the layer's mode, and whether a fault holds a DOF

    def deliver(self, inputs) -> None:
        for kind, value in inputs:
            if kind == "frame":
                self.slot.write(np.asarray(value, dtype=np.float64), 0.0)
            elif kind == "cmd":
                self.cmd_w.send(value)
            elif kind == "sample":
                self.driver.samples.append(value)
            elif kind == "gone" and not self.gone:
                self.cmd_w.close()
                self.gone = True


def scenario(n: int = 60) -> list[tuple[list, list]]:
    """Per period: (inputs before the prepare point, inputs between it and the instant)."""
    rig = default_rig(pet_plan())
    rest = np.array([d.rest for d in rig.dofs])
    wheel = [i for i, d in enumerate(rig.dofs) if d.kind == 1][0]
    joint = [i for i, d in enumerate(rig.dofs) if d.kind != 1][0]
    out = []
    for k in range(n):
        f = rest + 0.4 * np.sin(0.2 * k + np.arange(len(rest)))
        f[wheel] = 0.8
        if k == 7:
            f[2] = np.nan  # sanitized to the last good value, counted once
        if k == 9:
            f[3] = 5.0  # clamped
        before, between = [("frame", f)], []
        if k in (12, 13):  # the frame loop late: the frame comes after the prepare point
            before, between = [], [("frame", f)]
        if k == 15:  # a newer frame replaces the prepared one
            between.append(("frame", f + 0.1))
        if k == 20:
            between.append(("cmd", "kill"))
        if k == 25:
            between.append(("cmd", "resume"))
        if k == 30:  # a hardware error on a joint: held where it is
            between.append(("sample", Sample(joint, 0.0, float("nan"), float("nan"), hw_error=4, hw_error_text="overload")))
        if k == 35:
            before.append(("cmd", "reset"))
        if k == 40:
            between.append(("cmd", "resume"))
        if k == 50:  # the synthesis process dies: wheels ramp to 0, then the loop ends
            between.append(("gone", None))
        out.append((before, between))
    return out


def run(sc, prepared: bool) -> Rig:
    r = Rig()
    for k, (before, between) in enumerate(sc):
        t, instant = k * P, 1.0 + k * P
        if prepared:
            r.deliver(before)
            p = r.cycle.prepare(instant - prepare_ahead(RATE), t)
            r.deliver(between)
            p = r.cycle.recheck(instant, t, p) if p is not None else None
        else:  # an unprepared loop: everything is read at the instant, stepped and sent
            r.deliver(before + between)
            p = r.cycle.prepare(instant, t)
        if p is None:
            break
        r.cycle.write(p)
        r.modes.append((r.layer.mode, bool(r.layer.held.any())))
        if r.machine.finished(instant, r.layer.wheels_stopped()):
            break
    return r


def test_prepared_frames_write_what_an_unprepared_loop_writes_whatever_comes_before_the_instant():
    sc = scenario()
    a, b = run(sc, prepared=True), run(sc, prepared=False)
    assert a.driver.writes == b.driver.writes
    events = [w[0] for w in a.driver.writes]
    assert "kill" in events and len(events) > 40
    assert a.layer.nan_count == b.layer.nan_count == 1
    assert a.layer.limiter.nan_by_dof.tolist() == b.layer.limiter.nan_by_dof.tolist()
    assert a.machine.mode == b.machine.mode == Mode.STOPPING
    np.testing.assert_array_equal(a.layer.limiter.pos, b.layer.limiter.pos)
    assert a.modes == b.modes
    # each thing that came between a prepare and its instant was taken in at that instant
    assert a.modes[20][0] == Mode.KILLED and a.modes[25][0] == Mode.RUN and a.modes[30] == (Mode.RUN, True)
    assert a.modes[35] == (Mode.RESET, False) and a.modes[-1][0] == Mode.STOPPING
    # nothing outside the rig's device range, no NaN, went out
    for _, dev, _ in a.driver.writes:
        assert np.all(np.isfinite(dev))
        assert np.all(np.asarray(dev) >= a.driver.dev_lo - 1e-9) and np.all(np.asarray(dev) <= a.driver.dev_hi + 1e-9)


def test_a_kill_between_prepare_and_instant_wins_nothing_prepared_goes_out():
    r = Rig()
    wheels = r.driver.relative
    f = np.array([d.rest for d in r.rig.dofs])
    f[wheels] = 0.9
    for k in range(10):
        r.deliver([("frame", f)])
        r.cycle.write(r.cycle.prepare(1.0 + k * P, k * P))
    moving = r.driver.writes[-1][1]
    assert np.any(np.asarray(moving)[wheels] != r.driver.neutral[wheels])
    n = len(r.driver.writes)
    r.deliver([("frame", f)])
    p = r.cycle.prepare(1.1 - prepare_ahead(RATE), 10 * P)
    assert p.dev is not None  # prepared, wheels still turning
    r.deliver([("cmd", "kill")])
    q = r.cycle.recheck(1.1, 10 * P, p)
    r.cycle.write(q)
    assert q is not p and q.dev is None
    assert [w[0] for w in r.driver.writes[n:]] == ["kill"]  # the kill's own stop, and nothing prepared after it
    assert np.array_equal(np.asarray(r.driver.writes[-1][1])[wheels], r.driver.neutral[wheels])


@pytest.mark.parametrize("what", ["fault", "watchdog", "frame", "gone"])
def test_what_arrives_before_the_instant_replaces_the_prepared_frame(what):
    r = Rig()
    f = np.array([d.rest for d in r.rig.dofs]) + 0.2
    f = np.clip(f, r.layer.limiter.lo, r.layer.limiter.hi)
    for k in range(5):
        r.deliver([("frame", f)])
        r.cycle.write(r.cycle.prepare(k * P, k * P))
    r.deliver([] if what == "watchdog" else [("frame", f)])
    at = 4 * P + WD - 0.001 if what == "watchdog" else 5 * P  # the watchdog's deadline passes between the two
    p = r.cycle.prepare(at - prepare_ahead(RATE), 5 * P)
    state = r.layer.limiter.save()
    joint = int(np.flatnonzero(~r.driver.relative)[0])
    if what == "fault":
        r.deliver([("sample", Sample(joint, 0.0, float("nan"), float("nan"), hw_error=1, hw_error_text="voltage"))])
    elif what == "frame":
        r.deliver([("frame", f - 0.3)])
    elif what == "gone":
        r.deliver([("gone", None)])
    q = r.cycle.recheck(at + 0.002, 5 * P, p)
    assert q is not p  # prepared again
    expected = {"fault": Mode.RUN, "watchdog": Mode.WATCHDOG, "frame": Mode.RUN, "gone": Mode.STOPPING}[what]
    assert r.machine.mode == expected and r.layer.mode == expected
    if what == "fault":
        assert r.layer.held[joint]
    # the layer was put back before it was prepared again: one slew step from the state before `p`
    assert r.layer.limiter.save()[0] is not state[0]
    r.cycle.write(q)
    assert r.driver.writes[-1][1] == q.dev.tolist()


def test_withdraw_restores_the_layer_exactly():
    rig = default_rig(pet_plan())
    layer = MotorLayer(rig, RATE, None)
    rest = np.array([d.rest for d in rig.dofs])
    for k in range(5):
        layer.step(k * P, rest + 0.1 * k)
    before = (layer.target.copy(), layer.out.copy(), layer.limiter.pos.copy(), layer.limiter.vel.copy(),
              layer.cache.values.copy(), layer.cache.times.copy(), layer.cache.count, layer.nan_count)
    bad = rest.copy()
    bad[0] = np.nan
    p = layer.prepare(5 * P, bad)
    assert layer.nan_count == 1
    layer.withdraw(p)
    after = (layer.target, layer.out, layer.limiter.pos, layer.limiter.vel, layer.cache.values, layer.cache.times,
             layer.cache.count, layer.nan_count)
    for x, y in zip(before, after):
        np.testing.assert_array_equal(x, y)
    # and the same frame prepared again gives what a plain step gives
    twin = MotorLayer(rig, RATE, None)
    for k in range(5):
        twin.step(k * P, rest + 0.1 * k)
    np.testing.assert_array_equal(layer.write(layer.prepare(5 * P, bad)), twin.step(5 * P, bad))
