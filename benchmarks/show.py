"""Show benchmark: robots following one show over DDS — skew, rejoin, command lead.

    python benchmarks/show.py            # 10 robots, 30 and 100 Hz, a 6 s stretch of show each
    python benchmarks/show.py --quick    # a 3 s stretch each
    python benchmarks/show.py --robots 3 # a quieter setting
    python benchmarks/show.py --loops 10 # only 10 aligned motor loops (no DDS): prepared ahead vs not, same run

Each robot is a real `animotion run pet.plan --join rN@band` process with its own
sim motor process; the conductor a real `animotion show`. DDS stays on loopback
(no multicast) in a domain of its own. Per rate:

* skew (goal <= 1 ms): for each show frame every robot sent, the spread of the
  times their motor loops sent it to the driver (each loop logs `tag,monotonic`:
  ANIMOTION_SHOW_TRACE, <robot>.sent.csv). On one machine all processes read the
  same monotonic clock, so this is the real spread at the wire. Beside it: the
  hand-over skew (when the robots' frame loops handed the frame to their motor
  processes) and the robots' lateness at hand-over.
* frames: robots sharing a plan and seed must send identical frames.
* live commands (goal: applied by every robot at the same show instant, lead
  50 ms): a few commands sent to /animotion/band/command during the stretch;
  each robot logs how far ahead of its show time each arrived (<robot>.commands.csv);
  a late one (negative margin) is counted: it is applied from its show time on,
  the frames already sent went without it (and the frames then differ).
* rejoin (goal <= 1 s): robot r1 is killed (-9) after the stretch and restarted;
  the time from its exec to its motor loop's first show frame, and that frame's
  skew against r0's.
"""
from __future__ import annotations

import argparse
import compileall
import json
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

REJOIN_WAIT = 30.0  # seconds the restarted robot has to rejoin (the conductor plays on that long at least)
COMMANDS = [{"look": [0.2, 0.7]}, {"select": "SAD", "level": 0.6}, {"look": [0.8, 0.3]}, {"release": "SAD"},
            {"look": [0.5, 0.5]}]


def run_rate(rate: float, robots: int, seconds: float, work: Path, pet: Path, band: Path, domain: int) -> dict:
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from animotion.show import dds
    from animotion.show.messages import String
    from animotion.show.trace import followed, join_path, percentiles, read_commands, read_join, read_sent, read_trace, sent_path, skew, wire_skew

    from showkit import animotion, loopback_env, sending_since, stop, wait_for

    traces, traces2 = work / f"traces-{rate:g}", work / f"traces-{rate:g}-restart"
    traces.mkdir()
    traces2.mkdir()
    env = loopback_env(domain, traces)
    names = [f"r{i}" for i in range(robots)]
    procs = [animotion(["run", str(pet), "--join", f"{n}@band", "--rate", f"{rate:g}", "--duration", "600"], env,
                       work / f"{n}-{rate:g}.log") for n in names]
    dp = DomainParticipant(domain)
    live = DataWriter(dp, Topic(dp, dds.show_topic("band", "command"), String), qos=dds.ROS_QOS)
    t0 = time.monotonic()
    rejoin = phase = float("nan")
    steps: dict[str, float] = {}
    try:
        # every robot up (idle) before the show starts, so all follow from show time 0
        wait_for(lambda: all((traces / f"{n}.csv").exists() for n in names), 180, "the robots to start")
        conductor = animotion(["show", str(band), "--scene", "band", "--name", "band", "--start", "1",
                               "--duration", f"{seconds + REJOIN_WAIT + 10:g}"], env, work / f"conductor-{rate:g}.log")
        procs.append(conductor)
        wait_for(lambda: all(sending_since(Path(sent_path(traces / f"{n}.csv")), t0) for n in names), 120,
                 "every robot to follow")
        followed_at = time.monotonic()
        wait_for(lambda: live.get_publication_matched_status().current_count > 0, 60, "the conductor's command topic")
        for cmd in COMMANDS:  # spread over the stretch
            time.sleep(seconds / (len(COMMANDS) + 1))
            live.write(String(json.dumps(cmd)))
        time.sleep(seconds / (len(COMMANDS) + 1))
        killed = time.monotonic()
        procs[1].send_signal(signal.SIGKILL)
        procs[1].wait(10)
        time.sleep(1.0)  # the show goes on without it
        exec_at = time.monotonic()
        env2 = loopback_env(domain, traces2)
        procs.append(animotion(["run", str(pet), "--join", "r1@band", "--rate", f"{rate:g}", "--duration", "600"], env2,
                               work / f"r1-restart-{rate:g}.log"))
        sent2 = Path(sent_path(traces2 / "r1.csv"))
        try:  # on an overloaded machine a restart can take longer than the show has left: say so, keep the rest
            wait_for(lambda: sending_since(sent2, exec_at), REJOIN_WAIT, "r1 to rejoin")
        except TimeoutError:
            rejoin = float("inf")
        else:
            time.sleep(1.0)
            first = read_sent(sent2)
            k1 = min(first)
            rejoin = first[k1] - exec_at
            ref0 = read_sent(sent_path(traces / "r0.csv"), after=exec_at)
            phase = abs(first[k1] - ref0[k1]) if k1 in ref0 else float("nan")
            marks = Path(join_path(traces2 / "r1.csv"))
            if marks.exists():  # where its time went: each step of its start, from the exec
                steps = {k: t - exec_at for k, t in read_join(marks).items()}
                steps["driver"] = rejoin
    finally:
        stop(procs)
    tr = [read_trace(traces / f"{n}.csv") for n in names]
    maps = [followed(t, before=killed) for t in tr]
    common = sorted(set.intersection(*(set(m) for m in maps)))
    vals = [t.values[[m[k] for k in common]] for t, m in zip(tr, maps)]
    identical = all(np.array_equal(vals[0], v) for v in vals[1:])
    late = np.concatenate([t.late[[m[k] for k in common]] for t, m in zip(tr, maps)])
    wire = wire_skew([read_sent(sent_path(traces / f"{n}.csv"), before=killed) for n in names])
    # entries taken while following: the live commands (the scene's came in the log before each joined)
    live_margins = np.concatenate([read_commands(traces / f"{n}.commands.csv")[:, 2] for n in names if n != "r1"])
    return {"frames": len(common), "identical": identical, "wire": percentiles(wire), "wire_n": len(wire),
            "handover": percentiles(skew(tr, before=killed)), "late": percentiles(late),
            "commands": len(live_margins), "late_commands": int(np.sum(live_margins <= 0)),
            "margin_min": float(live_margins.min()) if len(live_margins) else float("nan"),
            "margin_p50": float(np.median(live_margins)) if len(live_margins) else float("nan"),
            "rejoin": rejoin, "rejoin_phase": phase, "rejoin_steps": steps, "since_follow": followed_at - t0}


def join_steps(steps: dict[str, float]) -> str:
    """`name time (+ since the step before)` for each milestone of a restarted robot's start."""
    out, last = [], 0.0
    for name, t in steps.items():
        out.append(f"{name} {t:.3f} (+{(t - last) * 1e3:.0f} ms)")
        last = t
    return ", ".join(out) or "none written"


def motor_loops(n: int, rate: float, seconds: float, work: Path, prepare: bool) -> dict:
    """n aligned motor processes (sim driver) on one grid, fed by this process as a show robot
    feeds its own (FEED periods ahead): the spread of their writes, without DDS or frame loops."""
    from animotion.runtime.motor.process import MotorProcess
    from animotion.runtime.motor.rig import default_rig
    from animotion.show.robot import FEED
    from animotion.show.trace import percentiles, read_sent, wire_skew

    from emulators.plans import pet_plan

    rig = default_rig(pet_plan())
    rest = np.array([d.rest for d in rig.dofs])
    logs = [work / f"loop{i}-{rate:g}-{int(prepare)}.sent.csv" for i in range(n)]
    motors = [MotorProcess(rig, rate, aligned=True, send_log=str(p), start_method="fork", prepare=prepare).start() for p in logs]
    period = 1.0 / rate
    grid = time.monotonic() + 0.5
    cpu0 = [_cpu(m.proc.pid) for m in motors]
    for k in range(int(seconds * rate)):
        while (rem := grid + (k - FEED) * period - time.monotonic()) > 0:
            time.sleep(rem)
        frame = rest + 0.1 * np.sin(0.1 * k)
        for m in motors:
            m.align(grid)
            m.send(frame, float(k))
    cpu = [_cpu(m.proc.pid) - c for m, c in zip(motors, cpu0)]
    for m in motors:
        m.stop()
    sent = [read_sent(p) for p in logs]
    after = np.concatenate([[t - (grid + k * period) for k, t in s.items()] for s in sent])
    return {"skew": percentiles(wire_skew(sent)), "after": percentiles(after), "cpu": float(np.mean(cpu)) / (seconds + 0.5)}


def _cpu(pid: int) -> float:
    """CPU seconds a process has used (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main_loops(n: int, rates: list[float], seconds: float) -> int:
    print(f"{n} aligned motor loops (sim driver) on one grid, no DDS; {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f} at the start; baseline: the same loops doing all their work at the instant")
    ms = lambda p: "p50 {:.3f} p99 {:.3f} max {:.3f} ms".format(*(x * 1e3 for x in p))  # noqa: E731
    with tempfile.TemporaryDirectory(prefix="animotion-loops-") as tmp:
        for rate in rates:
            runs = {False: [], True: []}
            for prepare in (False, True, False, True):  # taking turns: the machine's load drifts
                runs[prepare].append(motor_loops(n, rate, seconds, Path(tmp), prepare))
            for prepare in (False, True):
                r = runs[prepare]
                best = min(r, key=lambda x: x["skew"][0])
                each = ", ".join(f"{x['skew'][0] * 1e3:.3f}" for x in r)
                label = "prepared ahead" if prepare else "baseline"
                print(f"{rate:5g} Hz {label:14s}  skew {ms(best['skew'])} (p50 of the {len(r)} runs: {each} ms; goal p50 <= 1 ms);"
                      f" write after its instant p50 {best['after'][0] * 1e3:.3f} ms; CPU {np.mean([x['cpu'] for x in r]) * 100:.1f} % a loop")
            b, a = (min(x["skew"][0] for x in runs[p]) for p in (False, True))
            print(f"         skew p50 prepared / baseline: {a / b:.2f}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a 3 s stretch of show per rate")
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--rates", default="30,100", help="comma-separated frame rates")
    ap.add_argument("--keep", metavar="DIR", help="work in DIR and keep the logs and traces (default: a temporary one)")
    ap.add_argument("--loops", type=int, metavar="N", help="only N aligned motor loops on one grid (no DDS): prepared vs at the instant")
    args = ap.parse_args()
    if args.loops:
        return main_loops(args.loops, [float(r) for r in args.rates.split(",")], 3.0 if args.quick else 5.0)
    try:
        import cyclonedds  # noqa: F401
    except ImportError:
        print("skipped: the `show` extra (cyclonedds) is not installed")
        return 0
    from animotion.show import LEAD
    from animotion.show.dds import loopback_config
    from animotion.show.robot import FEED

    from showkit import build_plans

    os.environ["CYCLONEDDS_URI"] = loopback_config()  # this process's own participant (the live commands) too
    # robots start from bytecode, as an installed package's do: under PYTHONDONTWRITEBYTECODE (set here
    # in CI) each would compile the project's sources at every start (~0.1 s of CPU quiet, part of a rejoin)
    for folder in ("animotion", "dsl", "compiler", "runtime", "grammar", "library", "codegen"):
        compileall.compile_dir(ROOT / folder, quiet=1)
    seconds = 3.0 if args.quick else 6.0
    print(f"{args.robots} robots (sim driver, own motor processes), {seconds:g} s of show per rate; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
    ok = True
    with tempfile.TemporaryDirectory(prefix="animotion-show-") as tmp:
        work = Path(args.keep or tmp)
        pet, band = build_plans(work / "plans")
        domain = 200 + os.getpid() % 30
        for rate in (float(r) for r in args.rates.split(",")):
            r = run_rate(rate, args.robots, seconds, work, pet, band, domain)
            ms = lambda p: "p50 {:.3f} p99 {:.3f} max {:.3f} ms".format(*(x * 1e3 for x in p))  # noqa: E731
            print(f"{rate:5g} Hz: {r['frames']} common frames, identical frames: {r['identical']} (goal: True)")
            print(f"         skew at the driver  {ms(r['wire'])}  (goal p50 <= 1 ms; {r['wire_n']} frames)")
            print(f"         hand-over skew      {ms(r['handover'])}  (frame loops, {1e3 / rate * FEED:.1f} ms ahead)")
            print(f"         hand-over lateness  {ms(r['late'])}")
            print(f"         live commands {r['commands']} (robot x command), late {r['late_commands']} (goal 0) "
                  f"with lead {LEAD * 1e3:.0f} ms: arrival margin min {r['margin_min'] * 1e3:.1f} ms, "
                  f"p50 {r['margin_p50'] * 1e3:.1f} ms")
            if np.isfinite(r["rejoin"]):
                print(f"         rejoin after kill -9   {r['rejoin']:.3f} s from exec to its first show frame at the driver"
                      f" (goal <= 1 s); that frame's skew vs r0 {r['rejoin_phase'] * 1e3:.3f} ms")
                print("         rejoin's steps (s from exec): " + join_steps(r["rejoin_steps"]))
            else:
                print(f"         rejoin after kill -9   none within {REJOIN_WAIT:g} s (goal <= 1 s)")
            ok = ok and r["identical"]
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
