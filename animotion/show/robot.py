"""A robot in a show: its own plan, rig and motor process; the conductor's
clock and command log; its frames computed here (lockstep).

Frame k of a show is due at show time k / rate, i.e. at the local time where
the conductor's clock (estimated by `ClockSync`) reads epoch + k / rate. A
robot joining late (or restarted) waits for the whole log (every seq below the
count the clock announces), applies it to a fresh Runtime and steps it, without
sending, up to the frame due now: it comes in in phase and its motors never
replay the past. A robot that loses the conductor (liveliness lost, or no clock
sample for `dds.LEASE` s, or the show ended) goes idle on its own timeline: all
behaviours released, the robot's `idle` behaviour selected (rest pose where it
names none) and the drive inputs stopped, so the wheels come to 0; its motor process keeps its own watchdog throughout.
"""
from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import Callable, TextIO

import numpy as np

from animotion.diagnostics import DriverError
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime, seen_from
from animotion.runtime.motor.process import PREPARE
from animotion.runtime.plan import Plan

from . import dds, log
from .clocksync import ClockSync
from .messages import ENDED, ClockPing, ClockPong, Header, JointState, Prepacked, ShowClock, ShowCommand, String, Time, ros_time
from .trace import commands_path, join_path

SPIN = 0.0003  # seconds before a deadline at which sleeping stops and polling starts
# periods before its instant a frame is computed and handed to an aligned motor process: a quarter period
# before that process prepares it (PREPARE), which then only writes it at the instant
FEED = PREPARE + 0.25
PING_FAST, PING_SLOW = 0.05, 0.1  # seconds between clock pings until the window is half full / after
PING_BURST = 3  # pings at once until the clock estimate is ready (3 samples): joining waits for it
PING_RETRY = 0.02  # seconds between those bursts (one may reach a conductor that has not matched its writer yet)
LIVELINESS_RECHECK = 0.1  # seconds: the longest the conductor's liveliness goes unasked (its listener aside)
JOINT_STATE_RATE = 50.0  # most JointState samples per second (every n-th frame above it)
# seconds behind the show's present (as the last clock sample puts it) a joiner's runtime is caught up to
# while its clock sync is not ready yet (`_prepare_join`): no command can come for a time before that
AHEAD_MARGIN = 0.1
AHEAD_STEP = 0.25  # seconds it falls behind before it is caught up again (the join steps the rest)


def _in_time(rt: Runtime, entries: list[tuple[float, str]]) -> bool:
    """Whether log entries (show time, JSON) all act at or after `rt`'s next frame: no frame it
    computed went without them (a prepared join's runtime takes them as a fresh one would)."""
    return all(seen_from(t, rt.rate) >= rt.frame for t, _ in entries)


class ShowRobot:
    def __init__(self, plan: Plan, name: str, show: str, *, rate: float = 30.0, seed: int = 0,
                 filter: str | None = None, clock: Callable[[], float] = time.monotonic, domain: int | None = None,
                 trace: str | None = None, say: Callable[[str], None] = print, marks: dict[str, float] | None = None):
        # monotonic time of each step of the start (`mark`), written beside a trace at the first show frame
        self.marks: dict[str, float] = dict(marks or {})
        self._join_trace = join_path(trace) if trace else None
        self.plan, self.rate, self.seed, self.filter = plan, float(rate), seed, filter
        self.motor = None
        self.name, self.show = dds.check_name(name, "robot name"), dds.check_name(show, "show name")
        self.clock, self.say = clock, say
        self.period = 1.0 / self.rate
        self.sync = ClockSync()
        self.session: int | None = None
        self.epoch = 0.0
        self.logs: dict[int, dict[int, tuple[float, str]]] = {}  # session -> seq -> (show time, JSON)
        self.announced = 0  # commands the conductor says it has published
        self.late_commands = 0  # log entries that arrived after frames at or past their show time were computed
        self.ended = False
        self.following = False
        self.last_clock = -math.inf  # local time of the last clock sample
        self._conductor_at = (0.0, -math.inf)  # (the conductor's clock in the last sample, local time it was taken)
        # the runtime a join will take over, built while discovery goes on and prepared (caught up most
        # of the way) while the clock sync gets ready: (session -- None: not taken for one yet --,
        # runtime, the log entries applied to it: seq 0..n-1), or None
        self._joining: tuple[int | None, Runtime, int] | None = None
        self.next_ping, self.ping_seq = -math.inf, 0
        bus = self.bus = dds.Bus(domain)
        # the clock writer's liveliness: asked of DDS when it changed (its listener says so) or every
        # LIVELINESS_RECHECK s, not at every frame (a status call per frame, 10 robots on 2 cores)
        self._liveliness_changed, self._liveliness_at, self._alive_writers = True, -math.inf, 0
        self.clock_r = bus.reader(dds.show_topic(show, "clock"), ShowClock, dds.CLOCK_QOS,
                                  on_liveliness=self._liveliness)
        self.log_r = bus.reader(dds.show_topic(show, "commands"), ShowCommand, dds.LOG_QOS)
        self._pongs: deque[tuple[float, float, float, float]] = deque(maxlen=256)  # filled on the DDS thread
        self.pong_r = bus.reader(dds.show_topic(show, "pong"), ClockPong, dds.SYNC_QOS, on_data=self._pong)
        self.ping_w = bus.writer(dds.show_topic(show, "ping"), ClockPing, dds.SYNC_QOS)
        self.ros_r = bus.reader(dds.robot_topic(name, "command"), String, dds.ROS_QOS)
        self.joints_w = bus.writer(dds.robot_topic(name, "joint_states"), JointState, dds.ROS_QOS)
        self.joints_every = max(1, int(round(self.rate / JOINT_STATE_RATE)))
        # written every frame or few: serialized once, then only their numbers packed (messages.Prepacked)
        names, n = list(plan.dof_names), len(plan.dof_names)
        self._joints = Prepacked(lambda sec, ns, pos: JointState(Header(Time(sec, ns), self.name), names, list(pos), [], []),
                                 ["i", "I", f"{n}d"])
        self._ping = Prepacked(lambda seq, t1: ClockPing(self.name, seq, t1), ["I", "d"])
        self.runtime = self._fresh()
        self.base = 0.0  # local time of this runtime's time 0
        self._send_from = -math.inf  # local time before which no frame is handed over (a join's re-phasing)
        self._trace: TextIO | None = open(trace, "w", buffering=1 << 16, encoding="utf-8") if trace else None
        if self._trace:
            self._trace.write("frame,show_time,monotonic,late,following," + ",".join(plan.dof_names) + "\n")
        # each log entry taken while following: how far ahead of its show time it came (<= 0: late)
        self._cmd_trace: TextIO | None = open(commands_path(trace), "w", buffering=1, encoding="utf-8") if trace else None
        if self._cmd_trace:
            self._cmd_trace.write("seq,show_time,margin\n")
        self.mark("dds")  # the participant, its readers and writers

    def mark(self, name: str) -> None:
        """The first time the start reached `name` (the join trace: where a rejoin's time goes)."""
        self.marks.setdefault(name, time.monotonic())

    def _write_marks(self) -> None:
        if self._join_trace and self.marks:
            with open(self._join_trace, "w", encoding="utf-8") as f:
                f.write("milestone,monotonic\n" + "".join(f"{k},{v:.6f}\n" for k, v in self.marks.items()))
            self._join_trace = None  # once: the first show frame's

    def _fresh(self) -> Runtime:
        return Runtime(self.plan, rate=self.rate, seed=self.seed, filter=self.filter)

    # ------------------------------------------------------------ DDS in
    def poll(self, now: float) -> None:
        for s in dds.valid(self.clock_r.take(16)):
            if s.session != self.session:
                if self.following:  # a new conductor before the old one was missed: its log is not ours
                    self.following = False
                    self.idle()
                self.session, self.epoch, self.ended = s.session, s.epoch, False
                self.sync.reset()  # a new conductor may run on another clock
                self.logs = {s.session: self.logs.get(s.session, {})}
                self.say(f"show {self.show}: conductor session {s.session:x}")
                self.mark("conductor")
                self.next_ping = -math.inf  # a burst of pings (below): a (re)joiner syncs in one frame, not three
            self.announced, self.ended, self.last_clock = int(s.commands), s.state == ENDED, now
            self._conductor_at = (s.now, now)
        for c in dds.valid(self.log_r.take(256)):
            entry = self.logs.setdefault(c.session, {})
            if c.seq not in entry:
                entry[c.seq] = (c.time, c.command)
                if self.following and c.session == self.session:
                    # frames up to runtime.time are computed (and may be out): a command for an earlier
                    # show time still goes in at its time (so the state after it matches the other
                    # robots'), but the frames between its time and now went out without it: counted, said
                    margin = c.time - self.runtime.time  # runtime.time: the last computed frame's
                    if self._cmd_trace:
                        self._cmd_trace.write(f"{c.seq},{c.time:.6f},{margin:.6f}\n")
                    if margin <= 0:
                        self.late_commands += 1
                        self.say(f"show {self.show}: command {c.seq} came {-margin * 1e3:.0f} ms after its show time;"
                                 " applied from its show time on, the frames already sent went without it"
                                 " (a longer `animotion show --lead` avoids that)")
                    log.apply(self.runtime, [(c.time, c.command)], self.say)
        while self._pongs:
            self.sync.add(*self._pongs.popleft())
            if self.sync.ready:
                self.mark("synced")
        for s in dds.valid(self.ros_r.take(16)):
            log.apply(self.runtime, [(self.runtime.time, s.data)], self.say)
        if now >= self.next_ping and (self.sync.ready or self._can_sync()):
            for _ in range(1 if self.sync.ready else PING_BURST):
                self._ping.write(self.ping_w, self.ping_seq, self.clock())
                self.ping_seq += 1
            self.next_ping = now + (PING_RETRY if not self.sync.ready else
                                    PING_SLOW if len(self.sync.samples) >= self.sync.samples.maxlen // 2 else PING_FAST)

    def _can_sync(self) -> bool:
        """Whether a ping can reach a conductor yet: the ping writer matches a reader. Pings are best
        effort: a burst sent before is lost, and then a joiner waited for the next one (PING_FAST);
        discovery is still matching them as the first clock sample comes. (Not the pong reader's
        match as well: it may come later than the conductor's answer needs it, by a burst's wait.)"""
        return self.ping_w.get_publication_matched_status().current_count > 0

    def _pong(self, reader) -> None:
        t4 = self.clock()  # on arrival: the frame loop's polling must not count as delay
        for p in dds.valid(reader.take(64)):
            if p.robot == self.name:
                self._pongs.append((p.t1, p.t2, p.t3, t4))

    def _liveliness(self) -> None:
        self._liveliness_changed = True  # on the DDS thread: conductor_alive asks for the count

    def writers_alive(self, now: float) -> int:
        """The clock writers alive (a conductor's liveliness), as DDS last reported it."""
        if self._liveliness_changed or now - self._liveliness_at >= LIVELINESS_RECHECK:
            self._liveliness_changed, self._liveliness_at = False, now  # cleared first: a change after it asks again
            self._alive_writers = self.clock_r.get_liveliness_changed_status().alive_count
        return self._alive_writers

    def conductor_alive(self, now: float) -> bool:
        return (self.session is not None and not self.ended and now - self.last_clock < dds.LEASE
                and self.writers_alive(now) > 0)

    # ------------------------------------------------------------ joining and leaving
    def update(self, now: float) -> None:
        alive = self.conductor_alive(now)
        if self.following and not alive:
            self.following = False
            self.idle()
            self.say(f"show {self.show}: {'ended' if self.ended else 'lost the conductor'}; idle")
        elif not self.following and alive:
            entries = self.logs.get(self.session, {})
            # until the show starts, frames go on as they were
            started = self.sync.ready and now - self.sync.to_local(self.epoch, now) >= -self.period
            if started and all(seq in entries for seq in range(self.announced)):
                self.join(entries)
            else:
                self._prepare_join(now)
        elif not self.following and self._joining is None:  # no conductor yet: a fresh runtime, while discovery goes on
            self._joining = (None, self._fresh(), 0)
        if self.following:
            self.base = self.sync.to_local(self.epoch, now)

    def _prepare_join(self, now: float) -> None:
        """While the clock sync gets ready (a ping's round trip, discovery still matching), the join's
        work that needs no sync: a fresh runtime, the log applied as it comes (in seq order), and, once
        the log is whole, caught up to AHEAD_MARGIN s before the show time the last clock sample gives
        (a bound from below: the sample's transit only makes it earlier). No command can act before
        that: a live one acts `lead` s after its arrival at the conductor, the scene's are all in the
        log. All of it in one call where it can (the pongs of the burst sent as the conductor was seen
        are on their way meanwhile); no more work in one frame than a join does at once."""
        entries = self.logs.get(self.session, {})
        rt, n = self._prepared()
        if n in entries:  # the entries since the last call
            upto = n
            while upto in entries:
                upto += 1
            if not _in_time(rt, [entries[k] for k in range(n, upto)]):  # delayed beyond margin and lead
                rt, n = self._fresh(), 0
            log.apply(rt, [entries[k] for k in range(n, upto)], self.say)
            self._joining, n = (self.session, rt, upto), upto
        if n < self.announced:
            return  # the log is not whole yet
        conductor, local = self._conductor_at
        frame = int(math.floor((conductor + (now - local) - self.epoch - AHEAD_MARGIN) * self.rate))
        if frame - rt.frame >= max(2.0, AHEAD_STEP * self.rate):  # not at every frame: it would step a second runtime
            rt.catch_up(frame)
            self.mark("ahead")

    def _prepared(self) -> tuple[Runtime, int]:
        """The runtime prepared for this session's join and how many log entries it has (seq 0..n-1):
        one built ahead for no session yet is taken, one for another session replaced."""
        j = self._joining
        if j is None or j[0] not in (None, self.session):
            j = (self.session, self._fresh(), 0)
        self._joining = (self.session, j[1], j[2])
        return j[1], j[2]

    def _joined_runtime(self, entries: dict[int, tuple[float, str]]) -> Runtime:
        """The runtime prepared for this session with the rest of the log applied; a fresh one with the
        whole log where an entry it lacks acts before its time (a command delayed longer than the
        margin and the lead: applied in order, as every robot does)."""
        rt, n = self._prepared()
        self._joining = None
        rest = [entries[k] for k in sorted(entries) if k >= n]
        if _in_time(rt, rest):
            log.apply(rt, rest, self.say)
            return rt
        rt = self._fresh()
        log.apply(rt, [entries[k] for k in sorted(entries)], self.say)
        return rt

    def join(self, entries: dict[int, tuple[float, str]]) -> None:
        self.mark("log")  # every entry the clock announced is in
        self.runtime = self._joined_runtime(entries)
        self.mark("applied")
        self.following = True
        now = self.clock()
        self.base = self.sync.to_local(self.epoch, now)
        if self.motor is not None and self.motor.aligned:
            # the motor loop moves to the show's grid when it next wakes to prepare; if it has already
            # woken for a deadline on the old grid, frames handed over before that deadline would go out
            # at the old instants: none is handed over until then (MotorProcess.on_grid_from)
            mono = time.monotonic()
            self.motor.align(self.base + (mono - now))
            self._send_from = now + (self.motor.on_grid_from(mono) - mono)
        self.say(f"show {self.show}: joined at show time {self.clock() - self.base:.3f} s"
                 f" (clock offset {self.sync.offset(self.clock()):+.6f} s, round trip {self.sync.delay * 1e3:.2f} ms)")

    def idle(self) -> None:
        """The robot's own idle behaviour (rest where it names none), wheels stopping, from the last frame on."""
        self.runtime.command(C.Reset())
        if set(C.MOBILITY) <= set(self.plan.input_names):
            self.runtime.command(C.Stop())

    # ------------------------------------------------------------ the loop
    def warm_up(self, busy: Callable[[], bool], step: float = 0.01) -> None:
        """Keep discovering, pinging and reading the log while `busy()` (the motor process starting),
        and prepare a join (`_prepare_join`; it joins in `run`, with the motor up)."""
        switch, _ = sys.getswitchinterval(), sys.setswitchinterval(0.0005)  # as in `run`: pongs stamped on arrival
        try:
            while busy():
                now = self.clock()
                self.poll(now)
                if not self.following and self.conductor_alive(now):
                    self._prepare_join(now)
                time.sleep(step)
        finally:
            sys.setswitchinterval(switch)

    def _sleep_until(self, target: float, spin: bool = True) -> None:
        while (rem := target - self.clock()) > 0:
            if not spin:
                time.sleep(rem)
                continue
            # the last SPIN s polls the clock; sleep(0) still lets the DDS thread stamp a pong
            time.sleep(rem - SPIN if rem > SPIN else 0)

    def run(self, motor, duration: float | None = None, until: Callable[[], bool] | None = None,
            following: Callable[[], None] | None = None, heap=None) -> bool:
        """Feed the (started) motor process, following the show, until `duration` seconds
        have passed, `until()` is true, or Ctrl-C (returns True). However it ends, the
        motor process is stopped (wheels to 0). `following()` is called once, when the first
        show frame has been handed over (or the loop ends). `heap` (a `realtime.LiveHeap`):
        started after that (or at the first frame sent, without `following`), its
        collections run at the end of a frame's work, and it is stopped on the way out."""
        self.motor = motor
        # a pong is stamped on arrival by the DDS thread: let it have the GIL soon (default 5 ms)
        switch, _ = sys.getswitchinterval(), sys.setswitchinterval(0.0005)
        start = self.clock()
        self.base = start
        interrupted = False
        next_report = start + 1.0
        frames = 0
        # an aligned motor loop sends frame k at its instant base + k / rate (show time k / rate): the
        # frame is handed over `feed` s before; an unaligned one takes the newest frame at its own ticks
        feed = FEED * self.period if motor.aligned else 0.0
        try:
            while (duration is None or self.clock() - start < duration) and not (until is not None and until()):
                # the log is read just before each frame is computed: a command for show time t is in
                # time if it arrives `feed` (plus the compute) before the frame instant at or after t
                self._sleep_until(self.base + self.runtime.frame * self.period - feed, spin=not motor.aligned)
                now = self.clock()
                self.poll(now)
                self.update(now)  # may join (a new runtime) or move `base` (the clock estimate)
                rt = self.runtime
                due = int(math.floor((now - self.base) * self.rate))  # the last frame whose instant is past
                t_work = time.perf_counter()
                rt.catch_up(due + 1)  # behind (joining, or a stall): step, don't send, keep the phase
                if self.following:
                    self.mark("caught_up")
                frame = rt.step()
                k = rt.frame - 1
                instant = self.base + k * self.period
                if instant - feed < self._send_from:  # just joined: the motor loop is not on the show's grid yet
                    continue
                if motor.aligned:  # its grid on the show's instants (in monotonic time: the motor's clock)
                    motor.align(instant + (time.monotonic() - self.clock()))
                self.motor.send(frame, float(k) if self.following else -1.0)  # tag: the show frame (send log)
                if self.following and following is not None:
                    following()  # e.g. the start-up's priority put back (animotion/cli/run.py)
                    following = None
                if heap is not None and following is None and not heap.started:
                    heap.start(collect=False)  # from now on no collection inside a frame's work
                if self.following and self._join_trace:
                    self.mark("handed_over")
                    self._write_marks()
                frames += 1
                if self._trace:
                    sent, late = time.monotonic(), self.clock() - (instant - feed)
                    self._trace.write(f"{k},{rt.time:.6f},{sent:.6f},{late:.6f},{int(self.following)},"
                                      + ",".join(repr(float(v)) for v in frame) + "\n")
                if rt.frame % self.joints_every == 0:
                    self.publish_joints(frame)
                rt.prime()  # the next step's work (a block, a rebuild) now, not in its hand-over window
                if heap is not None:
                    heap.idle(time.perf_counter() - t_work)
                if now >= next_report:
                    next_report += 1.0
                    self.report()
                    if self._trace:
                        self._trace.flush()  # once a second: a watcher sees it follow without a write per frame
        except KeyboardInterrupt:
            interrupted = True
            self.say("interrupted: stopping the wheels")
        finally:
            if following is not None:
                following()
            if heap is not None:
                heap.stop()
            sys.setswitchinterval(switch)
            self.bus.close()  # no DDS callbacks into a process winding down
            self.motor.stop()
            for msg in self.motor.events():
                self.say(f"motor: {msg}")
            for f in (self._trace, self._cmd_trace):
                if f:
                    f.close()
        st = self.motor.stats()
        self.say(f"done: {frames} frames sent, {st.frame} motor frames, NaN replacements {st.nan}, "
                 f"late show commands {self.late_commands}, wheels stopped")
        return interrupted

    def publish_joints(self, frame: np.ndarray) -> None:
        """sensor_msgs/JointState: positions are the DOF targets, normalized as in the plan."""
        stamp = ros_time(time.time())
        self._joints.write(self.joints_w, stamp.sec, stamp.nanosec, np.asarray(frame, dtype=np.float64).tolist())

    def report(self) -> None:
        for msg in self.motor.events():
            self.say(f"motor: {msg}")
        state = "following" if self.following else "idle"
        late = f"  late commands {self.late_commands}" if self.late_commands else ""
        self.say(f"{self.name} {state} t={self.runtime.time:.2f} s  " + self.motor.stats().line() + late)
        if not self.motor.alive:
            raise DriverError("the motor process ended unexpectedly")

