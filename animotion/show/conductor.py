"""The conductor: publishes the show clock, answers clock pings, and keeps the
command log (the scene's events, then live commands stamped `lead` seconds
ahead so every robot applies them at the same show time)."""
from __future__ import annotations

import random
import sys
import time
from typing import Callable

from animotion.diagnostics import CommandError
from animotion.runtime.engine import Runtime
from animotion.runtime.plan import Plan

from . import LEAD, dds, log  # LEAD: a live command's lead (robot.py says what it must cover)
from .messages import ENDED, PLAYING, ClockPing, ClockPong, Prepacked, ShowClock, ShowCommand, String

CLOCK_PERIOD = 0.1  # seconds between show clock samples
MAX_PREPACKED = 256  # robots whose pongs are prepacked
START_LEAD = 1.0  # seconds from start-up to show time 0: robots already waiting sync their clocks


class Conductor:
    def __init__(self, plan: Plan, show: str, *, scene: str | None = None, lead: float = LEAD,
                 start_lead: float = START_LEAD, clock: Callable[[], float] = time.monotonic,
                 domain: int | None = None, warn: Callable[[str], None] = print):
        self.plan, self.show, self.lead, self.clock, self.warn = plan, dds.check_name(show, "show name"), lead, clock, warn
        self.session = random.getrandbits(63) or 1
        self.scene = scene
        # a runtime of its own (stepped at the clock rate) validates live commands and tells when the scene is done
        self.runtime = Runtime(plan, rate=1.0 / CLOCK_PERIOD, scene=scene)
        self.bus = dds.Bus(domain)
        self.clock_w = self.bus.writer(dds.show_topic(show, "clock"), ShowClock, dds.CLOCK_QOS)
        self._clock_readers = 0  # robots matched to the clock at the last look (see `_reader_joined`)
        self.log_w = self.bus.writer(dds.show_topic(show, "commands"), ShowCommand, dds.LOG_QOS)
        self.pong_w = self.bus.writer(dds.show_topic(show, "pong"), ClockPong, dds.SYNC_QOS)
        # pings are answered on arrival, on the DDS thread: t2 and t3 then bracket only the reply.
        # Each robot's pongs are prepacked (messages.Prepacked): 10 robots ping 100 times a second
        self._pongs: dict[str, Prepacked] = {}
        self.ping_r = self.bus.reader(dds.show_topic(show, "ping"), ClockPing, dds.SYNC_QOS, on_data=self._answer)
        self.live_r = self.bus.reader(dds.show_topic(show, "command"), String, dds.ROS_QOS)
        self.seq = 0
        self.epoch = self.clock() + start_lead
        for t, cmd in log.scene_commands(plan, scene) if scene else []:
            self.publish(t, log.to_json(cmd))

    def show_time(self) -> float:
        return self.clock() - self.epoch

    def publish(self, t: float, text: str) -> int:
        """Append one command (JSON) acting at show time `t` to the log; returns its seq."""
        seq = self.seq
        self.log_w.write(ShowCommand(self.session, seq, float(t), text))
        self.seq += 1
        return seq

    def command(self, text: str) -> int | None:
        """A live command (JSON): checked against the show's plan, stamped now + lead."""
        t = max(0.0, self.show_time()) + self.lead
        try:
            self.runtime.command_at(log.from_json(text, self.plan), t)
        except CommandError as e:
            self.warn(f"rejected live command {text}: {e}")
            return None
        return self.publish(t, text)

    def _answer(self, reader) -> None:
        t2 = self.clock()
        for p in dds.valid(reader.take(64)):
            packed = self._pongs.get(p.robot)
            if packed is None:
                if len(self._pongs) >= MAX_PREPACKED:  # anyone may ping: a bounded table, then the slow way
                    self.pong_w.write(ClockPong(p.robot, p.seq, p.t1, t2, self.clock()))
                    continue
                packed = self._pongs[p.robot] = Prepacked(
                    lambda seq, t1, t2, t3, robot=p.robot: ClockPong(robot, seq, t1, t2, t3), ["I", "d", "d", "d"])
            packed.write(self.pong_w, p.seq, p.t1, t2, self.clock())

    def poll(self) -> None:
        """Take live commands."""
        for s in dds.valid(self.live_r.take(64)):
            self.command(s.data)

    def tick(self, state: int = PLAYING) -> None:
        self.clock_w.write(ShowClock(self.session, self.epoch, self.clock(), state, self.seq))

    def _reader_joined(self) -> bool:
        """A robot matched the clock since the last look: the clock is volatile, so it would
        otherwise wait for the next tick (up to CLOCK_PERIOD) to see the show at all."""
        n = self.clock_w.get_publication_matched_status().current_count
        joined, self._clock_readers = n > self._clock_readers, n
        return joined

    def run(self, *, duration: float | None = None, each_second: Callable[[], None] | None = None) -> None:
        """Conduct until the scene is done (or `duration` s of show time); Ctrl-C raises KeyboardInterrupt."""
        next_tick = self.clock()
        next_report = 1.0
        # pings are stamped on the DDS thread: let it have the GIL soon (default 5 ms)
        switch, _ = sys.getswitchinterval(), sys.setswitchinterval(0.0005)
        try:
            while True:
                self.poll()
                now = self.clock()
                if self._reader_joined():  # a (re)joining robot's first sample now, out of the cadence
                    self.tick()
                if now >= next_tick:
                    self.tick()
                    next_tick = max(next_tick + CLOCK_PERIOD, now)
                    st = self.show_time()
                    while self.runtime.time + self.runtime.period <= st:
                        self.runtime.step()
                    if each_second is not None and st >= next_report:
                        next_report += 1.0
                        each_second()
                    if (duration is not None and st >= duration) or (duration is None and self.scene and self.runtime.done):
                        break
                time.sleep(0.002)
        finally:
            sys.setswitchinterval(switch)
            self.finish()

    def finish(self) -> None:
        """Tell the robots the show is over (they go idle), a few times for the late."""
        for _ in range(3):
            self.tick(ENDED)
            time.sleep(0.02)
        self.bus.close()
