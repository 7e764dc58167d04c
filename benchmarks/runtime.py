"""Runtime benchmarks: per-frame step, real-time worst cases, a puppeteer session, batch.

    python benchmarks/runtime.py [--quick]

Each figure is printed beside its goal, and step costs with their ratio (of means and of
p99) to the object-per-mapping baseline (`benchmarks/naive.py`) measured in the same run
on the same compiled plan.  Real time is about the worst frame, not the median: the
puppeteer case steps at 1 kHz with the filter on and a live command every 100 ms and
counts the frames over the 1 ms budget.  Timings on a shared machine are noisy.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from naive import NaiveRuntime  # noqa: E402

from animotion.compiler import build, compile_source  # noqa: E402
from animotion.runtime import commands as C  # noqa: E402
from animotion.runtime.engine import Runtime  # noqa: E402
from animotion.runtime.realtime import LiveHeap, keep_heap  # noqa: E402

FUNCS = ["N1", "N2", "N3", "rsin", "rcos", "rsin(t / 3)", "0.8 * rsin(t / 3) + 0.2 * N1", "N2(t * 0.5)"]


def figure(n_dofs: int, n_actions: int, n_weighted: int, filters: bool) -> str:
    """A program shaped like the paper's robot (or bigger): actions of 1–4 mappings."""
    rng = np.random.default_rng(1)
    lines = ["robot figure {"]
    for d in range(n_dofs):
        lines.append(f"    dof D{d} " + ("relative" if d % 10 == 9 else f"absolute rest {0.3 + 0.4 * rng.random():.3f}"))
    lines += ["}", "noise N1 seed 1", "noise N2 seed 2", "noise N3 seed 3"]
    lines.append("function BLINK = trigger(rcos, rate 0.3 /s, gap 2 s, length 0.25 s)")
    if filters:
        lines.append("filter NERVOUS gains 2.0 2.0 1.6 1.3 1.0 1.0 1.0")
    for a in range(n_actions):
        maps = []
        for d in rng.choice(n_dofs, size=min(n_dofs, 1 + a % 4), replace=False):
            f = "BLINK" if a % 13 == 0 else FUNCS[(a + d) % len(FUNCS)]
            lo, hi = (-0.3, 0.3) if d % 10 == 9 else (0.2, 0.8)
            maps.append(f"    (D{d}, {lo}, {hi}, {f})")
        tempo = f" tempo {0.5 + rng.random() * 1.5:.2f}"
        lines += [f"action A{a}{tempo} {{", *maps, "}"]
    weighted = ", ".join(f"[A{a}, {0.05 if a % 3 else 1.0}]" for a in range(n_weighted))
    lines.append(f"behaviour MAIN {{ {weighted} }}")
    return "\n".join(lines) + "\n"


def compiled(text: str):
    result = compile_source(text, "<benchmark>")
    if result.plan is None:
        raise SystemExit("benchmark program did not compile:\n" + "\n".join(d.message for d in result.diagnostics))
    return result.plan


def per_frame(step, frames: int, warm: int = 200) -> tuple[np.ndarray, float]:
    """Per-frame wall times (µs), and the mean CPU time per frame of this thread (µs):
    the mean is what a frame costs, the wall times also hold the time other processes
    of a shared machine took the core away (a 10 ms preemption is 2 µs on a mean of 5000)."""
    for _ in range(warm):
        step()
    out = np.empty(frames)
    clock = time.perf_counter_ns
    cpu0 = time.thread_time_ns()
    for i in range(frames):
        t0 = clock()
        step()
        out[i] = clock() - t0
    cpu = (time.thread_time_ns() - cpu0) / frames / 1000.0
    return out / 1000.0, cpu  # µs


def pct(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q))


def report_step(label: str, plan, rate: float, frames: int, goal_ratio: float) -> None:
    # ours and the baseline in alternating rounds, so a change in the machine's load
    # falls on both alike
    rt, naive = Runtime(plan, rate=rate, behaviour="MAIN"), NaiveRuntime(plan, "MAIN", rate)
    rounds = 5
    ours_w, base_w, ours_c, base_c = [], [], [], []
    for k in range(rounds):
        w, c = per_frame(rt.step, frames, warm=200 if k == 0 else 0)
        ours_w.append(w), ours_c.append(c)
        w, c = per_frame(naive.step, max(100, frames // 5), warm=50 if k == 0 else 0)
        base_w.append(w), base_c.append(c)
    ours, base = np.concatenate(ours_w), np.concatenate(base_w)
    # our median is flattered by computing frames ahead in blocks: the mean is what a
    # frame costs on average, p99 what a refill costs
    r_mean, r_p99 = base.mean() / ours.mean(), pct(base, 99) / pct(ours, 99)
    r_cpu = float(np.mean(base_c) / np.mean(ours_c))
    print(
        f"{label}: step median {np.median(ours):.1f} µs, p99 {pct(ours, 99):.1f} µs, max {ours.max():.0f} µs,"
        f" mean {ours.mean():.2f} µs (CPU {np.mean(ours_c):.2f} µs) | baseline median {np.median(base):.1f} µs,"
        f" p99 {pct(base, 99):.1f} µs, mean {base.mean():.1f} µs (CPU {np.mean(base_c):.1f} µs)"
        f"\n    ratio of means {r_cpu:.1f}x in CPU time (goal ≥ {goal_ratio:g}x: {_verdict(r_cpu >= goal_ratio)}),"
        f" {r_mean:.1f}x in wall time; ratio of p99 {r_p99:.1f}x"
    )


def _verdict(ok: bool) -> str:
    return "meets" if ok else "MISSES"


class _Timer:
    """Wall and CPU (this thread's) time of one call, in ms."""

    def __init__(self) -> None:
        self.wall = self.cpu = 0.0

    def __call__(self, fn, *args):
        c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
        out = fn(*args)
        self.wall, self.cpu = (time.perf_counter_ns() - t0) / 1e6, (time.thread_time_ns() - c0) / 1e6
        return out


def report_worst(plan, rate: float, budget_ms: float, goal_ms: float | None = None) -> None:
    """The frames that hurt in real time, with the filter on: the first step (with and
    without prime()), and the step that follows a live command.  Wall time includes what
    other processes took of the core; CPU time is this thread's own work."""
    tm = _Timer()
    rt = Runtime(plan, rate=rate, behaviour="CALM", filter="NERVOUS")
    tm(rt.step)
    cold = tm.wall
    rt = Runtime(plan, rate=rate, behaviour="CALM", filter="NERVOUS")
    tm(rt.prime)
    prime = tm.wall
    heap = LiveHeap(1.0 / rate, clock=lambda: rt.time).start()  # as the live loops do: collections between frames
    tm(rt.step)
    first, first_cpu = tm.wall, tm.cpu
    for _ in range(int(rate)):
        rt.step()
        heap.idle()
    after, after_cpu = [], []
    cmds = (C.Select("HAPPY"), C.Look(0.3, 0.6), C.Drive(0.4, 0.1), C.Select("SURPRISED"), C.Look(0.7, 0.4), C.Drive(-0.3, 0.2))
    for cmd in cmds:
        worst = worst_cpu = 0.0
        # above 60 Hz a command's rebuild is spread over the frames up to its switch (25 ms
        # later at 1 kHz, 125 ms at 100 Hz): watch all of them; the command's own time counts
        # with the step after it
        tm(rt.command, cmd)
        extra_w, extra_c = tm.wall, tm.cpu
        for _ in range(int(0.2 * rate) + 1):
            tm(rt.step)
            worst, worst_cpu = max(worst, tm.wall + extra_w), max(worst_cpu, tm.cpu + extra_c)
            extra_w = extra_c = 0.0
            heap.idle(tm.wall / 1e3)
        after.append(worst), after_cpu.append(worst_cpu)
        for _ in range(int(0.2 * rate)):
            rt.step()
            heap.idle()
    heap.stop()
    worst, worst_cpu = max(first, *after), max(first_cpu, *after_cpu)
    goal = f", goal {goal_ms:g} ms" if goal_ms else ""
    aim = f"; goal {goal_ms:g} ms: {_verdict(worst_cpu <= goal_ms)}" if goal_ms else ""
    print(
        f"filter on @{rate:g} Hz: first step {cold:.1f} ms unprimed; prime() {prime:.1f} ms, then first step {first:.3f} ms;"
        f" worst step in the 200 ms after each of {len(cmds)} live commands {max(after):.2f} ms wall,"
        f" {max(after_cpu):.2f} ms CPU (median {np.median(after):.2f} / {np.median(after_cpu):.2f})"
        f"\n    worst step incl. the first and one after a command: CPU {worst_cpu:.2f} ms"
        f" (budget ≤ {budget_ms:g} ms: {_verdict(worst_cpu <= budget_ms)}{aim}), wall {worst:.2f} ms"
        f" ({_verdict(worst <= budget_ms)}{goal})"
    )


def report_puppeteer(plan, seconds: float, rate: float = 1000.0, budget_ms: float = 1.0) -> None:
    """A puppeteer at 1 kHz, filter on, a live command every 100 ms (behaviour switches,
    gaze and drive changes); each frame's time includes the command given before it."""
    rng = np.random.default_rng(7)
    moods = ["HAPPY", "CALM", "NERVOUS", "SURPRISED", "SLEEPY", "AFRAID", "CUTE", "ANGRY"]
    rt = Runtime(plan, rate=rate, behaviour="CALM", filter="NERVOUS")
    rt.prime()
    # as the live loops do: collections between frames, after a quiet one (on the session's clock: the
    # frames here run faster than real time)
    heap = LiveHeap(1.0 / rate, clock=lambda: rt.time).start()
    n, every = int(seconds * rate), int(0.1 * rate)
    wall, cpu = np.empty(n), np.empty(n)
    clock, cclock = time.perf_counter_ns, time.thread_time_ns
    for i in range(n):
        c0, t0 = cclock(), clock()
        if i and i % every == 0:
            k = (i // every) % 3
            if k == 0:
                rt.command(C.Select(moods[(i // every // 3) % len(moods)]))
            elif k == 1:
                rt.command(C.Look(float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.3, 0.7))))
            else:
                rt.command(C.Drive(float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5))))
        rt.step()
        wall[i], cpu[i] = clock() - t0, cclock() - c0
        heap.idle(wall[i] / 1e9)  # after the frame went out, as live_loop does
    heap.stop()
    ms, cms = wall / 1e6, cpu / 1e6
    over, over_cpu = int((ms > budget_ms).sum()), int((cms > budget_ms).sum())
    print(
        f"puppeteer @{rate:g} Hz, filter on, a command every 100 ms, {seconds:g} s ({n:,} frames):"
        f" wall p50 {pct(ms, 50) * 1e3:.1f} µs, p99 {pct(ms, 99) * 1e3:.0f} µs, p99.9 {pct(ms, 99.9):.2f} ms,"
        f" max {ms.max():.2f} ms, mean {ms.mean() * 1e3:.0f} µs; CPU p99 {pct(cms, 99) * 1e3:.0f} µs,"
        f" p99.9 {pct(cms, 99.9):.2f} ms, max {cms.max():.2f} ms"
        f"\n    frames over the {budget_ms:g} ms budget: {over_cpu} of {n} in CPU time (goal 0: {_verdict(over_cpu == 0)}),"
        f" {over} in wall time ({_verdict(over == 0)})"
        f"\n    garbage collections between frames (LiveHeap): {heap.collections[0]} young, {heap.collections[1]} full,"
        f" the longest {heap.longest * 1e3:.2f} ms (automatic ones, inside steps, took up to ~2.5 ms)"
    )


def _render_child(filt: str, seconds: float) -> tuple[float, float]:
    """Render the pet's demo scene for `seconds` at 1 kHz in a fresh process: (seconds, peak MB)."""
    code = (
        "import resource, sys, time\n"
        "from animotion.runtime.realtime import keep_heap\n"
        "keep_heap()\n"  # as `animotion render` does
        "from animotion.compiler import build\n"
        "from animotion.runtime.engine import Runtime, frame_count\n"
        "plan = build('pet.act').plan\n"
        f"rt = Runtime(plan, rate=1000.0, scene='demo', filter={filt!r})\n"
        "t0 = time.perf_counter()\n"
        f"r = rt.render_frames(frame_count({seconds!r}, 1000.0), with_activations=False)\n"
        "took = time.perf_counter() - t0\n"
        "assert r.values.shape[0] and (r.values == r.values).all()\n"
        "print(took, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def report_filtered_batch(seconds: float) -> None:
    plain_s, plain_mb = _render_child(None, seconds)
    filt_s, filt_mb = _render_child("NERVOUS", seconds)
    hour = seconds / 3600
    print(
        f"batch render of pet.act's demo, {hour:g} h at 1 kHz: unfiltered {plain_s:.1f} s, peak {plain_mb:.0f} MB;"
        f" NERVOUS {filt_s:.1f} s, peak {filt_mb:.0f} MB"
        f"\n    filtered / unfiltered time {filt_s / plain_s:.2f}x (goal ≤ 3x: {_verdict(filt_s <= 3 * plain_s)}),"
        f" filtered peak {filt_mb:.0f} MB (goal ≤ 1024 MB for 1 h: "
        + (_verdict(filt_mb <= 1024) if hour >= 1 else "a quick run renders less; run without --quick") + ")"
    )


def report_batch(plan, seconds: float, base_seconds: float) -> None:
    rate = 1000.0
    rt = Runtime(plan, rate=rate, behaviour="MAIN")
    t0 = time.perf_counter()
    r = rt.render_frames(int(seconds * rate), with_activations=False)
    ours = time.perf_counter() - t0
    assert np.all(np.isfinite(r.values))
    naive = NaiveRuntime(plan, "MAIN", rate)
    n_base = int(base_seconds * rate)
    t0 = time.perf_counter()
    for _ in range(n_base):
        naive.step()
    base = (time.perf_counter() - t0) * (seconds / base_seconds)
    print(
        f"batch render {seconds / 3600:g} h at 1 kHz ({len(r.times):,} frames): {ours:.2f} s (goal ≤ 2 s for 1 h)"
        f" | baseline {base:.1f} s (measured on {base_seconds:g} s, scaled) | ratio {base / ours:.0f}x faster"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer frames and seconds (a smoke run, noisier figures)")
    args = ap.parse_args()
    frames = 1000 if args.quick else 5000
    paper = compiled(figure(10, 26, 6, filters=False))
    paper_f = compiled(figure(10, 26, 6, filters=True))
    large = compiled(figure(100, 300, 30, filters=False))
    pet = build("pet.act").plan
    kept = keep_heap()  # as run, puppet, preview and render do: freed memory is reused, not faulted in again
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"animotion runtime benchmark ({'quick' if args.quick else 'full'}; shared machine: timings are noisy;"
        f" load average {load:.1f} on {os.cpu_count()} CPUs). Goals are judged on CPU time, this thread's own"
        " work; wall time also holds what other processes took of the core, and is printed beside it."
        + (" Freed memory is kept for reuse (keep_heap), as the CLI's processes do." if kept else "")
    )
    report_step("paper robot (10 DOFs, 26 actions, 6 weighted) @30 Hz", paper, 30.0, frames, 20)
    report_step("paper robot with a filter declared (filterbank on) @30 Hz", paper_f, 30.0, frames, 10)
    report_step("large figure (100 DOFs, 300 actions, 30 weighted) @30 Hz", large, 30.0, frames, 20)
    report_worst(pet, 100.0, budget_ms=2.0)
    report_worst(pet, 1000.0, budget_ms=1.0, goal_ms=0.25)
    report_puppeteer(pet, 3.0 if args.quick else 60.0)
    report_batch(paper, 600.0 if args.quick else 3600.0, 5.0 if args.quick else 20.0)
    report_filtered_batch(60.0 if args.quick else 3600.0)


if __name__ == "__main__":
    main()
