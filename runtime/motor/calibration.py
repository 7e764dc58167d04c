"""Calibration: normalized units <-> device units, per DOF, vectorized.

Absolute DOFs: 0 -> `min`, 1 -> `max`. Relative DOFs: -1 -> `min`, 1 -> `max`
(0, standing still, is their midpoint). `invert` swaps `min` and `max`.
Device values are rounded to integers and clipped to [min, max] once more, so
a rounding step can never leave the calibrated range.
"""
from __future__ import annotations

import numpy as np

from ..plan import RELATIVE
from .rig import Rig


class Calibration:
    def __init__(self, rig: Rig):
        lo = np.array([d.max if d.invert else d.min for d in rig.dofs], dtype=np.float64)
        hi = np.array([d.min if d.invert else d.max for d in rig.dofs], dtype=np.float64)
        self.relative = np.array([d.kind == RELATIVE for d in rig.dofs], dtype=bool)
        self.at0 = lo  # device value at normalized 0 (relative: at -1)
        self.span = hi - lo
        self.dev_lo = np.minimum(lo, hi)
        self.dev_hi = np.maximum(lo, hi)
        self._int_lo, self._int_hi = np.ceil(self.dev_lo), np.floor(self.dev_hi)

    def to_device(self, x: np.ndarray) -> np.ndarray:
        """Normalized -> device units (float, unrounded)."""
        u = np.where(self.relative, (x + 1.0) * 0.5, x)
        return self.at0 + u * self.span

    def to_device_int(self, x: np.ndarray) -> np.ndarray:
        """Normalized -> device units, rounded and clipped to the rig's range (int64)."""
        return self.round_device(self.to_device(x))

    def round_device(self, dev: np.ndarray) -> np.ndarray:
        """Device units (float, from `to_device`) rounded and clipped to the rig's range (int64)."""
        return np.minimum(np.maximum(np.rint(dev), self._int_lo), self._int_hi).astype(np.int64)

    def clip_device(self, dev: np.ndarray) -> np.ndarray:
        """Device units (float, from `to_device`) clipped to the rig's range, unrounded."""
        return np.minimum(np.maximum(dev, self.dev_lo), self.dev_hi)

    def rate_to_device(self, v: np.ndarray) -> np.ndarray:
        """A rate in normalized units/s -> device units/s (magnitude preserved, sign per `invert`)."""
        return v * np.where(self.relative, self.span * 0.5, self.span)

    def to_normalized(self, dev: np.ndarray) -> np.ndarray:
        u = (np.asarray(dev, dtype=np.float64) - self.at0) / self.span
        return np.where(self.relative, u * 2.0 - 1.0, u)

    def to_normalized_at(self, dofs: np.ndarray, dev: np.ndarray) -> np.ndarray:
        """to_normalized for values of the given DOF indices (any number, repeats allowed)."""
        d = np.asarray(dofs, dtype=np.int64)
        u = (np.asarray(dev, dtype=np.float64) - self.at0[d]) / self.span[d]
        return np.where(self.relative[d], u * 2.0 - 1.0, u)
