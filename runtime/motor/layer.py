"""The motor layer proper: one frame in, one safe device command out.

    frame (normalized, from the filterbank; may hold NaN, inf, nonsense)
      -> Limiter.sanitize   NaN/inf -> last good value (counted), clamp to limits
      -> mode               run | watchdog | reset | stopping | killed
      -> Limiter.step       slew: top speed and acceleration
      -> Calibration        normalized -> device units (rounded, clipped again)
      -> TargetCache        derivatives (device units/s) for drivers that use them
      -> Driver.send        bytes

`step` is `write(prepare(...))`. A show's motor loop prepares a frame ahead of
its instant and only writes at the instant; when anything arrives in between (a
command, a fault, a newer frame, the watchdog), `withdraw` puts the layer back
as it was before `prepare`, so the frame is prepared again from the same state
and what goes out is what an unprepared step would have sent.

Modes: `watchdog` (no fresh frame in time, or the synthesis process died) and
`stopping` (end of run) hold absolute DOFs at their last good target and ramp
relative DOFs to 0 within their acceleration limit; `reset` eases everything to
the rest pose; `killed` stops the wheels at once, releases torque where the
hardware can, and sends nothing more until `resume`.

A fault (faults.py: a joint that stopped following, a hardware error bit) holds
that DOF where the device says it is -- its goal and slew state pinned there --
whatever mode the layer is in, until the faults are cleared (`resume`, `reset`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .calibration import Calibration
from .derivatives import TargetCache
from .drivers.base import Driver
from .limits import Limiter
from .loop import Mode
from .rig import Rig

RUN, WATCHDOG, RESET, STOPPING, KILLED = Mode.RUN, Mode.WATCHDOG, Mode.RESET, Mode.STOPPING, Mode.KILLED


@dataclass(frozen=True)
class Prepared:
    """One frame's device command, computed and not yet sent (`MotorLayer.prepare`)."""

    t: float
    frame: np.ndarray | None  # the fresh frame it was prepared from (None: none came)
    dev: np.ndarray | None  # device values to send (None: killed, nothing goes out)
    rate: np.ndarray | None  # their derivative (device units/s)
    undo: tuple  # the layer's state before `prepare` (`withdraw` restores it)


class MotorLayer:
    def __init__(self, rig: Rig, rate: float, driver: Driver | None = None):
        self.rig = rig
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.limiter = Limiter(rig)
        self.cal = Calibration(rig)
        self.cache = TargetCache(len(rig.dofs))
        self.driver = driver
        self.relative = self.limiter.relative
        self.mode = RUN
        self.target = self.limiter.rest.copy()  # last good (sanitized) frame
        self.out = self.limiter.pos.copy()  # last normalized command
        self.hold = self.target.copy()  # absolute goal while the watchdog holds
        self.dev: np.ndarray | None = None
        self.frames = 0
        self.held = np.zeros(len(rig.dofs), dtype=bool)  # DOFs a fault pins where they are
        self.held_at = self.target.copy()

    @property
    def nan_count(self) -> int:
        return self.limiter.nan_count

    def start_from(self, normalized: np.ndarray, *, wheels: bool = False) -> None:
        """Seed the slew state with where the device really is (where it told us);
        NaN: unknown, keep the current state. Wheels are seeded only with `wheels`
        (a velocity we commanded ourselves; a read-back pulse says nothing of it)."""
        x = np.asarray(normalized, dtype=np.float64)
        use = np.isfinite(x) & (wheels | ~self.relative)
        self.limiter.reset_state(np.where(use, x, self.limiter.pos))
        self.out = self.limiter.pos.copy()
        self.cache = TargetCache(len(self.rig.dofs))  # no derivative across the re-seed

    def reconnected(self) -> None:
        """The port came back: go on from where the device was left (its read-back
        positions, else the last frame that got out), within the slew limits -- not
        from where the frames went on to while it was gone."""
        if self.driver is not None:
            self.start_from(self.cal.to_normalized(self.driver.last_known()), wheels=True)

    def hold_fault(self, dof: int, present: float) -> None:
        """A fault: pin `dof` at `present` (normalized; NaN: where the output is now),
        with no velocity, so the next frame neither fights nor jumps."""
        lo, hi = self.limiter.lo[dof], self.limiter.hi[dof]
        # a reading outside the DOF's limits is not a place to hold it (a bad reply would jump it there)
        at = present if np.isfinite(present) and lo <= present <= hi else self.limiter.pos[dof]
        if self.relative[dof]:
            at = 0.0  # a faulted wheel stops (within its acceleration limit)
        self.held[dof] = True
        self.held_at[dof] = at
        if not self.relative[dof]:
            self.limiter.pin(dof, at)
            self.out = self.limiter.pos.copy()

    def clear_faults(self) -> None:
        self.held[:] = False

    def _goal(self) -> np.ndarray:
        if self.mode == RUN:
            goal = self.target
        elif self.mode == RESET:
            goal = self.limiter.rest
        else:
            goal = np.where(self.relative, 0.0, self.hold)  # WATCHDOG, STOPPING: hold pose, wheels to 0
        return np.where(self.held, self.held_at, goal) if self.held.any() else goal

    def set_mode(self, mode: Mode) -> None:
        if mode == self.mode:
            return
        if mode in (WATCHDOG, STOPPING):
            # absolute DOFs hold what they were heading for (a reset keeps easing to rest)
            self.hold = self.limiter.pos.copy() if self.mode == KILLED else self._goal().copy()
        if mode == KILLED:
            self.limiter.halt()
            self.out = self.limiter.pos.copy()
            if self.driver is not None:
                self.driver.kill()
        elif self.mode == KILLED and self.driver is not None:
            self.driver.resume()  # torque back on
        self.mode = mode

    def wheels_stopped(self) -> bool:
        return bool(np.all(self.out[self.relative] == 0.0))

    def step(self, t: float, frame: np.ndarray | None) -> np.ndarray | None:
        """One frame at time `t`. `frame` None means no fresh frame arrived."""
        return self.write(self.prepare(t, frame))

    def prepare(self, t: float, frame: np.ndarray | None) -> Prepared:
        """Everything of a step but the driver's send: limits, slew, calibration, derivative."""
        undo = (self.target, self.out, self.dev, self.limiter.save(), self.cache.mark())
        if frame is not None:
            self.target = self.limiter.sanitize(frame)  # always sanitize: NaN counts stay honest
        if self.mode == KILLED:
            return Prepared(t, frame, None, None, undo)
        self.out = self.limiter.step(self._goal(), self.dt)
        dev_f = self.cal.to_device(self.out)
        self.dev = self.driver.quantize_device(dev_f) if self.driver is not None else self.cal.round_device(dev_f)
        self.cache.push(t, dev_f)
        return Prepared(t, frame, self.dev, self.cache.velocity(), undo)

    def write(self, p: Prepared) -> np.ndarray | None:
        """Send a prepared frame (the last one prepared, not withdrawn)."""
        if p.dev is None:
            return None
        if self.driver is not None:
            self.driver.send(p.dev, p.rate)
        self.frames += 1
        return p.dev

    def withdraw(self, p: Prepared) -> None:
        """Undo `prepare` (the last one, unsent): the layer is as it was before it."""
        self.target, self.out, self.dev, lim, mark = p.undo
        self.limiter.restore(lim)
        self.cache.rewind(mark)
