"""Error correction: NaN guard, clamp to limits, slew (speed and acceleration) limits.

Runs on normalized frames straight from the filterbank, before calibration.
Its output is the only thing calibration ever sees, so these guarantees hold for
any upstream, however broken:

* no NaN or infinity: a non-finite target is replaced by that DOF's last good
  target (its rest value before any) and counted;
* every value lies in [lo, hi], the intersection of the program's and the rig's
  limits (so calibrated device values lie inside the rig's min..max);
* absolute DOFs (positions) move at most `max_speed` per second and change
  speed at most `max_accel` per second squared on every frame, the arrival
  frame included: measured from the output alone (step / dt, change of step /
  dt^2), exact up to the float rounding of a position (~1e-16); a held target
  is reached exactly, time-optimally in discrete time (see `braking_step`),
  without overshoot, and then held without chattering;
* relative DOFs (velocities) stay within +-`max_speed` and change at most
  `max_accel` per second -- a wheel never jumps from full speed to 0 or back.
"""
from __future__ import annotations

import numpy as np

from ..plan import RELATIVE
from .rig import Rig

BRAKE_PLAN = 1.0 - 1e-6  # share of max_accel braking is planned with (the rest: rounding slack)
MIN_STEP_CHANGE = 1e-200  # normalized units per frame: max_accel * dt^2 is never taken below this


class Limiter:
    def __init__(self, rig: Rig):
        self.n = len(rig.dofs)
        self.relative = np.array([d.kind == RELATIVE for d in rig.dofs], dtype=bool)
        vmax = np.array([d.max_speed for d in rig.dofs], dtype=np.float64)
        self.lo = np.array([d.lo for d in rig.dofs], dtype=np.float64)
        self.hi = np.array([d.hi for d in rig.dofs], dtype=np.float64)
        # a relative DOF's value is a velocity: max_speed bounds it directly
        # (clipping both ends keeps lo <= hi even for a rig whose limits exceed its top speed)
        self.lo = np.where(self.relative, np.clip(self.lo, -vmax, vmax), self.lo)
        self.hi = np.where(self.relative, np.clip(self.hi, -vmax, vmax), self.hi)
        self.vmax = vmax
        self.amax = np.array([d.max_accel for d in rig.dofs], dtype=np.float64)
        self.rest = np.clip(np.array([d.rest for d in rig.dofs], dtype=np.float64), self.lo, self.hi)
        self.last_good = self.rest.copy()
        self.pos = self.rest.copy()  # the output: positions (absolute) / velocities (relative)
        self.vel = np.zeros(self.n)  # absolute DOFs: d pos / dt of the output
        self._step = np.zeros(self.n)  # ... and the last step exactly as realized (vel * dt rounds)
        self._dt = 0.0
        self._per_frame_key: tuple[float, float] = (0.0, 0.0)
        self._per_frame_limits: tuple[np.ndarray, ...] = ()
        self.nan_count = 0
        self.nan_by_dof = np.zeros(self.n, dtype=np.int64)

    def reset_state(self, pos: np.ndarray | None = None) -> None:
        self.pos = self.rest.copy() if pos is None else np.clip(np.asarray(pos, dtype=np.float64), self.lo, self.hi)
        self.vel = np.zeros(self.n)
        self._step = np.zeros(self.n)

    def save(self) -> tuple:
        """The state `sanitize` and `step` change, for `restore` (a frame prepared, then withdrawn).
        Those reassign their arrays rather than write into them, so references suffice."""
        return self.pos, self.vel, self._step, self._dt, self.last_good, self.nan_count, self.nan_by_dof

    def restore(self, state: tuple) -> None:
        self.pos, self.vel, self._step, self._dt, self.last_good, self.nan_count, self.nan_by_dof = state

    def sanitize(self, frame: np.ndarray) -> np.ndarray:
        """NaN/inf -> last good value (counted); then clamp to [lo, hi]."""
        x = np.array(frame, dtype=np.float64, copy=True).reshape(-1)
        if x.shape[0] != self.n:
            raise ValueError(f"frame has {x.shape[0]} values, the rig has {self.n} DOFs")
        bad = ~np.isfinite(x)
        if bad.any():
            self.nan_count += int(bad.sum())
            self.nan_by_dof = self.nan_by_dof + bad  # a new array: save() holds the old one
            x[bad] = self.last_good[bad]
        x = np.clip(x, self.lo, self.hi)
        self.last_good = x
        return x

    def halt(self) -> None:
        """Stop at once (kill): wheels to 0, absolute DOFs where they are, no speed."""
        self.reset_state(np.where(self.relative, 0.0, self.pos))

    def pin(self, dof: int, at: float) -> None:
        """Put one DOF at `at` (clamped to its limits) with no speed, the others untouched
        (a fault holds a joint where its servo reports it: the next step starts from there)."""
        self.pos[dof] = min(max(float(at), self.lo[dof]), self.hi[dof])
        self.vel[dof] = 0.0
        self._step[dof] = 0.0

    def step(self, target: np.ndarray, dt: float, *, accel_scale: float = 1.0, instant_relative: bool = False) -> np.ndarray:
        """Advance the slew-limited output one frame of `dt` seconds toward a
        sanitized `target`. `instant_relative` (kill) sets wheel velocities at
        once, bypassing the acceleration limit. `accel_scale` (finite, > 0) scales max_accel."""
        if dt <= 0:
            return self.pos.copy()
        if (dt, accel_scale) != self._per_frame_key:
            self._per_frame(dt, accel_scale)
        big_a, big_s, plan_a, dv_max = self._per_frame_limits
        lo, hi, pos = self.lo, self.hi, self.pos
        target = np.minimum(np.maximum(target, lo), hi)
        err = target - pos
        # the last step as it was realized (a change of rate rescales it)
        prev = self._step if dt == self._dt else self.vel * dt
        # absolute: the largest step after which braking still stops within |err| (braking_step),
        # no faster than S, and within A of the last step
        s = np.minimum(braking_step(np.abs(err), plan_a), big_s)
        s = np.minimum(np.maximum(np.copysign(s, err), prev - big_a), prev + big_a)
        # arrival: a step that covers the error lands on the target itself (no float residue to chatter on)
        out = np.where(s == err, target, pos + s)
        # relative: the value is a velocity; it slews toward its target by at most a dt a frame
        rel = self.relative
        out[rel] = target[rel] if instant_relative else (pos + np.minimum(np.maximum(err, -dv_max), dv_max))[rel]
        out = np.minimum(np.maximum(out, lo), hi)  # a backstop: the braking plan keeps inside already
        step = out - pos
        step[rel] = 0.0
        self._step, self._dt = step, dt
        self.vel = step / dt
        self.pos = out
        return out.copy()

    def _per_frame(self, dt: float, accel_scale: float) -> None:
        """The limits in per-frame units: a step s (= v dt) changes by at most A = a dt^2 and never
        exceeds S = vmax dt. Braking is planned at BRAKE_PLAN of A: the slack absorbs the float
        rounding of each frame's position, which would otherwise drift the stopping point a few
        ulps past a target that sits on a limit."""
        a = self.amax * accel_scale
        # floored far below any real limit, so braking_step never divides by an underflowed 0 (a NaN)
        big_a = np.maximum(a * dt * dt, MIN_STEP_CHANGE)
        self._per_frame_limits = (big_a, self.vmax * dt, big_a * BRAKE_PLAN, a * dt)
        self._per_frame_key = (dt, accel_scale)


def braking_step(d: np.ndarray, big_a: np.ndarray) -> np.ndarray:
    """The largest step s >= 0 from which braking by `big_a` (finite, > 0) a frame covers at most `d` in all.

    Braking from s takes the steps s, s - A, s - 2A, ... (while positive), then 0, so with
    n = floor(s / A) it covers f(s) = (n + 1) s - A n (n + 1) / 2: continuous, increasing,
    piecewise linear, with f(n A) = A n (n + 1) / 2. Its inverse at d is this step. Taking it
    each frame is time-optimal, and it keeps every frame feasible: after the step s the
    rest is f(s) - s = f(s - A), which the next frame's step s - A covers -- down to a last
    step shorter than A, then 0. The discrete form of v^2 = 2 a d, exact per frame.
    """
    n = np.floor((np.sqrt(1.0 + 8.0 * d / big_a) - 1.0) * 0.5)
    return d / (n + 1.0) + big_a * n * 0.5  # n == 0: exactly d, the whole distance in one step
