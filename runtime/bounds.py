"""The bounds of the language and of plans: every rate, duration, tempo, level and size.

One home for them: the compiler reports a value outside its bound as a located
error, `Plan.load` refuses a plan holding one (PlanError), and the runtime's
loops rely on them to be bounded by construction. docs/language.md states
each bound and why it is where it is.

The bounds are generous for real use and small enough for the arithmetic:
the fastest event a trigger may produce lasts `MIN_DURATION`, so no trigger
makes more than ``1 / MIN_DURATION`` events per second, and no loop over
events, frames or blocks runs more than a known number of times per second
of motion.
"""
from __future__ import annotations

import math

import numpy as np

from animotion.records import Frozen, _set

# ---------------------------------------------------------------- the numbers
MIN_DURATION = 1e-3  # s: rise, fall, follow, a trigger's length (one 1 kHz frame)
MAX_DURATION = 1e6  # s (11.6 days): any duration, gap or scene time
MAX_RATE = 1e3  # /s: a trigger's rate, a drive's rate or decay
MIN_RATE = 1.0 / MAX_DURATION  # /s: a trigger's or a drive's rate (slower is "never")
MAX_TRIGGER_EVENTS_PER_SECOND = 1.0 / MIN_DURATION  # what rate ≤ MAX_RATE and length ≥ MIN_DURATION allow
TRIGGER_PERIOD = 3600.0  # s of local time after which a trigger's events repeat (runtime/trigger.py)
DRIVE_REARM = 0.05  # a drive that fired fires again only once its level has fallen below 1 − this
MIN_TEMPO, MAX_TEMPO = 1e-3, 1e3  # an action's tempo and a scene's tempo factor
MAX_LEVEL = 1e3  # weights, inhibition strengths, selection and urge levels
MAX_VALUE = 1e6  # input values and defaults, look / drive / set values, rest and range numbers
MAX_GAIN = 100.0  # |filter gain|: 40 dB, far past what any motion needs
MAX_SEED = 2**63 - 1  # seeds are whole numbers 0 ≤ seed ≤ MAX_SEED (an int64)

# the range of each DOF kind: positions of an absolute DOF, velocities of a relative one
KIND_RANGE = {"absolute": (0.0, 1.0), "relative": (-1.0, 1.0)}

# sizes of a program / plan (counts of table entries)
MAX_NAMES = 10_000  # DOFs, inputs, noise tables, actions, behaviours, filters, scenes, drives …
MAX_CODE = 1_000_000  # instructions of all programs together (and constants)
MAX_EVENTS = 1_000_000  # scene events
MAX_PLAN_BYTES = 64 * 2**20  # a plan file, and all its arrays uncompressed (the pet robot: 14 kB)
MAX_PLAN_MEMBERS = 100  # arrays in a plan file
MAX_NAME_CHARS = 10_000  # one name or source text in a plan
MAX_TRIGGER_NESTING = 32  # triggers inside trigger shapes inside …: the runtime recurses this deep
MIN_KEYS = 2  # a keyframed curve needs a start and an end
MAX_KEYS = 1_000_000  # keyframes of all curves of a plan together
# retargets a run's scene curves become on its frame grid (engine.curve_events): a curve is
# one `set` a frame while it moves, so its length times the rate is bounded, not its keys alone
MAX_CURVE_SETS = 200_000


class Bound(Frozen):
    """A closed interval [lo, hi] (or (lo, hi] with `open_lo`) of finite numbers."""

    __slots__ = ("lo", "hi", "unit", "open_lo")
    lo: float
    hi: float
    unit: str
    open_lo: bool

    def __init__(self, lo: float, hi: float, unit: str = "", open_lo: bool = False):
        _set(self, "lo", lo)
        _set(self, "hi", hi)
        _set(self, "unit", unit)
        _set(self, "open_lo", open_lo)

    def contains(self, x: float) -> bool:
        x = float(x)
        if not math.isfinite(x) or x > self.hi:
            return False
        return x > self.lo if self.open_lo else x >= self.lo

    def holds(self, x) -> np.ndarray:
        """`contains`, elementwise over an array."""
        x = np.asarray(x, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            above = x > self.lo if self.open_lo else x >= self.lo
            return np.isfinite(x) & above & (x <= self.hi)

    def describe(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        left = "greater than" if self.open_lo else "at least"
        return f"{left} {self.lo:g}{unit} and at most {self.hi:g}{unit}"


DURATION = Bound(MIN_DURATION, MAX_DURATION, "s")  # rise, fall, follow, trigger length
GAP = Bound(0.0, MAX_DURATION, "s")  # a trigger's gap
TIME = Bound(0.0, MAX_DURATION, "s")  # a scene event's time
TRIGGER_RATE = Bound(MIN_RATE, MAX_RATE, "/s")
DRIVE_RATE = Bound(MIN_RATE, MAX_RATE, "/s")
DRIVE_DECAY = Bound(0.0, MAX_RATE, "/s")
TEMPO = Bound(MIN_TEMPO, MAX_TEMPO)
LEVEL = Bound(0.0, MAX_LEVEL)  # weight, inhibition strength, selection level
URGE_LEVEL = Bound(0.0, MAX_LEVEL, open_lo=True)
UNIT = Bound(0.0, 1.0)  # a drive's start
VALUE = Bound(-MAX_VALUE, MAX_VALUE)  # input values, expression constants
GAIN = Bound(-MAX_GAIN, MAX_GAIN)
SEED = Bound(0.0, float(MAX_SEED))
KEY_TIME = Bound(0.0, MAX_DURATION, "s")  # a keyframe's time (seconds of the curve's argument)


def is_seed(x: float) -> bool:
    """A whole number in [0, MAX_SEED] (checked without int(), which overflows on inf)."""
    return SEED.contains(x) and float(x) == math.floor(x) and float(x) < 2.0**63
