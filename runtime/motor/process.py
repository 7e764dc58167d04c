"""The motor process: the paper's dedicated Motor Control process.

Synthesis runs in the parent, the motor loop in a child (``multiprocessing``).
Frames cross in a shared-memory slot guarded by a sequence counter (a seqlock:
the writer makes the counter odd, writes, makes it even; a reader retries a
torn read), so the child always takes the newest frame and never waits for
one. Commands (kill, reset, resume, stop) go down a pipe; events (errors, port
lost, device silent) come back up another as atomic records on a non-blocking
write end (events.py): a parent that drains slowly, or is stopped, costs
dropped events (counted in the stats), never a late frame. Loop statistics sit
in a second shared array the parent reads whenever it likes.

Nothing in the loop waits on anything but its own deadline: frames are read
from the slot, commands polled, replies read without waiting, serial writes
are non-blocking (reconnect.Port), and events are dropped rather than queued
without bound.

The child keeps its rate on its own deadlines. Its watchdog trips when no
fresh frame has arrived for `watchdog` seconds (default 100 ms) or when the
parent's end of the command pipe closes (the synthesis process died): relative
DOFs ramp to 0 within their acceleration limit, absolute DOFs hold. If the
parent is gone, the child stops the wheels, sends its final frame and exits.
However the loop ends, the last command a relative DOF receives is 0.

Those decisions (watchdog, commands, stop policy, faults from the devices'
read-backs) are made by loop.MotorLoop, a pure state machine tested without a
process; this module only carries them out (`_loop`, `_apply`). What the
devices report is shared like the statistics (health.py, `health()`).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import select
import signal
import time
from dataclasses import dataclass

import numpy as np

from animotion.diagnostics import DriverError

from ..realtime import keep_heap, resume_collection
from .clock import FixedRateClock, use_realtime
from .drivers.base import WHEEL_STATES, WHEELS_NONE
from .events import EventReader, EventWriter
from .health import HealthBoard, MotorHealth
from .layer import KILLED, MotorLayer, Prepared
from .loop import STOP_TIMEOUT, Actions, Command, Mode, MotorLoop
from .rig import Rig

STAT_FIELDS = ("frame", "t", "p50", "p99", "max", "overruns", "nan", "mode", "port_up", "reconnects",
               "silent", "dropped", "device_errors", "frame_age", "alive", "events_dropped", "wheels",
               "reads_asked", "reads_answered", "reads_missed", "faults")


class FrameSlot:
    """One frame in shared memory behind a sequence counter (a seqlock), with a
    tag the writer may give it (a show's frame number; NaN: none), read with it."""

    def __init__(self, n: int, ctx=None, raw=None):
        self.n = n
        self.raw = raw if raw is not None else (ctx or mp).RawArray("d", n + 2)
        self.view = np.frombuffer(self.raw, dtype=np.float64)
        self.tag = float("nan")  # the tag of the frame `read` last returned

    def write(self, frame: np.ndarray, tag: float = float("nan")) -> None:
        v = self.view
        seq = v[0]
        v[0] = seq + 1  # odd: writing
        v[1:-1] = frame
        v[-1] = tag
        v[0] = seq + 2

    def read(self, last_seq: float) -> tuple[float, np.ndarray | None]:
        v = self.view
        for _ in range(100):
            s1 = v[0]
            if s1 == last_seq:
                return s1, None
            if int(s1) % 2:
                continue
            data = v[1:].copy()
            if v[0] == s1:
                self.tag = float(data[-1])
                return s1, data[:-1]
        return last_seq, None


@dataclass
class MotorStats:
    frame: int
    t: float
    p50: float
    p99: float
    max: float
    overruns: int
    nan: int
    mode: str
    port_up: bool
    reconnects: int
    silent: bool
    dropped: int
    device_errors: int
    frame_age: float
    alive: bool
    events_dropped: int = 0  # events the parent was too slow to take
    wheels: str = WHEELS_NONE  # what the last command sent to the wheels was (drivers.base.WHEELS_*)
    reads_asked: int = 0  # servo read-backs requested (closed loop; faults.py)
    reads_answered: int = 0
    reads_missed: int = 0  # overdue replies (never waited for)
    faults: int = 0  # DOFs a fault holds right now

    def line(self) -> str:
        port = "ok" if self.port_up else "DOWN"
        return (f"t {self.t:7.2f} s  frame {self.frame:6d}  late p50 {self.p50 * 1e3:.2f} ms p99 {self.p99 * 1e3:.2f} ms"
                f" max {self.max * 1e3:.2f} ms  overruns {self.overruns}  nan {self.nan}  watchdog {self.mode}"
                f"  port {port}{' (device silent)' if self.silent else ''}"
                + (f"  reconnects {self.reconnects}" if self.reconnects else "")
                + (f"  events dropped {self.events_dropped}" if self.events_dropped else "")
                + (f"  readback {self.reads_answered}/{self.reads_asked} ({self.reads_missed} missed)"
                   if self.reads_asked else "")
                + (f"  FAULTS {self.faults}" if self.faults else ""))


def _realtime_start(event) -> None:
    """The motor loop's scheduling: SCHED_FIFO where permitted; where not, say so once."""
    keep_heap()  # no page faults from memory freed and taken again inside a period
    sched = use_realtime()
    if not sched.realtime:
        event(sched.note)


def _motor_main(rig: Rig, rate: float, slot_raw, stats_raw, cmd_conn, evt_conn, watchdog: float, spin: float,
                driver_kw: dict, health_raw=None, grid_raw=None, send_log: str | None = None,
                parent_fds: tuple = (), prepare: bool = True) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it asks us to stop
    resume_collection()  # forked from a start that deferred it: collected again, its parent's objects aside
    for fd in parent_fds:  # forked: the parent's pipe ends came along; held here, its death would go unseen
        os.close(fd)
    from .drivers import make_driver

    events = EventWriter(evt_conn.fileno())  # evt_conn stays referenced: it owns the fd

    def event(msg: str) -> None:
        events.put("event", msg)

    slot = FrameSlot(len(rig.dofs), raw=slot_raw)
    stats = np.frombuffer(stats_raw, dtype=np.float64)
    board = HealthBoard(rig, health_raw)
    try:
        driver = make_driver(rig, rate, on_event=event, **driver_kw)
        driver.open()
        layer = MotorLayer(rig, rate, driver)
    except Exception as e:  # a port that will not open, a rig the driver refuses: one clear line, no traceback
        events.put("error", str(e) if isinstance(e, DriverError) else f"{rig.driver}: {type(e).__name__}: {e}")
        return
    positions = getattr(driver, "positions", None)
    if positions is not None:  # the start pose the device reported seeds the slew limiter
        layer.start_from(layer.cal.to_normalized(positions))
    events.put("ready")
    _realtime_start(event)
    try:
        _loop(layer, driver, rate, slot, stats, cmd_conn, events, watchdog, spin, board, grid_raw, send_log, prepare)
    except Exception as e:  # a bug of ours; the finally in _loop has already stopped the wheels
        events.put("event", f"motor loop failed: {type(e).__name__}: {e}")
    finally:
        stats[STAT_FIELDS.index("events_dropped")] = events.dropped
        stats[STAT_FIELDS.index("alive")] = 0.0
        events.put("exit")


def _commands(cmd_conn, alive: bool, ready=None) -> tuple[list[Command], bool]:
    """The parent's commands since the last frame; a closed pipe means it is gone. `ready()`: whether
    the pipe has something (or closed) -- `cmd_conn.poll` where not given, which builds a selector per call."""
    out: list[Command] = []
    ready = ready or cmd_conn.poll
    try:
        while alive and ready():
            out.append(Command.parse(cmd_conn.recv()))  # tiny sends, hence atomic: never a partial message
    except (EOFError, OSError):
        alive = False
    return out, alive


def _apply(acts: Actions, layer: MotorLayer, driver, events: EventWriter) -> None:
    """Carry out one tick's decisions on the layer and the driver."""
    for mode in acts.transitions:
        layer.set_mode(mode)
    for msg in acts.events:
        events.put("event", msg)
    if acts.clear_faults:
        released = [int(d) for d in np.flatnonzero(layer.held)]
        layer.clear_faults()
        if released:
            driver.torque_on(released)
    for fault in acts.faults:
        if fault.action == "torque_off":
            driver.torque_off([fault.dof])
        layer.hold_fault(fault.dof, fault.present)


SEND_LOG_FLUSH = 0.05  # seconds between flushes of a send log (measurement only)
PREPARE = 0.5  # aligned: periods before its instant a frame is prepared (its frame loop hands it over before that)


def prepare_ahead(rate: float) -> float:
    """Seconds before its instant an aligned loop prepares a frame. Mid-period: every motor
    loop on the machine prepares well before the instant they all write at (10 of them on
    2 cores, ~0.5 ms each under load), and apart from it (where each write only waits for
    the writes, not for the other loops' work)."""
    return PREPARE / rate


class _Cycle:
    """One frame period's plumbing around MotorLoop and MotorLayer: read what came (the
    devices' replies, the parent's commands, the slot), decide (tick), carry it out, prepare
    the frame; `recheck` at its instant redoes that if anything came since; `write` sends."""

    def __init__(self, layer: MotorLayer, driver, slot: FrameSlot, cmd_conn, events: EventWriter,
                 machine: MotorLoop, board: "HealthBoard"):
        self.layer, self.driver, self.slot, self.cmd_conn, self.events = layer, driver, slot, cmd_conn, events
        self.machine, self.board = machine, board
        self.seq = 0.0
        self._pipe = select.poll()  # one poll(2) on the command pipe (Connection.poll builds a selector per call)
        self._pipe.register(cmd_conn.fileno(), select.POLLIN)
        self._pipe_ready = lambda: bool(self._pipe.poll(0))  # POLLIN, or POLLHUP: the parent is gone
        self.samples: list = []  # read-backs since the last housekeeping (the health board's)
        self.age = 0.0

    def _nothing_new(self, now: float) -> bool:
        """Nothing a tick at `now` would act on: no reply, no command (nor the pipe closing), no
        frame, no watchdog deadline passed. Cheap, for the instant (the work is done beforehand)."""
        self.driver.poll()
        return (not self.driver.samples and self.slot.view[0] == self.seq and not self._pipe.poll(0)
                and self.machine.quiet(now))

    def _take(self, now: float) -> tuple[Actions, np.ndarray | None]:
        self.driver.poll()  # replies that have arrived, never waited for
        samples = self.driver.readback()
        self.samples += samples
        commands, alive = _commands(self.cmd_conn, self.machine.parent_alive, self._pipe_ready)
        self.seq, frame = self.slot.read(self.seq)
        acts = self.machine.tick(now, commands, frame is not None, parent_alive=alive, samples=samples)
        self.age = acts.age
        return acts, frame

    def _prepare(self, t: float, acts: Actions, frame: np.ndarray | None) -> Prepared:
        _apply(acts, self.layer, self.driver, self.events)
        return self.layer.prepare(t, frame)

    def prepare(self, now: float, t: float) -> Prepared | None:
        """Take what came and prepare the frame for nominal time `t`; None: leave the loop now."""
        acts, frame = self._take(now)
        return None if acts.exit_now else self._prepare(t, acts, frame)

    def recheck(self, now: float, t: float, p: Prepared) -> Prepared | None:
        """At the instant: a command, a fault, the watchdog, a newer frame or a skipped deadline
        since `p` was prepared wins -- `p` is withdrawn and the frame prepared again from the state
        before it, as an unprepared loop would have done at this instant. None: leave now."""
        if t == p.t and self._nothing_new(now):
            return p
        acts, frame = self._take(now)
        if acts.exit_now:
            self.layer.withdraw(p)
            return None
        if frame is None and t == p.t and not (acts.transitions or acts.events or acts.faults or acts.clear_faults):
            return p
        self.layer.withdraw(p)
        return self._prepare(t, acts, frame if frame is not None else p.frame)

    def write(self, p: Prepared) -> None:
        try:
            self.layer.write(p)
        except DriverError as e:
            self.events.put("event", str(e))

    def housekeeping(self, stats: np.ndarray, clock: FixedRateClock, t: float) -> None:
        """Between frames: a port that came back, the health board, the stats."""
        if self.driver.tick():
            self.layer.reconnected()  # ramp from where the device was left, not from where we got to
        self.board.update(self.samples, self.machine.faults, self.driver.health())
        self.samples = []
        _publish(stats, clock, t, self.layer, self.driver, self.age, self.events, self.board)


def _loop(layer: MotorLayer, driver, rate: float, slot: FrameSlot, stats: np.ndarray, cmd_conn,
          events: EventWriter, watchdog: float, spin: float, board: "HealthBoard | None" = None,
          grid_raw=None, send_log: str | None = None, prepare: bool = True) -> None:
    """Plumbing only: the clock, the pipe, the slot and the driver's I/O around MotorLoop's decisions.

    Aligned (a show: every robot's loop writes at the same instants, 10 of them on 2 cores),
    a frame is prepared `prepare_ahead` before its instant and the loop does only the write at
    the instant (a re-check first: what came since wins), then sleeps: the other loops write
    theirs without waiting for this one's housekeeping. Unaligned, all of it runs at the deadline."""
    # with a grid (MotorProcess.align), deadlines sit on the parent's frame instants: time.monotonic's clock
    clock = FixedRateClock(rate, spin=spin, clock=time.monotonic if grid_raw is not None else time.perf_counter)
    grid = np.frombuffer(grid_raw, dtype=np.float64) if grid_raw is not None else None
    ahead = prepare_ahead(rate) if grid is not None and prepare else 0.0
    # others follow it (a benchmark, a test): flushed every SEND_LOG_FLUSH s, not a write(2) per frame
    sent = open(send_log, "w", encoding="utf-8") if send_log else None
    flushed = -np.inf
    machine = MotorLoop(layer.rig, watchdog, time.monotonic())
    cycle = _Cycle(layer, driver, slot, cmd_conn, events, machine, board or HealthBoard(layer.rig, None))
    clock.start()
    t = 0.0
    written: tuple[float, float] | None = None  # (tag, monotonic) of the last tagged frame sent, not yet logged

    def log_written() -> None:
        nonlocal written, flushed
        if sent is not None and written is not None:
            sent.write(f"{written[0]:.0f},{written[1]:.6f}\n")  # when the tagged frame went to the driver
            if written[1] - flushed >= SEND_LOG_FLUSH:
                sent.flush()
                flushed = written[1]
        written = None

    try:
        while True:
            if grid is not None and np.isfinite(g := float(grid[0])):
                clock.align(g)
            if ahead:
                grid[1] = deadline = clock.upcoming()  # the parent reads it: this grid holds until then (on_grid_from)
                clock.sleep_until(deadline - ahead)
                log_written()
                if machine.finished(time.monotonic(), stopped(layer, machine)):
                    break
                if np.isfinite(g := float(grid[0])):
                    clock.align(g)  # the latest estimate (the frame loop's hand-over)
                cycle.housekeeping(stats, clock, t)
                p = cycle.prepare(time.monotonic(), clock.k * clock.period)
                if p is None:
                    break
                t = clock.wait()
                p = cycle.recheck(time.monotonic(), t, p)
            else:
                if grid is not None:
                    grid[1] = clock.upcoming()
                t = clock.wait()
                p = cycle.prepare(time.monotonic(), t)
            if p is None:
                break
            cycle.write(p)
            if p.frame is not None and slot.tag >= 0:  # NaN compares false: untagged
                written = (slot.tag, time.monotonic())
            if not ahead:  # aligned, the rest waits until the other loops have written this instant's frames
                log_written()
                cycle.housekeeping(stats, clock, t)
                if machine.finished(time.monotonic(), stopped(layer, machine)):
                    break
    finally:
        if sent is not None:
            log_written()
            sent.close()
        final = layer.dev if layer.dev is not None else driver.neutral
        try:
            driver.close(final if layer.mode != KILLED else None)
        except Exception as e:  # the port may be gone; nothing more to do
            events.put("event", f"closing {driver.name}: {e}")
        stats[STAT_FIELDS.index("wheels")] = WHEEL_STATES.index(driver.wheel_state())


def stopped(layer: MotorLayer, machine: MotorLoop) -> bool:
    """`layer.wheels_stopped()` where `machine.finished` reads it (stopping), not every frame."""
    return machine.mode == Mode.STOPPING and layer.wheels_stopped()


def _publish(stats: np.ndarray, clock: FixedRateClock, t: float, layer: MotorLayer, driver, age: float,
             events: EventWriter, board: "HealthBoard") -> None:
    st = clock.stats()
    port = driver.port
    rb = driver.health()
    stats[:] = (st.frames, t, st.p50, st.p99, st.max, st.overruns, layer.nan_count, Mode(layer.mode).code,
                float(driver.port_up), port.reconnects if port else 0, float(driver.silent),
                port.dropped_writes if port else 0, driver.device_errors, age, 1.0, events.dropped,
                WHEEL_STATES.index(driver.wheel_state()), rb.asked, rb.answered, rb.missed,
                int(layer.held.sum()))


def _mode_name(code: float) -> str:
    mode = Mode.from_code(int(code))
    return mode.value if mode is not None else "?"


class MotorProcess:
    """Parent-side handle: start the motor loop, feed it frames, command it, read its stats."""

    def __init__(self, rig: Rig, rate: float, *, watchdog: float | None = None, start_method: str = "spawn",
                 spin: float = 0.0002, driver_kw: dict | None = None, aligned: bool = False,
                 send_log: str | None = None, prepare: bool = True):
        """`aligned`: the loop's deadlines follow `align()` (a show's frame instants);
        `send_log`: a CSV path where the loop writes ``tag,monotonic`` for each fresh
        frame sent with a tag >= 0 (measurement); `prepare` (aligned): each frame is
        prepared half a period before its instant and only written at it (False: all
        of it at the instant, as an unaligned loop does; benchmarks/show.py --loops)."""
        self.rig = rig
        self.rate = float(rate)
        self.watchdog = float(watchdog if watchdog is not None else rig.watchdog)
        self.ctx = mp.get_context(start_method)
        self.slot = FrameSlot(len(rig.dofs), self.ctx)
        self.stats_raw = self.ctx.RawArray("d", len(STAT_FIELDS))
        self.stats_view = np.frombuffer(self.stats_raw, dtype=np.float64)
        self.health_raw = HealthBoard.shared(rig, self.ctx)
        self._health: HealthBoard | None = None
        self.spin = spin
        self.driver_kw = driver_kw or {}
        self.aligned = aligned
        self.prepare = prepare  # aligned: frames prepared ahead of their instants (False: at them; a benchmark's baseline)
        # [the grid instant the parent asks for, the next deadline the loop is heading for (the child's)]
        self.grid_raw = self.ctx.RawArray("d", [float("nan"), float("nan")]) if aligned else None
        self.send_log = send_log
        self.proc = None
        self._events: list[str] = []
        self.exited = False

    def start(self, timeout: float = 15.0) -> "MotorProcess":
        """Start the motor process and wait until its driver is open and its loop runs
        (DriverError if it fails or does not say so within `timeout` s)."""
        return self.launch().wait_ready(timeout)

    def launch(self) -> "MotorProcess":
        """Start the motor process without waiting for it (then `wait_ready()`): a show robot
        forks it before any thread exists and starts DDS while the child opens its driver."""
        cmd_r, self._cmd = self.ctx.Pipe(duplex=False)
        self._evt, evt_w = self.ctx.Pipe(duplex=False)
        forked = self.ctx.get_start_method() == "fork"
        self.proc = self.ctx.Process(
            target=_motor_main, name="animotion-motor", daemon=True,
            args=(self.rig, self.rate, self.slot.raw, self.stats_raw, cmd_r, evt_w, self.watchdog, self.spin, self.driver_kw,
                  self.health_raw, self.grid_raw, self.send_log,
                  (self._cmd.fileno(), self._evt.fileno()) if forked else (), self.prepare))
        self.proc.start()
        cmd_r.close()
        evt_w.close()
        self._reader = EventReader(self._evt.fileno())
        return self

    def wait_ready(self, timeout: float = 15.0) -> "MotorProcess":
        """Wait for a launched motor process to say it is ready (DriverError otherwise)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._reader.wait(0.05):
                for kind, msg in self._reader.read():
                    if kind == "ready":
                        return self
                    if kind == "error":
                        self.proc.join(2)
                        raise DriverError(msg)
                    if msg:
                        self._events.append(msg)
                if self._reader.eof:
                    break
            elif not self.proc.is_alive():
                break
        self.terminate()
        raise DriverError(f"motor process did not start ({self.rig.driver} on {self.rig.port or 'no port'})")

    # ------------------------------------------------------------ talking to it
    def send(self, frame: np.ndarray, tag: float = float("nan")) -> None:
        self.slot.write(np.asarray(frame, dtype=np.float64), tag)

    def align(self, instant: float) -> None:
        """(aligned=True) Put the loop's deadlines on ``instant + n / rate``, instant on
        time.monotonic's clock: frames then go out at those instants. A move of the grid
        within 5 % of a period is taken at once, a larger one delays the next frame (clock.py)."""
        if not self.aligned:
            raise ValueError("align() needs MotorProcess(aligned=True)")
        self.grid_raw[0] = float(instant)  # one aligned double: the child reads it whole

    def on_grid_from(self, asked: float) -> float:
        """(aligned=True) After an `align` at monotonic time `asked` that moved the grid by more than
        the loop follows at once (a join): the monotonic time from which a frame handed over goes out
        at the new grid's instants. The loop reads the grid when it wakes to prepare a frame (or, not
        preparing, after each write) and keeps the deadline it then took until it has written: asked
        before that wake-up, at once; after it, once that deadline has passed (not a whole period)."""
        deadline = float(self.grid_raw[1])
        if not np.isfinite(deadline):
            return asked + 1.0 / self.rate  # the loop has not said yet: a whole period, as it might be
        slack = 0.1 / self.rate  # the deadline may follow the old grid's small moves (clock.ALIGN_SLEW) when it wakes
        wakes = deadline - prepare_ahead(self.rate) if self.prepare else -np.inf
        return asked if asked < wakes - slack else max(asked, deadline + slack)

    def command(self, cmd: "str | Command") -> None:
        cmd = Command.parse(cmd)  # ValueError names the known ones
        try:
            self._cmd.send(cmd.value)
        except (OSError, BrokenPipeError):
            pass

    def events(self) -> list[str]:
        out, self._events = self._events, []
        reader = getattr(self, "_reader", None)
        if reader is None:
            return out
        for kind, msg in reader.read():
            if kind == "exit":
                self.exited = True
            elif msg:
                out.append(msg)
        self.exited = self.exited or reader.eof
        return out

    def stats(self) -> MotorStats:
        v = self.stats_view.copy()
        d = dict(zip(STAT_FIELDS, v))
        return MotorStats(frame=int(d["frame"]), t=d["t"], p50=d["p50"], p99=d["p99"], max=d["max"],
                          overruns=int(d["overruns"]), nan=int(d["nan"]), mode=_mode_name(d["mode"]),
                          port_up=bool(d["port_up"]), reconnects=int(d["reconnects"]), silent=bool(d["silent"]),
                          dropped=int(d["dropped"]), device_errors=int(d["device_errors"]), frame_age=d["frame_age"],
                          alive=bool(d["alive"]), events_dropped=int(d["events_dropped"]),
                          wheels=WHEEL_STATES[int(d["wheels"])], reads_asked=int(d["reads_asked"]),
                          reads_answered=int(d["reads_answered"]), reads_missed=int(d["reads_missed"]),
                          faults=int(d["faults"]))

    def health(self) -> MotorHealth:
        """What the devices last reported, per DOF (present position, temperature, load,
        following error, faults) and the read-back counters; for live views."""
        if self._health is None:  # the parent's view of the shared board, made once
            self._health = HealthBoard(self.rig, self.health_raw)
        return self._health.read()

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.is_alive()

    def stop(self, timeout: float = STOP_TIMEOUT + 2.0) -> None:
        """Graceful: wheels ramp to 0 within their limits, final frame, port closed."""
        if self.proc is None:
            return
        if self.proc.is_alive():
            self.command("stop")
            self.proc.join(timeout)
        self.terminate()

    def terminate(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(2)
        for c in (getattr(self, "_cmd", None), getattr(self, "_evt", None)):
            if c is not None:
                try:
                    c.close()
                except OSError:
                    pass

    def __enter__(self) -> "MotorProcess":
        return self.start() if self.proc is None else self

    def __exit__(self, *exc) -> None:
        self.stop()
