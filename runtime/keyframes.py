"""Keyframed curves: `keys(0: 0.2, 0.4: 1 ease, 1.2: 0.2, loop)`.

The interpolant is the monotone cubic Hermite spline of Fritsch & Carlson
(scipy's `PchipInterpolator`): C¹ between keys, and it never overshoots — it
stays between the values of the two keys around it, so a curve keyed in [0, 1]
stays in [0, 1] (the lint's range check of a curve is therefore exact at its
keys), and a run of equal keys is exactly flat (a held pose, or a stick that did
not move, stays put). A Catmull–Rom spline would overshoot both. A key marked
`ease` gets a zero tangent (the motion eases in and out of it), which keeps
PCHIP's no-overshoot property. A `loop` curve repeats with period = last time −
first time; its end tangents are taken periodically, so it is C¹ across the wrap.

Compile time (`fit`) computes each segment's cubic: PCHIP's tangents are
scipy's own formula (`PchipInterpolator`, Fritsch–Carlson with its three-point
ends) written out in numpy, because importing scipy.interpolate costs 0.4–0.6 s
and `lint` and the editor compile on every keystroke; the tests check the
curves equal scipy's PchipInterpolator / CubicHermiteSpline to rounding. Run
time (`evaluate`) is numpy only: `searchsorted` for the segment, then Horner. A curve holds its first value before its first key and
its last value after its last key (one-shot).

A curve is stored as `knots[n]` and `coef[n, 4]`: row i is the cubic
``((c0·dx + c1)·dx + c2)·dx + c3`` of dx = x − knots[i] on [knots[i], knots[i+1]);
the last row is the constant last value (what holds after the end).
"""
from __future__ import annotations

import numpy as np

from animotion.records import Frozen, _set


class Curve(Frozen):
    __slots__ = ("knots", "coef", "period")
    knots: np.ndarray  # float64[n], strictly increasing
    coef: np.ndarray  # float64[n, 4]
    period: float  # 0: one-shot; else loops from knots[0] with this period

    def __init__(self, knots: np.ndarray, coef: np.ndarray, period: float = 0.0):
        _set(self, "knots", knots)
        _set(self, "coef", coef)
        _set(self, "period", period)

    def __call__(self, x) -> np.ndarray:
        return evaluate(self.knots, self.coef, self.period, x)

    def key(self) -> tuple:
        """Content key (equal curves are stored once)."""
        return (self.knots.tobytes(), self.coef.tobytes(), float(self.period))


def fit(times, values, eased=None, loop: bool = False) -> Curve:
    """The PCHIP curve through (times, values); `eased[i]`: a zero tangent at key i.

    Times must be strictly increasing (the compiler reports otherwise, with spans)."""
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if loop:  # tangents of the periodic extension: neighbours across the wrap
        period = t[-1] - t[0]
        te = np.concatenate([[t[-2] - period], t, [t[1] + period]])
        ve = np.concatenate([[v[-2]], v, [v[1]]])
        d = pchip_tangents(te, ve)[1:-1]
        d[-1] = d[0]
    else:
        period = 0.0
        d = pchip_tangents(t, v)  # two keys: the straight line
    if eased is not None:
        d = np.where(np.asarray(eased, dtype=bool), 0.0, d)
    return Curve(t, hermite(t, v, d), float(period))


def pchip_tangents(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """PCHIP's tangent at each key (scipy.interpolate.PchipInterpolator's, in numpy):
    the weighted harmonic mean of the neighbouring slopes, 0 at a local extremum or
    beside a flat segment; at the ends a three-point estimate kept shape-preserving."""
    h = np.diff(t)
    m = np.diff(v) / h
    if len(t) == 2:
        return np.full(2, m[0])
    d = np.zeros(len(t))
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same = (np.sign(m[1:]) == np.sign(m[:-1])) & (m[1:] != 0.0) & (m[:-1] != 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        whmean = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)
        d[1:-1] = np.where(same, 1.0 / whmean, 0.0)
    d[0] = _edge(h[0], h[1], m[0], m[1])
    d[-1] = _edge(h[-1], h[-2], m[-1], m[-2])
    return d


def _edge(h0: float, h1: float, m0: float, m1: float) -> float:
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3.0 * m0):
        return 3.0 * m0
    return float(d)


def hermite(t: np.ndarray, v: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Each segment's cubic from the values and tangents at its ends (as scipy's
    CubicHermiteSpline), as rows (c0, c1, c2, c3) of powers 3..0; a last constant row."""
    h = np.diff(t)
    m = np.diff(v) / h
    coef = np.zeros((len(t), 4))
    coef[:-1, 0] = (d[:-1] + d[1:] - 2.0 * m) / (h * h)
    coef[:-1, 1] = (3.0 * m - 2.0 * d[:-1] - d[1:]) / h
    coef[:-1, 2] = d[:-1]
    coef[:-1, 3] = v[:-1]
    coef[-1, 3] = v[-1]
    return coef


def evaluate(knots: np.ndarray, coef: np.ndarray, period: float, x) -> np.ndarray:
    """The curve at x (any shape): the segment by binary search, then Horner."""
    x = np.asarray(x, dtype=np.float64)
    t0 = knots[0]
    if period > 0.0:
        x = t0 + np.mod(x - t0, period)
    i = np.searchsorted(knots, x, side="right") - 1
    np.clip(i, 0, len(knots) - 1, out=i)
    dx = np.maximum(x - knots[i], 0.0)  # before the first key: its value
    c = coef[i]
    y = c[..., 0] * dx
    y += c[..., 1]
    y *= dx
    y += c[..., 2]
    y *= dx
    y += c[..., 3]
    return y


def thin(times: np.ndarray, values: np.ndarray, tolerance: float, *, error=None, keys=None,
         hold: int = 2, max_rounds: int = 10_000) -> np.ndarray:
    """Indices of the samples to keep as keys so that the PCHIP curve through them stays
    within `tolerance` of the samples, checked on the actual interpolant at every sample.

    `error(y)` (default |y − values|) measures the deviation of the curve's samples y
    (a recorder measures the input the robot reads, after its follow smoothing);
    `keys` = (key times, key values) as they will be written (rounded), by sample.
    Greedy, Douglas–Peucker style: start from the ends and both ends of every run of at
    least `hold` equal samples (a held value stays exactly held), then add, in each
    segment still out of tolerance, its sample of worst deviation."""
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    kt, kv = (t, v) if keys is None else (np.asarray(keys[0], dtype=np.float64), np.asarray(keys[1], dtype=np.float64))
    error = error if error is not None else (lambda y: np.abs(y - v))
    n = len(t)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    same = np.r_[False, v[1:] == v[:-1]]  # same[i]: sample i repeats sample i - 1
    starts = np.flatnonzero(~same)
    ends = np.r_[starts[1:] - 1, n - 1]
    held = ends - starts + 1 >= hold
    keep[starts[held]] = True
    keep[ends[held]] = True
    for _ in range(max_rounds):
        idx = np.flatnonzero(keep)
        err = error(fit(kt[idx], kv[idx])(t))
        bad = err > tolerance
        if not bad.any() or len(idx) >= n:
            break
        seg = np.searchsorted(idx, np.arange(n), side="right") - 1
        order = np.lexsort((-err, seg))  # by segment, worst first
        first = order[np.r_[True, np.diff(seg[order]) != 0]]
        keep[first[bad[first]]] = True
    return np.flatnonzero(keep)
