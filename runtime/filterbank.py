"""Motion signal processing: the 7-band multiresolution filterbank (Bruderlin & Williams '95).

G_0 = x; G_{k+1} = kernel_k * G_k with the 5-tap B-spline kernel [1, 4, 6, 4, 1] / 16
applied a trous (no decimation); bands L_k = G_k - G_{k+1} (k = 0..6), residual G_7;
output = g_dc G_7 + sum_k g_k L_k.

Bands are defined in hertz, not samples: they are the bands of a 30 Hz signal at every
runtime rate.  Level k's taps sit 2^k / 30 s apart, i.e. 2^k R / 30 samples at rate R;
a tap that falls between samples reads the level's signal through a cubic Lagrange
interpolant (4 samples), folded into a fixed sparse kernel per level.  At 30 Hz (and at
any multiple of 30 Hz) every tap is an integer and the bank is exactly the textbook one.
See docs/filterbank.md.

The output is evaluated in the telescoped form  y = sum_{k=0..7} c_k G_k  with
c = diff([0, g_0 .. g_6, g_dc]); it equals the band sum, and with unit gains c = (1, 0 .. 0)
so y is x bit for bit.

Ends are held: the signal is taken as constant (its first / last value) beyond its ends,
once, before the cascade, so the bank is a single linear time-invariant filter of the
held signal and streaming with a known future reproduces the offline result.
"""
from __future__ import annotations

import math
from typing import Callable, Iterator

import numpy as np

from .filterstream import FilterStream, Inertialization, switch_blends  # re-exported: the runtime imports both from here
from .plan import N_BANDS

__all__ = ["FilterBank", "FilterStream", "Inertialization", "switch_blends", "KERNEL", "N_GAINS", "gains_to_coeffs"]

KERNEL = np.array([1.0, 4.0, 6.0, 4.0, 1.0]) / 16.0
N_GAINS = N_BANDS + 1  # bands 0 (highest) .. 6, then the residual / DC gain
WINDOW = 16384  # output frames per batch window (each read with a halo of `lookahead` either side)


def gains_to_coeffs(gains: np.ndarray) -> np.ndarray:
    """Band gains [..., 8] -> coefficients c [..., 8] of G_0 .. G_7 (y = sum c_k G_k).

    sum_k g_k (G_k - G_{k+1}) + g_dc G_7 = g_0 G_0 + sum_{k=1..7} (g_k - g_{k-1}) G_k.
    A 7-wide gain vector gets the default DC gain 1.
    """
    g = np.asarray(gains, dtype=np.float64)
    if g.shape[-1] == N_BANDS:
        g = np.concatenate([g, np.ones(g.shape[:-1] + (1,))], axis=-1)
    if g.shape[-1] != N_GAINS:
        raise ValueError(f"filter gains need {N_BANDS} or {N_GAINS} values per frame, got shape {g.shape}")
    c = g.copy()
    c[..., 1:] -= g[..., :-1]
    return c


def _lagrange4(phi: float) -> np.ndarray:
    """Cubic Lagrange weights on nodes -1, 0, 1, 2 for a point phi in [0, 1) past node 0."""
    return np.array(
        [
            -phi * (phi - 1.0) * (phi - 2.0) / 6.0,
            (phi + 1.0) * (phi - 1.0) * (phi - 2.0) / 2.0,
            -(phi + 1.0) * phi * (phi - 2.0) / 2.0,
            (phi + 1.0) * phi * (phi - 1.0) / 6.0,
        ]
    )


def _level_taps(spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Sparse kernel (integer offsets, weights) of one a trous level with taps `spacing` samples apart.

    Built for the positive taps and mirrored, so it is exactly symmetric (zero phase).
    """
    taps: dict[int, float] = {0: KERNEL[2]}
    for j in (1, 2):
        pos = j * spacing
        near = round(pos)
        if abs(pos - near) < 1e-9 * max(1.0, pos):
            nodes, weights = np.array([near]), np.array([1.0])
        else:
            base = math.floor(pos)
            nodes, weights = base + np.arange(-1, 3), _lagrange4(pos - base)
        for o, w in zip(nodes, weights):
            for s in (1, -1):
                taps[int(s * o)] = taps.get(int(s * o), 0.0) + KERNEL[2 + j] * w
    offsets = np.array(sorted(taps), dtype=np.int64)
    return offsets, np.array([taps[o] for o in offsets])


class FilterBank:
    """The 7-band filterbank at one runtime rate, its bands those of a `base_rate` signal.

    `lookahead` / `history`: frames of future / past needed around an output frame
    (254 at 30 Hz, 8477 at 1 kHz: 8.47 s either way).
    """

    n_levels = N_BANDS

    def __init__(self, rate: float, base_rate: float = 30.0) -> None:
        if not (rate > 0 and base_rate > 0):
            raise ValueError("rate and base_rate must be positive")
        self.rate = float(rate)
        self.base_rate = float(base_rate)
        self.kernel = KERNEL.copy()
        #: per level: (offsets, weights) of its sparse kernel in frames at this rate
        self.taps: list[tuple[np.ndarray, np.ndarray]] = [
            _level_taps(2**k * self.rate / self.base_rate) for k in range(self.n_levels)
        ]
        #: per level: half-width of its kernel in frames
        self.widths: list[int] = [int(np.max(np.abs(offs))) for offs, _ in self.taps]
        # reach[k]: frames of G_k needed either side of an output frame (reach[0] = all, reach[7] = 0)
        self.reach: list[int] = [sum(self.widths[k:]) for k in range(self.n_levels + 1)]
        self.lookahead: int = self.reach[0]
        self.history: int = self.reach[0]

    # ------------------------------------------------------------ core
    def levels(self, p: np.ndarray, scratch: list[np.ndarray] | None = None) -> list[np.ndarray]:
        """The cascade G_0 .. G_7 of a contiguous window p [n + 2*lookahead, D].

        G_k comes back trimmed to [n + 2*reach[k], D]: row reach[k] of G_k is the
        frame at row lookahead of p.  `scratch` (from `_scratch`) holds the levels and
        one product buffer, so a batch reuses them from window to window instead of
        allocating a full-size temporary per tap.
        """
        return [p, *self.iter_levels(p, scratch)]

    def iter_levels(self, p: np.ndarray, scratch: list[np.ndarray] | None = None) -> Iterator[np.ndarray]:
        """G_1 .. G_7 of `levels(p)`, one level per iteration (a stream spreads a rebuild's
        cascade over several frames this way)."""
        cur = p
        for k, ((offs, w), width) in enumerate(zip(self.taps, self.widths)):
            n = len(cur) - 2 * width
            if scratch is None:
                nxt, tmp = np.empty((n,) + cur.shape[1:]), np.empty((n,) + cur.shape[1:])
            else:
                nxt, tmp = scratch[k][:n], scratch[-1][:n]
            np.multiply(cur[width + offs[0] : width + offs[0] + n], w[0], out=nxt)
            for o, wt in zip(offs[1:], w[1:]):
                np.multiply(cur[width + o : width + o + n], wt, out=tmp)
                nxt += tmp
            yield nxt
            cur = nxt

    def _scratch(self, rows: int, shape: tuple[int, ...]) -> list[np.ndarray]:
        """Buffers for `levels` of windows up to `rows` rows: one per level and one product."""
        return [np.empty((rows,) + shape) for _ in range(self.n_levels + 1)]

    def _combine(self, p: np.ndarray, gains: np.ndarray, n: int, window: int = WINDOW) -> np.ndarray:
        """Output frames of p [n + 2*lookahead, D] in windows of `window` frames, each with a
        halo of `lookahead` either side: memory is O(window), not O(n), per level."""
        y = np.empty((n,) + p.shape[1:])

        def into(a: int, b: int, ya: np.ndarray) -> None:
            y[a:b] = ya

        self.combine_into(p, gains, n, into, window=window)
        return y

    def combine_into(
        self,
        p: np.ndarray,
        gains: np.ndarray,
        n: int,
        sink: Callable[[int, int, np.ndarray], None],
        keep: tuple[int, ...] = (),
        window: int = WINDOW,
    ) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Like `_combine`, but hand each window's output rows a..b-1 to sink(a, b, y[b - a, D])
        (the buffer is reused), and return {row: (y [D], levels G_0 .. G_7 [8, D])} for the
        output rows in `keep`.  gains: [8] or [n, 8]."""
        g_all = np.asarray(gains, dtype=np.float64)
        if g_all.ndim == 2 and g_all.shape[0] != n:
            raise ValueError(f"per-frame gains have {g_all.shape[0]} rows for {n} frames")
        h = self.lookahead
        kept: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        scratch = None
        ybuf = np.empty((min(n, window),) + p.shape[1:])
        for a in range(0, n, window):
            b = min(n, a + window)
            ca = gains_to_coeffs(g_all[a:b] if g_all.ndim == 2 else g_all)
            ca = np.broadcast_to(ca, (b - a, N_GAINS))
            ya = ybuf[: b - a]
            here = [r for r in keep if a <= r < b]
            if not here and np.all(ca[:, 1:] == 0.0):  # unit (or uniform) gains: no need to run the cascade
                np.multiply(ca[:, :1], p[h + a : h + b], out=ya)
                sink(a, b, ya)
                continue
            if scratch is None:
                scratch = self._scratch(min(n, window) + 2 * h, p.shape[1:])
            ya[:] = 0.0
            lv = self.levels(p[a : b + 2 * h], scratch)
            for k, g in enumerate(lv):
                r = self.reach[k]
                ya += ca[:, k, None] * g[r : r + b - a]
            for row in here:
                kept[row] = (ya[row - a].copy(), np.stack([g[r + row - a] for g, r in zip(lv, self.reach)]))
            sink(a, b, ya)
        return kept

    # ------------------------------------------------------------ offline
    def apply(self, x: np.ndarray, gains: np.ndarray) -> np.ndarray:
        """Filter x [N, D] (or [N]) offline, both ends held; gains [8] or per output frame [N, 8]."""
        x2, flat = _as_2d(x)
        if len(x2) == 0:
            return x2.reshape(np.shape(x)).copy()
        h = self.lookahead
        p = np.concatenate([np.repeat(x2[:1], h, axis=0), x2, np.repeat(x2[-1:], h, axis=0)])
        y = self._combine(p, gains, len(x2))
        return y[:, 0] if flat else y

    def apply_future(self, x_ext: np.ndarray, gains: np.ndarray) -> np.ndarray:
        """Filter frames 0..N-1 of x_ext [N + lookahead, D] whose last `lookahead` frames are the true future.

        The past before frame 0 is held at frame 0.  Gains [8] or [N, 8].
        """
        x2, flat = _as_2d(x_ext)
        n = len(x2) - self.lookahead
        if n < 0:
            raise ValueError(f"apply_future needs at least lookahead={self.lookahead} frames, got {len(x2)}")
        p = np.concatenate([np.repeat(x2[:1], self.history, axis=0), x2])
        y = self._combine(p, gains, n)
        return y[:, 0] if flat else y

    def bands(self, x: np.ndarray) -> np.ndarray:
        """Decompose x [N, D] (ends held) into [8, N, D]: L_0 .. L_6 and G_7; they sum to x."""
        x2, flat = _as_2d(x)
        h, n = self.lookahead, len(x2)
        p = np.concatenate([np.repeat(x2[:1], h, axis=0), x2, np.repeat(x2[-1:], h, axis=0)])
        g = [lv[r : r + n] for lv, r in zip(self.levels(p), self.reach)]
        out = np.stack([g[k] - g[k + 1] for k in range(self.n_levels)] + [g[-1]])
        return out[..., 0] if flat else out

    # ------------------------------------------------------------ analysis
    def level_responses(self, f: np.ndarray) -> np.ndarray:
        """Frequency responses of G_0 .. G_7 at frequencies f (Hz): [8, len(f)], real (zero phase)."""
        f = np.atleast_1d(np.asarray(f, dtype=np.float64))
        out = [np.ones_like(f)]
        for offs, w in self.taps:
            out.append(out[-1] * (w[:, None] * np.cos(2 * np.pi * np.outer(offs, f) / self.rate)).sum(0))
        return np.stack(out)

    def band_responses(self, f: np.ndarray) -> np.ndarray:
        """Responses of L_0 .. L_6 and G_7 at frequencies f (Hz): [8, len(f)]."""
        g = self.level_responses(f)
        return np.concatenate([g[:-1] - g[1:], g[-1:]])

    def response(self, f: np.ndarray, gains: np.ndarray) -> np.ndarray:
        """The bank's response g_dc G_7(f) + sum_k g_k L_k(f) at frequencies f (Hz)."""
        g = np.asarray(gains, dtype=np.float64)
        if g.shape[-1] == N_BANDS:
            g = np.append(g, 1.0)
        return g @ self.band_responses(f)

    def peak_frequencies(self) -> np.ndarray:
        """Frequency (Hz) at which each band L_0 .. L_6 peaks, for the base-rate bank."""
        ref = FilterBank(self.base_rate, self.base_rate) if self.rate != self.base_rate else self
        f = np.geomspace(1e-3, self.base_rate / 2, 20001)
        resp = ref.band_responses(f)[: self.n_levels]
        return f[np.argmax(resp, axis=1)]

    def combined_kernel(self, gains: np.ndarray) -> np.ndarray:
        """The whole bank as one symmetric FIR [2*lookahead + 1] for constant gains."""
        h = self.lookahead
        p = np.zeros((4 * h + 1, 1))
        p[2 * h, 0] = 1.0
        y = self._combine(p, np.asarray(gains, dtype=np.float64), 2 * h + 1)
        return y[:, 0]


def _as_2d(x: np.ndarray) -> tuple[np.ndarray, bool]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        return a[:, None], True
    if a.ndim != 2:
        raise ValueError(f"expected a signal [N, D] or [N], got shape {a.shape}")
    return a, False
