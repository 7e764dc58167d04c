"""The one small interface every motor driver implements.

A driver receives device-unit integers that the motor layer has already
limited and calibrated; it encodes them into its protocol's bytes and writes
them through a `Port`. Encoding is a pure function (``encode_frame``) so the
bytes can be checked against the vendors' published examples and timed.

Lifecycle, all called from the motor loop::

    open()            open the port (a missing port raises DriverCommunicationError)
                      and run start_up() (torque, modes, first commands)
    send(dev, rate)   one frame: dev[d] device units, rate[d] device units/s
    poll()            read whatever replies have arrived -- never waits
    tick()            reopen a lost port when its backoff is due (then start_up());
                      True when it just came back
    kill()            stop at once: wheels to neutral, torque off where possible
    resume()          after a kill: torque back on (start_up() again)
    torque_off(dofs)  a fault: release these DOFs' torque where the hardware can (False: it cannot)
    torque_on(dofs)   the fault is cleared: give it back
    readback()        the Samples (faults.Sample) that replies brought since the last call
    health()          counters of read-backs asked, answered and missed
    close(final)      send the final frame (wheels at neutral), release the port
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from animotion.diagnostics import DriverError

from ...plan import RELATIVE
from ..calibration import Calibration
from ..faults import Sample
from ..reconnect import Port
from ..rig import Rig

# What the last command that got out to the wheels was (MotorStats.wheels); index 0 is
# the zero the shared stats start with.
WHEELS_UNSENT, WHEELS_NONE, WHEELS_STOPPED, WHEELS_MOVING = "unsent", "none", "stopped", "moving"
WHEEL_STATES = (WHEELS_UNSENT, WHEELS_NONE, WHEELS_STOPPED, WHEELS_MOVING)


@dataclass(frozen=True)
class ReadbackCounts:
    asked: int  # replies requested from the device
    answered: int
    missed: int  # overdue (never waited for)


class Driver:
    name = "base"
    needs_port = True
    integer_units = True  # protocols carry integers; the simulator takes floats

    def __init__(self, rig: Rig, rate: float, *, port: Port | None = None,
                 on_event: Callable[[str], None] | None = None):
        self.rig = rig
        self.rate = float(rate)
        self.period = 1.0 / self.rate
        self.cal = Calibration(rig)
        self.channels = np.array([d.channel for d in rig.dofs], dtype=np.int64)
        self.relative = np.array([d.kind == RELATIVE for d in rig.dofs], dtype=bool)
        self.absolute = ~self.relative
        self.neutral = self.quantize(np.zeros(len(rig.dofs)))  # relative DOFs standing still
        if self.integer_units:
            self.dev_lo, self.dev_hi = np.ceil(self.cal.dev_lo).astype(np.int64), np.floor(self.cal.dev_hi).astype(np.int64)
        else:
            self.dev_lo, self.dev_hi = self.cal.dev_lo.copy(), self.cal.dev_hi.copy()
        self.on_event = on_event or (lambda msg: None)
        self.port = port
        self.frames_sent = 0
        self.last_sent: np.ndarray | None = None  # the last frame the port took (a dropped one is not "sent")
        self.silent = False  # a reply the device owes us is overdue
        self.device_errors = 0
        self.killed = False
        self.samples: list[Sample] = []  # read-backs not yet taken by readback()
        self.reads_asked = self.reads_answered = self.reads_missed = 0

    def quantize(self, normalized: np.ndarray) -> np.ndarray:
        """Normalized -> the device values this driver sends (clipped to the rig's range)."""
        return self.quantize_device(self.cal.to_device(normalized))

    def quantize_device(self, dev: np.ndarray) -> np.ndarray:
        """`quantize` of values already in device units (`Calibration.to_device`): the layer has them."""
        return self.cal.round_device(dev) if self.integer_units else self.cal.clip_device(dev)

    # ------------------------------------------------------------ plumbing
    def open(self) -> None:
        if self.needs_port:
            if self.port is None:
                if not self.rig.port:
                    raise DriverError(f"the {self.name} driver needs a port: give --port or set `port` in the rig")
                self.port = Port(self.rig.port, self.rig.baud, on_event=self.on_event)
            self.port.open()
        self.start_up()

    def write(self, data: bytes) -> bool:
        if not data:
            return True
        return self.port.write(data) if self.port is not None else True

    def check(self, dev: np.ndarray) -> np.ndarray:
        """Last line of defence: integers inside the rig's device range, or a bug."""
        dev = np.asarray(dev)
        if self.integer_units and dev.dtype.kind not in "iu":
            raise DriverError(f"{self.name}: device values must be integers, got {dev.dtype}")
        # one comparison each way per frame (NaN fails both); which rule broke is worked out only then
        if dev.shape != self.channels.shape or not ((dev >= self.dev_lo) & (dev <= self.dev_hi)).all():
            if not np.all(np.isfinite(dev)):
                raise DriverError(f"{self.name}: refusing non-finite device values {dev.tolist()}")
            raise DriverError(f"{self.name}: refusing out-of-range device values {dev.tolist()}")
        return dev

    def send(self, dev: np.ndarray, rate: np.ndarray | None = None) -> None:
        dev = self.check(dev)
        if rate is None:
            rate = np.zeros(len(dev))
        if self.write(self.encode_frame(dev, np.nan_to_num(np.asarray(rate, dtype=np.float64)))):
            self.last_sent = dev.copy()
            self.frames_sent += 1
        else:
            self.frame_dropped()

    def frame_dropped(self) -> None:
        """The port did not take the last encoded frame: forget what encoding it assumed went out."""

    def tick(self) -> bool:
        """Reopen a lost port when due; True when it came back (the caller then ramps
        from `last_known()`, so the first frame after a reconnect is no jump)."""
        if self.port is not None and not self.port.up and self.port.maybe_reopen():
            try:
                self.start_up()
            except DriverError as e:
                self.on_event(f"{self.name}: start-up after reconnect failed: {e}")
            return True
        return False

    def last_known(self) -> np.ndarray:
        """Where the device was left, in device units (NaN: unknown): what it told us at
        start-up where it can (`positions`), else the last frame that got out."""
        known = np.full(len(self.channels), np.nan)
        if self.last_sent is not None:
            known[:] = self.last_sent
        positions = getattr(self, "positions", None)
        if positions is not None:
            fresh = np.isfinite(positions) & self.absolute  # a wheel's pulse says nothing about its speed
            known[fresh] = positions[fresh]
        return known

    def wheel_state(self) -> str:
        """What the last command that got out to the wheels was (one of WHEEL_STATES).
        None of the protocols acknowledges a frame, so "got out" means the port took it
        whole; bytes still waiting in our own buffer do not count."""
        if not self.relative.any():
            return WHEELS_NONE
        if self.last_sent is None:
            return WHEELS_UNSENT
        at0 = bool(np.all(self.last_sent[self.relative] == self.neutral[self.relative]))
        delivered = self.port is None or not (self.port.pending or self.port.discarded)
        return WHEELS_STOPPED if at0 and delivered else WHEELS_MOVING

    @property
    def port_up(self) -> bool:
        return self.port is None or self.port.up

    # ------------------------------------------------------------ protocol
    def start_up(self) -> None:
        """Run after every (re)open: bring the device to a known state."""

    def encode_frame(self, dev: np.ndarray, rate: np.ndarray) -> bytes:
        raise NotImplementedError

    def poll(self) -> None:
        """Consume replies that have arrived; never block."""
        if self.port is not None:
            self.port.read_available()

    def kill(self) -> None:
        """Stop at once: wheels to neutral; subclasses also release torque."""
        self.killed = True
        dev = self.last_sent.copy() if self.last_sent is not None else self.neutral.copy()
        dev[self.relative] = self.neutral[self.relative]
        self.send(dev)

    def resume(self) -> None:
        """After a kill: the device may be driven again (torque back on)."""
        self.killed = False
        self.start_up()

    def torque_off(self, dofs: list[int]) -> bool:
        """Release these DOFs' torque; False where the protocol cannot (the layer holds them instead)."""
        return False

    def torque_on(self, dofs: list[int]) -> None:
        """Undo torque_off (a fault was cleared)."""

    def readback(self) -> list[Sample]:
        """Samples that arrived since the last call (drivers that read their servos back)."""
        out, self.samples = self.samples, []
        return out

    def health(self) -> ReadbackCounts:
        return ReadbackCounts(self.reads_asked, self.reads_answered, self.reads_missed)

    def close(self, final: np.ndarray | None = None) -> None:
        """Send the final frame (wheels at neutral), then release the port."""
        if final is not None and self.port_up:
            final = np.asarray(final).copy()
            final[self.relative] = self.neutral[self.relative]
            try:
                self.send(final.astype(np.int64) if self.integer_units else final.astype(np.float64))
            except DriverError:
                pass
        self.shut_down()
        if self.port is not None:
            self.port.close()

    def shut_down(self) -> None:
        """Protocol goodbye before the port closes."""


class StatusQuery:
    """A status query that rides along with every `every`-th frame while none is owed
    (Maestro Get Errors, SSC-32 Q): asked in encode_frame, withdrawn when its frame never
    got out, answered or found overdue in poll. It keeps the driver's read-back counters
    and its `silent` flag, and says when a device stops or starts answering (MissCounter)."""

    def __init__(self, driver: "Driver", what: str, every: int, label: str):
        self.driver, self.what, self.every, self.label = driver, what, every, label
        self.frame = 0
        self.asked_now = False

    def due(self) -> bool:
        """This frame carries the query (the caller appends its bytes)."""
        d = self.driver
        self.frame += 1
        self.asked_now = bool(self.every and self.frame % self.every == 0 and not d.replies.pending)
        if self.asked_now:
            d.replies.expect(self.what)
            d.reads_asked += 1
        return self.asked_now

    def withdraw(self) -> None:
        """The frame that carried it never got out: nothing is owed."""
        if self.asked_now:
            self.asked_now = False
            self.driver.replies.pending.pop()
            self.driver.reads_asked -= 1

    def answered(self) -> None:
        d = self.driver
        d.replies.answered()
        d.reads_answered += 1
        d.misses.answered(d.name, self.label)
        d.silent = False

    def overdue(self) -> bool:
        """Drop what is overdue (counted, and reported after MissCounter's threshold)."""
        d = self.driver
        n = len(d.replies.pending)
        if not d.replies.overdue():
            return False
        d.reads_missed += n - len(d.replies.pending)
        if d.misses.missed(d.name, self.label):
            d.silent = True
        return True


class MissCounter:
    """Replies missed in a row, per device (or servo): every miss is counted; the
    `threshold`-th in a row is reported once, and so is the first answer after it."""

    def __init__(self, threshold: int, on_event: Callable[[str], None]):
        self.threshold = max(1, int(threshold))
        self.on_event = on_event
        self.row: dict[object, int] = {}

    def missed(self, key: object, what: str) -> bool:
        """Count one miss; True when this one reached the threshold (and was reported)."""
        self.row[key] = n = self.row.get(key, 0) + 1
        if n == self.threshold:
            self.on_event(f"{what} missed {n} replies in a row")
            return True
        return False

    def answered(self, key: object, what: str) -> None:
        if self.row.get(key, 0) >= self.threshold:
            self.on_event(f"{what} answering again")
        self.row[key] = 0

    def silent(self, key: object) -> bool:
        return self.row.get(key, 0) >= self.threshold


class ReplyWait:
    """Book-keeping for replies a device owes us, so silence is noticed without waiting."""

    def __init__(self, timeout: float, clock=time.monotonic):
        self.timeout = timeout
        self.clock = clock
        self.pending: list[tuple[float, object]] = []  # (deadline, what)
        self.missed = 0

    def expect(self, what: object) -> None:
        self.pending.append((self.clock() + self.timeout, what))

    def answered(self) -> object | None:
        return self.pending.pop(0)[1] if self.pending else None

    def overdue(self) -> bool:
        """Drop overdue expectations; True if any were."""
        now = self.clock()
        late = [p for p in self.pending if p[0] < now]
        if late:
            self.missed += len(late)
            self.pending = [p for p in self.pending if p[0] >= now]
            return True
        return False
