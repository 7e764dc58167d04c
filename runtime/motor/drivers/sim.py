"""The simulated robot: what every command drives on a machine with no hardware.

Each DOF is a first-order servo (time constant `sim_tau`) that also respects the
rig's top speed, so what it shows is what real servos would roughly do. With a
`log` path every command is appended to a CSV file (``t,event,<dof>...``, device
units; `t` in seconds on the system's monotonic clock, so it lines up with other
processes' timestamps), flushed per line so another process can follow it.
"""
from __future__ import annotations

import math
import time

import numpy as np

from animotion.files import open_live

from .base import Driver


class SimDriver(Driver):
    name = "sim"
    needs_port = False
    integer_units = False

    def __init__(self, rig, rate, *, log: str | None = None, **kw):
        super().__init__(rig, rate, **kw)
        self.log_path = log if log is not None else rig.log
        self._log = None
        self.state = self.cal.to_device(np.array([d.rest for d in rig.dofs], dtype=np.float64))
        self.command = self.state.copy()
        self.vmax_dev = np.abs(self.cal.rate_to_device(np.array([d.max_speed for d in rig.dofs], dtype=np.float64)))
        self.t0 = time.monotonic()
        self._last = None
        self.torque = True

    def start_up(self) -> None:
        if self.log_path and self._log is None:
            self._log = open_live(self.log_path)
            self._log.write("t,event," + ",".join(self.rig.names) + "\n")

    def encode_frame(self, dev: np.ndarray, rate: np.ndarray) -> bytes:
        return b""  # nothing on a wire; send() integrates the physics

    def _record(self, event: str, dev: np.ndarray) -> None:
        if self._log is not None:
            self._log.write(f"{time.monotonic():.6f},{event}," + ",".join(f"{v:.6g}" for v in dev) + "\n")

    def send(self, dev: np.ndarray, rate: np.ndarray | None = None, *, event: str = "frame") -> None:
        dev = self.check(dev)
        now = time.monotonic()
        dt = self.period if self._last is None else max(0.0, now - self._last)
        self._last = now
        if self.torque:
            k = 1.0 - math.exp(-dt / self.rig.sim_tau)
            reach = self.vmax_dev * dt
            step = np.minimum(np.maximum((self.command - self.state) * k, -reach), reach)
            self.state = self.state + step
        self.command = dev.astype(np.float64)
        self.last_sent = dev.copy()
        self.frames_sent += 1
        self._record(event, dev)

    def kill(self) -> None:
        self.killed = True
        dev = self.last_sent.copy() if self.last_sent is not None else self.neutral.copy()
        dev[self.relative] = self.neutral[self.relative]
        self.send(dev, event="kill")
        self.torque = False

    def resume(self) -> None:
        self.killed = False
        self.torque = True
        self.start_up()

    def close(self, final=None) -> None:
        if final is not None:
            final = np.asarray(final, dtype=np.float64).copy()
            final[self.relative] = self.neutral[self.relative]
            self.send(final, event="final")
        if self._log is not None:
            self._log.close()
            self._log = None
