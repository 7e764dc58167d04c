"""Per-frame cost of the streaming filterbank (with its look-ahead) vs a per-frame lfilter FIR.

    python benchmarks/filterbank.py [--dofs 10] [--seconds 20] [--quick]

For 10 DOFs at 30 Hz and at 1 kHz: the time of each FilterStream.next() (median, p99,
max) and the amortized mean including the stream's start-up, and the same for a
baseline measured in the same run: scipy.signal.lfilter called once per frame with its
`zi` state on one sample, an FIR of the same order as the bank's combined kernel at that
rate (2 * lookahead + 1 taps).  The baseline is causal, i.e. it delays the motion by the
look-ahead; it is only a cost reference.  The source is a cheap explicit function of time
(a few sines per DOF); the compositor's own cost is measured elsewhere.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.signal import lfilter

from animotion.runtime.filterbank import FilterBank, FilterStream

NERVOUS = np.array([2.0, 2.0, 1.6, 1.3, 1.0, 1.0, 1.0, 1.0])


def make_source(rate: float, dofs: int):
    freqs = np.geomspace(0.1, 8.0, dofs)

    def source(start: int, stop: int) -> np.ndarray:
        t = np.arange(start, stop)[:, None] / rate
        return 0.5 + 0.2 * np.sin(2 * np.pi * freqs * t) + 0.1 * np.sin(2 * np.pi * 3.3 * freqs * t + 1.0)

    return source


def stats(samples_s: np.ndarray, total_s: float, frames: int) -> dict[str, float]:
    us = samples_s * 1e6
    return {
        "median": float(np.median(us)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "mean": total_s * 1e6 / frames,
    }


def blended_gains(start: int, stop: int) -> np.ndarray:
    """Per-frame gains, as a behaviour blending NERVOUS in and out makes them."""
    w = 0.5 - 0.5 * np.cos(np.arange(start, stop) * 1e-3)
    return 1.0 + w[:, None] * (NERVOUS - 1.0)


def bench_stream(rate: float, dofs: int, frames: int, gains=NERVOUS) -> dict[str, float]:
    bank = FilterBank(rate)
    stream = FilterStream(bank, make_source(rate, dofs), gains)
    times = np.empty(frames)
    clock = time.perf_counter
    t_start = clock()
    for i in range(frames):
        t0 = clock()
        stream.next()
        times[i] = clock() - t0
    total = clock() - t_start
    steady = times[1:]
    # a command: invalidate() + the next frame, which rebuilds the cascade from the new source
    rebuilds = []
    for _ in range(5):
        t0 = clock()
        stream.invalidate()
        stream.next()
        rebuilds.append(clock() - t0)
        for _ in range(3 * stream.block):
            stream.next()
    return stats(steady, float(steady.sum()), len(steady)) | {
        "block": stream.block,
        "lookahead": bank.lookahead,
        "first": times[0] * 1e6,
        "run_mean": total * 1e6 / frames,
        "rebuild": float(np.median(rebuilds)) * 1e6,
    }


def bench_lfilter(rate: float, dofs: int, frames: int) -> dict[str, float]:
    bank = FilterBank(rate)
    b = bank.combined_kernel(NERVOUS)
    a = np.array([1.0])
    source = make_source(rate, dofs)
    zi = np.zeros((len(b) - 1, dofs))
    x = source(0, frames)
    times = np.empty(frames)
    clock = time.perf_counter
    t_start = clock()
    for i in range(frames):
        t0 = clock()
        _, zi = lfilter(b, a, x[i : i + 1], axis=0, zi=zi)
        times[i] = clock() - t0
    total = clock() - t_start
    return stats(times, total, frames) | {"taps": len(b)}  # (no start-up to exclude)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dofs", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20.0, help="seconds of motion streamed per rate")
    ap.add_argument("--quick", action="store_true", help="3 s per rate (a smoke run, noisier figures)")
    args = ap.parse_args()
    if args.quick:
        args.seconds = min(args.seconds, 3.0)
    print(f"filterbank streaming benchmark: {args.dofs} DOFs, NERVOUS gains, {args.seconds:g} s per rate")
    print("source: a cheap explicit function of time (sines); compositor cost is not included")
    print("times in microseconds per frame; 'mean' is amortized over the steady run (first frame excluded)\n")
    for rate in (30.0, 1000.0):
        frames = int(args.seconds * rate)
        s = bench_stream(rate, args.dofs, frames)
        sg = bench_stream(rate, args.dofs, frames, blended_gains)
        base = bench_lfilter(rate, args.dofs, min(frames, int(5 * rate)))
        print(f"{rate:g} Hz  (look-ahead {s['lookahead']} frames = {s['lookahead'] / rate:.2f} s, block {s['block']})")
        print(
            f"  FilterStream.next()      median {s['median']:8.2f}  p99 {s['p99']:8.2f}"
            f"  max {s['max']:9.1f}  mean {s['mean']:8.2f}"
        )
        print(
            f"  ... per-frame gains      median {sg['median']:8.2f}  p99 {sg['p99']:8.2f}"
            f"  max {sg['max']:9.1f}  mean {sg['mean']:8.2f}"
        )
        print(
            f"  lfilter FIR {base['taps']:5d} taps  median {base['median']:8.2f}  p99 {base['p99']:8.2f}"
            f"  max {base['max']:9.1f}  mean {base['mean']:8.2f}"
        )
        print(
            f"  ratio stream / lfilter   median {s['median'] / base['median']:.3f}"
            f"  p99 {s['p99'] / base['p99']:.3f}  mean {s['mean'] / base['mean']:.3f}"
        )
        print(
            f"  start-up (first next(), fills {s['lookahead']} frames of look-ahead) {s['first'] / 1e3:.1f} ms;"
            f" mean over the run incl. start-up {s['run_mean']:.2f};"
            f" invalidate() + next() (rebuild) {s['rebuild'] / 1e3:.1f} ms"
        )
        if rate == 1000.0:
            verdict = "meets" if s["mean"] <= 100.0 else "MISSES"
            print(
                f"  target <= 100 us per frame at 1 kHz (amortized): {verdict} (mean {s['mean']:.1f});"
                f" one frame in {s['block']} computes a block: p99 {s['p99']:.1f}, max {s['max']:.1f}"
            )
        print()


if __name__ == "__main__":
    main()
