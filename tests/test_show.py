"""Shows over DDS, end to end on loopback: real conductor and robot processes on
the real CLI (sim driver), an independent ROS 2 reader, kill -9 and restarts.

Every process gets CYCLONEDDS_URI = loopback only, no multicast, and a
ROS_DOMAIN_ID of its test's own, so nothing leaves the machine."""
# no `from __future__ import annotations`: cyclonedds resolves the IDL field types at class creation

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

cyclonedds = pytest.importorskip("cyclonedds", reason="the `show` extra (cyclonedds) is not installed")

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint32  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.qos import Policy, Qos  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from animotion.runtime.engine import Runtime, render  # noqa: E402
from animotion.runtime.plan import Plan  # noqa: E402
from animotion.show.dds import loopback_config  # noqa: E402
from animotion.show.trace import followed, percentiles, read_commands, read_sent, read_trace, sent_path, skew, wire_skew  # noqa: E402

from showkit import animotion, build_plans, following_since, loopback_env, sending_since, stop, trace_rows, wait_for  # noqa: E402

# the in-process participants (the independent reader, the skewed robot) stay on loopback too
os.environ["CYCLONEDDS_URI"] = loopback_config()
DOMAIN = 100 + os.getpid() % 20 * 5  # five domains per test run, apart from other runs (benchmarks: 200-229)
STARTUP = 120.0  # seconds a process may take to come up on a loaded machine


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    return build_plans(tmp_path_factory.mktemp("show"))


# ---------------------------------------------------------------- ROS 2 types, from the .msg files
# builtin_interfaces/msg/Time.msg: int32 sec, uint32 nanosec
# std_msgs/msg/Header.msg: builtin_interfaces/Time stamp, string frame_id
# sensor_msgs/msg/JointState.msg: Header header, string[] name, float64[] position, velocity, effort
# std_msgs/msg/String.msg: string data
# (rmw_cyclonedds names a type <package>::msg::dds_::<Name>_ and a topic /x as rt/x)


@dataclass
class RosTime(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class RosHeader(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: RosTime
    frame_id: str


@dataclass
class RosJointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: RosHeader
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class RosString(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


ROS_DEFAULT = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile,
                  Policy.History.KeepLast(10))


def test_an_independent_ros2_reader_decodes_joint_states_and_a_ros2_string_selects(plans, tmp_path):
    pet_path, _ = plans
    pet = Plan.load(pet_path)
    env = loopback_env(DOMAIN)
    robot = animotion(["run", str(pet_path), "--join", "jr@noshow", "--duration", "150"], env, tmp_path / "jr.log")
    try:
        dp = DomainParticipant(DOMAIN)
        reader = DataReader(dp, Topic(dp, "rt/jr/joint_states", RosJointState), qos=ROS_DEFAULT)
        writer = DataWriter(dp, Topic(dp, "rt/jr/command", RosString), qos=ROS_DEFAULT)
        got: list = []

        def some() -> bool:
            got.extend(s for s in reader.take(64) if isinstance(s, RosJointState))
            return bool(got) or robot.poll() is not None

        wait_for(some, STARTUP, "a JointState sample")
        s = got[-1]
        assert s.name == pet.dof_names and s.header.frame_id == "jr"
        assert abs(s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 - time.time()) < 60
        rest = Runtime(pet, rate=30).step()  # no show yet: the robot idles at rest
        np.testing.assert_allclose(s.position, rest, atol=1e-12)
        assert s.velocity == [] and s.effort == []

        moved = []

        def happy() -> bool:
            writer.write(RosString('{"select": "HAPPY"}'))  # as `ros2 topic pub /jr/command std_msgs/String` would
            moved.extend(x for x in reader.take(64) if isinstance(x, RosJointState)
                         and np.max(np.abs(np.array(x.position) - rest)) > 1e-3)
            return bool(moved) or robot.poll() is not None

        wait_for(happy, 60, "the robot to move after a ROS 2 command", step=0.2)
        assert moved, (tmp_path / "jr.log").read_text()
    finally:
        (code,) = stop([robot])
    out = (tmp_path / "jr.log").read_text()
    assert code == 130 and "wheels stopped" in out and "Traceback" not in out, out


def test_ten_robots_one_show_kill9_restart_and_losing_the_conductor(plans, tmp_path):
    """10 robots (sim driver, 30 Hz) follow one show. Their frames equal the show's
    offline render at every show frame; robot r3 is killed (-9) mid-show and
    restarted: it catches up in phase without replaying the past on its motors;
    then the conductor is killed (-9): every robot goes idle, wheels at 0; and
    when a conductor comes back, they all rejoin."""
    pet_path, band_path = plans
    traces, traces2 = tmp_path / "traces", tmp_path / "traces2"
    traces.mkdir()
    traces2.mkdir()
    env, env2 = loopback_env(DOMAIN + 1, traces), loopback_env(DOMAIN + 1, traces2)
    names = [f"r{i}" for i in range(10)]

    def robot(name: str, e: dict) -> subprocess.Popen:
        return animotion(["run", str(pet_path), "--join", f"{name}@band", "--duration", "300",
                          "--log", str(tmp_path / f"{name}-{e is env2}.sim.csv")], e, tmp_path / f"{name}-{e is env2}.log")

    robots = {n: robot(n, env) for n in names}
    conductor = animotion(["show", str(band_path), "--scene", "band", "--name", "band", "--duration", "300"], env,
                          tmp_path / "conductor.log")
    procs = [conductor, *robots.values()]
    try:
        t0 = time.monotonic()
        wait_for(lambda: all(following_since(traces / f"{n}.csv", t0) for n in names), STARTUP, "every robot to follow")
        wait_for(lambda: any(float(r[1]) > 2.0 and r[4] == "1" for r in trace_rows(traces / "r0.csv")), 60, "show time 2 s")
        # r3, about to be killed, has followed long enough to be compared (a loaded machine joins it late)
        wait_for(lambda: sum(r[4] == "1" for r in trace_rows(traces / "r3.csv")) > 45, 60, "r3 to follow 1.5 s")

        robots["r3"].send_signal(signal.SIGKILL)
        robots["r3"].wait(10)
        restart = time.monotonic()
        robots["r3b"] = robot("r3", env2)
        procs.append(robots["r3b"])
        wait_for(lambda: sending_since(traces2 / "r3.sent.csv", restart), STARTUP, "the restarted robot to rejoin")
        rejoined = min(read_sent(traces2 / "r3.sent.csv").values())  # its motor loop's first show frame
        time.sleep(1.5)

        conductor.send_signal(signal.SIGKILL)
        conductor.wait(10)
        lost = time.monotonic()
        live = [traces / f"{n}.csv" for n in names if n != "r3"] + [traces2 / "r3.csv"]
        wheels = [Plan.load(pet_path).dof_names.index(w) for w in ("LEFTWHEEL", "RIGHTWHEEL")]

        def idle_wheels_zero(path) -> bool:
            rows = [r for r in trace_rows(path) if float(r[2]) > lost and r[4] == "0"]
            return len(rows) > 3 and all(float(rows[-1][5 + w]) == 0.0 for w in wheels)

        wait_for(lambda: all(idle_wheels_zero(p) for p in live), 60, "every robot idle with its wheels at 0")

        # the conductor returns (a new session): every robot rejoins
        back = time.monotonic()
        procs.append(animotion(["show", str(band_path), "--scene", "band", "--name", "band", "--duration", "300"], env,
                               tmp_path / "conductor2.log"))
        wait_for(lambda: all(following_since(p, back) for p in live), STARTUP, "every robot to rejoin the new show")
    finally:
        stop(procs)
    for n, p in robots.items():
        out = (tmp_path / f"{'r3' if n == 'r3b' else n}-{n == 'r3b'}.log").read_text()
        if n != "r3":
            assert p.returncode == 130 and "lost the conductor; idle" in out and "Traceback" not in out, out
            assert out.count("joined at show time") == 2, out

    tr = {n: read_trace(traces / f"{n}.csv") for n in names}
    tr["r3b"] = read_trace(traces2 / "r3.csv")
    last = max(max(followed(t)) for t in tr.values())
    ref = render(Plan.load(band_path), duration=(last + 1) / 30, rate=30, scene="band").values
    for n, t in tr.items():
        m = followed(t)
        frames = sorted(m)
        assert len(frames) > 30, n
        np.testing.assert_array_equal(t.values[[m[k] for k in frames]], ref[frames], err_msg=n)
    # the restarted robot came in at the show frame due then: nothing earlier went to its motors
    r3b = tr["r3b"]
    assert r3b.frame[np.flatnonzero(r3b.following)[0]] > 30 * 2.0  # its first show frame: show time > 2 s
    # in phase: its motor loop sends each show frame within a frame period of r0's (a loose bound for a
    # loaded machine; benchmarks/show.py measures it)
    sent = {n: read_sent(sent_path(traces / f"{n}.csv"), before=lost) for n in names}
    sent["r3b"] = read_sent(traces2 / "r3.sent.csv", before=lost)
    phase = wire_skew([sent["r0"], sent["r3b"]])
    assert len(phase) > 10 and np.median(phase) < 1 / 30
    for n in sent:  # in the first show, each show frame went to the driver once, in order
        rows = np.loadtxt(traces2 / "r3.sent.csv" if n == "r3b" else sent_path(traces / f"{n}.csv"), delimiter=",", ndmin=2)
        assert np.all(np.diff(rows[rows[:, 1] < lost, 0]) > 0), n
    # the killed robot's motor process saw its parent go and stopped the wheels (which had been turning)
    sim = np.loadtxt(tmp_path / "r3-False.sim.csv", delimiter=",", skiprows=1, usecols=[2 + w for w in wheels])
    assert np.max(np.abs(sim)) > 0.05 and np.all(sim[-1] == 0.0)
    # ... and closed its port and exited: a forked motor process holds none of its parent's pipe ends
    assert (tmp_path / "r3-False.sim.csv").read_text().splitlines()[-1].split(",")[1] == "final"

    s = wire_skew([sent[n] for n in names if n != "r3"])
    p50, p99, mx = percentiles(s)
    h50, h99, hmx = percentiles(skew([tr[n] for n in names if n != "r3"], before=lost))
    print(f"\n9 robots, 30 Hz, {len(s)} common frames: skew at the driver p50 {p50 * 1e3:.3f} ms p99 {p99 * 1e3:.3f} ms "
          f"max {mx * 1e3:.3f} ms (hand-over p50 {h50 * 1e3:.3f} p99 {h99 * 1e3:.3f} max {hmx * 1e3:.3f} ms; loaded "
          f"machine, load average {os.getloadavg()[0]:.1f}); r3 rejoined {rejoined - restart:.2f} s after its restart")


def test_a_robot_with_an_offset_and_drifting_clock_keeps_show_time(plans, tmp_path):
    """One robot's local clock runs 300 ppm fast and 1234.5 s ahead (in this process);
    another (a CLI process) has the true clock. Both follow the show: the skewed one
    estimates the offset, computes the show's frames, and sends them in phase."""
    from animotion.runtime.motor.process import MotorProcess
    from animotion.runtime.motor.rig import default_rig
    from animotion.show.robot import ShowRobot

    pet_path, band_path = plans
    pet = Plan.load(pet_path)
    env = loopback_env(DOMAIN + 2, tmp_path)
    plain = animotion(["run", str(pet_path), "--join", "plain@band", "--duration", "300"], env, tmp_path / "plain.log")
    conductor = animotion(["show", str(band_path), "--scene", "band", "--name", "band"], env, tmp_path / "conductor.log")
    t_start = time.monotonic()
    skewed = lambda: time.monotonic() * (1 + 300e-6) + 1234.5  # noqa: E731
    said: list[str] = []
    robot = ShowRobot(pet, "skewed", "band", rate=30, clock=skewed, domain=DOMAIN + 2,
                      trace=str(tmp_path / "skewed.csv"), say=said.append)
    offsets = []

    def ended() -> bool:
        if robot.following and len(offsets) < 10_000:
            offsets.append(robot.sync.offset(robot.clock()) - (time.monotonic() - robot.clock()))
        return robot.ended or time.monotonic() - t_start > 200
    # its motor loop on the show's grid: the robot converts its (skewed) clock's instants to monotonic time
    motor = MotorProcess(default_rig(pet), 30, aligned=True, send_log=str(tmp_path / "skewed.sent.csv"))
    try:
        motor.start()
        robot.run(motor, until=ended)
    finally:
        motor.stop()
        stop([plain, conductor])
    assert robot.ended and any("joined" in m for m in said), said
    # truth: the conductor's clock is this machine's monotonic one
    assert np.median(np.abs(offsets)) < 1e-3, np.median(np.abs(offsets))
    a, b = read_trace(tmp_path / "skewed.csv"), read_trace(tmp_path / "plain.csv")
    ma, mb = followed(a), followed(b)
    ref = render(Plan.load(band_path), duration=(max(max(ma), max(mb)) + 1) / 30, rate=30, scene="band").values
    for trace, m in ((a, ma), (b, mb)):  # the skewed robot and the plain one both play the show's frames
        np.testing.assert_array_equal(trace.values[[m[k] for k in sorted(m)]], ref[sorted(m)])
    phase = wire_skew([read_sent(tmp_path / "skewed.sent.csv"), read_sent(tmp_path / "plain.sent.csv")])
    assert len(phase) > 30 and np.median(phase) < 1 / 30
    p50, p99, mx = percentiles(phase)
    print(f"\nskewed vs true clock: offset error median {np.median(np.abs(offsets)) * 1e6:.0f} µs; skew at the driver "
          f"p50 {p50 * 1e3:.3f} ms p99 {p99 * 1e3:.3f} ms max {mx * 1e3:.3f} ms (loaded machine)")


def test_a_robot_matching_the_clock_gets_a_sample_at_once(plans, monkeypatch):
    """The clock is volatile: a (re)joining robot would wait up to a clock period for its first
    sample. The conductor ticks when a reader matches: with a 4 s period (ticks at 0 and 4 s,
    where it ends), a reader made at 0.5 s gets a sample stamped between them."""
    import threading

    from animotion.show import conductor as conducting
    from animotion.show import dds
    from animotion.show.messages import ShowClock

    monkeypatch.setattr(conducting, "CLOCK_PERIOD", 4.0)
    cond = conducting.Conductor(Plan.load(plans[1]), "band", scene="band", domain=DOMAIN + 4, start_lead=0.0)
    runner = threading.Thread(target=cond.run, kwargs={"duration": 3.9}, daemon=True)
    runner.start()
    bus = dds.Bus(DOMAIN + 4)
    try:
        time.sleep(0.5)  # the tick at the conductor's start is past: a volatile reader never sees it
        made = time.monotonic()
        reader = bus.reader(dds.show_topic("band", "clock"), ShowClock, dds.CLOCK_QOS)
        got: list = []
        wait_for(lambda: got.extend(dds.valid(reader.take(4))) or got, 15, "a clock sample")
        assert got[0].session == cond.session and got[0].commands == cond.seq > 0
        assert made <= got[0].now < cond.epoch + 3.9, (got[0].now - cond.epoch)  # not a regular tick: the join's
    finally:
        runner.join(30)
        bus.close()


def test_a_bad_robot_name_is_an_error_naming_it(plans, tmp_path):
    pet_path, _ = plans
    r = subprocess.run([sys.executable, "-m", "animotion", "run", str(pet_path), "--join", "r-1@band"],
                       capture_output=True, text=True, timeout=120, env=loopback_env(DOMAIN + 3))
    assert r.returncode == 1 and "robot name 'r-1' must be letters, digits and _" in r.stderr, r.stderr


def test_a_live_command_to_the_show_reaches_the_log_and_every_robot_at_its_show_time(plans, tmp_path):
    """A ROS 2 String on /animotion/<show>/command goes through the conductor: logged
    with a show time `lead` ahead, applied by the robot at exactly that time; Ctrl-C
    on the conductor ends the show (130) and the robot goes idle."""
    from animotion.runtime import commands as C
    from animotion.show import dds
    from animotion.show.messages import ShowCommand

    pet_path, _ = plans
    pet = Plan.load(pet_path)
    env = loopback_env(DOMAIN + 3, tmp_path)
    robot = animotion(["run", str(pet_path), "--join", "solo@live", "--duration", "300"], env, tmp_path / "solo.log")
    # a lead well above the default: a loaded machine may take longer than 0.1 s to deliver it
    conductor = animotion(["show", str(pet_path), "--name", "live", "--lead", "0.3"], env, tmp_path / "conductor.log")
    try:
        dp = DomainParticipant(DOMAIN + 3)
        writer = DataWriter(dp, Topic(dp, "rt/animotion/live/command", RosString), qos=ROS_DEFAULT)
        log_r = DataReader(dp, Topic(dp, "rt/animotion/live/commands", ShowCommand), qos=dds.LOG_QOS)
        t0 = time.monotonic()
        wait_for(lambda: following_since(tmp_path / "solo.csv", t0), STARTUP, "the robot to follow")
        wait_for(lambda: writer.get_publication_matched_status().current_count > 0
                 and log_r.get_subscription_matched_status().current_count > 0, 60, "the conductor's topics")
        writer.write(RosString('{"select": "HAPPY"}'))  # once: each write is a command in the log
        logged: list = []

        def in_log() -> bool:
            logged.extend(s for s in log_r.take(16) if isinstance(s, ShowCommand))
            return bool(logged)

        wait_for(in_log, 60, "the command in the show's log")
        (entry,) = logged
        assert (entry.seq, entry.command) == (0, '{"select": "HAPPY"}')
        wait_for(lambda: any(float(r[1]) > entry.time + 1.0 and r[4] == "1" for r in trace_rows(tmp_path / "solo.csv")),
                 60, "a second of the robot after the command")
        conductor.send_signal(signal.SIGINT)
        assert conductor.wait(30) == 130
        wait_for(lambda: "ended; idle" in (tmp_path / "solo.log").read_text(), 30, "the robot to go idle")
    finally:
        stop([robot, conductor])
    ref = Runtime(pet, rate=30)
    ref.command_at(C.Select("HAPPY"), entry.time)
    t = read_trace(tmp_path / "solo.csv")
    m = followed(t)
    frames = sorted(m)
    want = ref.render_frames(max(frames) + 1).values
    np.testing.assert_array_equal(t.values[[m[k] for k in frames]], want[frames], err_msg=(tmp_path / "solo.log").read_text())
    assert frames[-1] / 30 > entry.time + 1.0 and not np.allclose(want[frames[0]], want[frames[-1]])


def test_live_commands_at_the_default_lead_act_at_one_show_instant_on_every_robot(plans, tmp_path):
    """Three robots follow a live-only show at the default lead (50 ms). Every robot logs
    every command with the same show time; a robot that got each in time (margin >= 0)
    sends exactly the frames of the reference (the log applied at those times); one that got
    one late says so and counts it (it is applied from its show time on: the frames it had
    already sent went without it)."""
    from animotion.show import LEAD, dds
    from animotion.show.log import from_json

    pet_path, _ = plans
    pet = Plan.load(pet_path)
    env = loopback_env(DOMAIN + 4, tmp_path)
    names = ["a0", "a1", "a2"]
    robots = [animotion(["run", str(pet_path), "--join", f"{n}@cmds", "--duration", "300"], env, tmp_path / f"{n}.log")
              for n in names]
    conductor = animotion(["show", str(pet_path), "--name", "cmds"], env, tmp_path / "conductor.log")
    sent = ['{"select": "HAPPY"}', '{"look": [0.2, 0.8]}', '{"select": "SAD", "level": 0.7}', '{"look": [0.9, 0.1]}']
    try:
        dp = DomainParticipant(DOMAIN + 4)
        writer = DataWriter(dp, Topic(dp, dds.show_topic("cmds", "command"), RosString), qos=ROS_DEFAULT)
        t0 = time.monotonic()
        wait_for(lambda: all(sending_since(tmp_path / f"{n}.sent.csv", t0) for n in names), STARTUP, "every robot to follow")
        wait_for(lambda: writer.get_publication_matched_status().current_count > 0, 60, "the conductor's command topic")
        for text in sent:
            writer.write(RosString(text))
            time.sleep(0.4)
        time.sleep(1.0)
        conductor.send_signal(signal.SIGINT)
        assert conductor.wait(30) == 130
        wait_for(lambda: all("ended; idle" in (tmp_path / f"{n}.log").read_text() for n in names), 30, "every robot idle")
    finally:
        stop([*robots, conductor])
    logs = {n: read_commands(tmp_path / f"{n}.commands.csv") for n in names}
    for n, rows in logs.items():
        assert rows[:, 0].tolist() == [0, 1, 2, 3], n  # every command, in order
        np.testing.assert_array_equal(rows[:, 1], logs["a0"][:, 1])  # at one show time on every robot
    ref = Runtime(pet, rate=30)
    for text, t in zip(sent, logs["a0"][:, 1]):
        ref.command_at(from_json(text, pet), t)
    margins = np.concatenate([rows[:, 2] for rows in logs.values()])
    values = {}
    for n in names:
        out = (tmp_path / f"{n}.log").read_text()
        late = int(np.sum(logs[n][:, 2] <= 0))
        assert f"late show commands {late}," in out and out.count("after its show time; applied from") == late, out
        if late:
            continue
        t = read_trace(tmp_path / f"{n}.csv")
        m = followed(t)
        frames = sorted(m)
        assert frames[-1] / 30 > logs[n][-1, 1]  # past the last command
        values[n] = dict(zip(frames, t.values[[m[k] for k in frames]]))
        # the reference knows every command from the start; a robot learns each ~lead before it acts,
        # and the runtime's rebuild spread over those frames agrees with the up-front one to rounding
        want = ref.render_frames(frames[-1] + 1).values
        np.testing.assert_allclose(t.values[[m[k] for k in frames]], want[frames], rtol=0, atol=1e-6, err_msg=n)
    # robots that took every command at the same point of their frame (the same margins: polls on one
    # grid) send bitwise identical frames
    for a in values:
        for b in values:
            if a < b and np.array_equal(logs[a][:, 2], logs[b][:, 2]):
                common = sorted(set(values[a]) & set(values[b]))
                assert len(common) > 30
                np.testing.assert_array_equal([values[a][k] for k in common], [values[b][k] for k in common])
    print(f"\nlead {LEAD * 1e3:.0f} ms: arrival margins min {margins.min() * 1e3:.1f} ms p50 "
          f"{np.median(margins) * 1e3:.1f} ms; late {int(np.sum(margins < 0))} of {len(margins)}")


def test_ctrl_c_on_a_conductor_answering_pings_never_crashes_it(plans, tmp_path):
    """The conductor answers clock pings on a DDS thread (a listener calling into Python).
    Stopped by Ctrl-C while robots ping it, it used to die of SIGSEGV now and then (2 in 15
    on a loaded machine): the listener fired while the interpreter tore its objects down.
    Now the bus removes its listeners first (dds.Bus.close): every stop is a clean 130."""
    pet_path, _ = plans
    env = loopback_env(DOMAIN + 3, tmp_path)
    robot = animotion(["run", str(pet_path), "--join", "pinger@stress", "--duration", "300"], env, tmp_path / "pinger.log")
    codes = []
    try:
        for k in range(8):
            log = tmp_path / f"conductor{k}.log"
            conductor = animotion(["show", str(pet_path), "--name", "stress"], env, log)
            try:
                wait_for(lambda: "conducting" in log.read_text(), STARTUP, "the conductor to start")
                time.sleep(1.5)  # the robot pings it meanwhile
            finally:
                conductor.send_signal(signal.SIGINT)
                codes.append(conductor.wait(30))
    finally:
        stop([robot])
    assert codes == [130] * 8, codes


def _niceness(pid: int) -> dict[int, int]:
    """Each thread's niceness (Linux: /proc/PID/task/TID/stat, field 19)."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                out[int(tid)] = int(f.read().rsplit(")", 1)[1].split()[16])
        except (OSError, IndexError):  # ended meanwhile
            pass
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread niceness in /proc is Linux's")
def test_after_its_first_show_frame_a_joined_robot_runs_at_its_own_niceness(plans, tmp_path):
    """A joiner hurries (a lower niceness where permitted) from its CLI's first line to its first
    show frame; the DDS threads it started meanwhile inherited it. After that frame every thread of
    the robot is back where it started (its motor process runs SCHED_FIFO where permitted)."""
    pet_path, band_path = plans
    env = loopback_env(DOMAIN + 4, tmp_path)
    base = os.getpriority(os.PRIO_PROCESS, 0)
    robot = animotion(["run", str(pet_path), "--join", "r0@nice", "--duration", "300"], env, tmp_path / "r0.log")
    conductor = animotion(["show", str(band_path), "--scene", "band", "--name", "nice", "--duration", "300"], env,
                          tmp_path / "conductor.log")
    try:
        hurried = []

        def followed() -> bool:
            if robot.poll() is None:
                hurried.append(min(_niceness(robot.pid).values(), default=base))
            return following_since(tmp_path / "r0.csv", 0.0)

        wait_for(followed, STARTUP, "the robot to follow", step=0.02)
        time.sleep(0.5)  # it has sent show frames since
        after = _niceness(robot.pid)
    finally:
        stop([conductor, robot])
    assert len(after) > 3  # the main thread and DDS's
    assert set(after.values()) == {base}, after
    if min(hurried) == base:
        pytest.skip("lowering the niceness is not permitted here (no CAP_SYS_NICE, RLIMIT_NICE)")
    assert min(hurried) == base - 5  # it did hurry before
