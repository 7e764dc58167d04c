"""Show benchmark: skew between robots following one show over DDS.

    python benchmarks/show.py            # 10 robots, 30 and 100 Hz, a 6 s stretch of show each
    python benchmarks/show.py --quick    # a 3 s stretch each

Each robot is a real `animotion run pet.plan --join rN@band` process with its own
sim motor process; the conductor a real `animotion show`. DDS stays on loopback
(no multicast) in a domain of its own. Every robot writes a trace of the frames
it hands to its motor process (ANIMOTION_SHOW_TRACE); for each show frame all
robots sent, the skew is the spread of their send times. Two figures per rate:

* skew: what a watcher would see (clock agreement + each process's wake-up lateness);
* clock skew: the spread of the deadlines the robots aimed at (sent - late), i.e.
  how well their estimates of the conductor's clock agree.

The frames themselves are compared too: robots sharing a plan and seed must
send identical frames. Timings depend on the machine's load; say how loaded it was.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def run_rate(rate: float, robots: int, seconds: float, work: Path, pet: Path, band: Path, domain: int) -> dict:
    from showkit import animotion, following_since, loopback_env, stop, wait_for

    from animotion.show.trace import followed, percentiles, read_trace, skew

    traces = work / f"traces-{rate:g}"
    traces.mkdir()
    env = loopback_env(domain, traces)
    names = [f"r{i}" for i in range(robots)]
    procs = [animotion(["run", str(pet), "--join", f"{n}@band", "--rate", f"{rate:g}", "--duration", "600"], env,
                       work / f"{n}-{rate:g}.log") for n in names]
    t0 = time.monotonic()
    try:
        # every robot up (idle) before the show starts, so all follow from show time 0
        wait_for(lambda: all((traces / f"{n}.csv").exists() for n in names), 180, "the robots to start")
        conductor = animotion(["show", str(band), "--scene", "band", "--name", "band", "--start", "1",
                               "--duration", f"{seconds + 1:g}"], env, work / f"conductor-{rate:g}.log")
        procs.append(conductor)
        wait_for(lambda: all(following_since(traces / f"{n}.csv", t0) for n in names), 120, "every robot to follow")
        conductor.wait(seconds + 120)
    finally:
        stop(procs)
    tr = [read_trace(traces / f"{n}.csv") for n in names]
    maps = [followed(t) for t in tr]
    common = sorted(set.intersection(*(set(m) for m in maps)))
    vals = [t.values[[m[k] for k in common]] for t, m in zip(tr, maps)]
    identical = all(np.array_equal(vals[0], v) for v in vals[1:])
    late = np.concatenate([t.late[[m[k] for k in common]] for t, m in zip(tr, maps)])
    return {"frames": len(common), "identical": identical, "skew": percentiles(skew(tr)),
            "clock": percentiles(skew(tr, deadlines=True)), "late": percentiles(late)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a 3 s stretch of show per rate")
    ap.add_argument("--robots", type=int, default=10)
    args = ap.parse_args()
    try:
        import cyclonedds  # noqa: F401
    except ImportError:
        print("skipped: the `show` extra (cyclonedds) is not installed")
        return 0
    from showkit import build_plans

    seconds = 3.0 if args.quick else 6.0
    load = os.getloadavg()[0]
    print(f"{args.robots} robots (sim driver, own motor processes), {seconds:g} s of show per rate; "
          f"{os.cpu_count()} cores, load average {load:.1f} at the start")
    with tempfile.TemporaryDirectory(prefix="animotion-show-") as tmp:
        work = Path(tmp)
        pet, band = build_plans(work / "plans")
        domain = 200 + os.getpid() % 30
        for rate in (30.0, 100.0):
            r = run_rate(rate, args.robots, seconds, work, pet, band, domain)
            ms = lambda p: "p50 {:.3f} p99 {:.3f} max {:.3f} ms".format(*(x * 1e3 for x in p))  # noqa: E731
            print(f"{rate:5g} Hz: {r['frames']} common frames, identical frames: {r['identical']}")
            print(f"         skew        {ms(r['skew'])}")
            print(f"         clock skew  {ms(r['clock'])}")
            print(f"         lateness    {ms(r['late'])}  (each robot's send after its own deadline)")
            if not r["identical"]:
                return 1
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
