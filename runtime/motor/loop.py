"""The motor loop's decisions as a pure state machine (no process, no clock, no I/O).

`MotorLoop.tick(now, commands, fresh, ...)` takes what one frame period brought
(the parent's commands, whether a fresh frame arrived, whether the parent is
still there, the devices' read-backs) and returns `Actions`: the mode
transitions to apply in order, the events to report, the DOFs a fault newly
holds or releases, and whether to leave the loop before stepping. After the
layer has stepped, `finished(now, wheels_stopped)` says whether the loop ends.
process.py's wrapper only does the plumbing around it (pipe, slot, clock,
driver I/O); tests/test_motor_loop.py drives every transition without one.

Modes and commands are one registry each: the `Mode` and `Command` enums and
their tables (`MODES`, `COMMANDS`), which the layer, the stats and the parent
side all read.

Watchdog transitions::

    run      --no fresh frame for `watchdog` s-->  watchdog   (event)
    watchdog --a fresh frame------------------->  run        (event)
    any but killed --parent gone--------------->  stopping   (event, once)
    stopping --wheels at 0, or STOP_TIMEOUT---->  finished
    killed   --parent gone--------------------->  finished (nothing more is sent)
    killed   --stop---------------------------->  exit before stepping
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Iterable, Sequence

from .faults import Fault, FaultWatch, Sample
from .rig import Rig

STOP_TIMEOUT = 5.0  # longest a graceful stop may ramp before the loop gives up and sends 0


class Mode(str, enum.Enum):
    """What the motor layer does with its frames (see layer.py)."""

    RUN = "run"
    WATCHDOG = "watchdog"
    RESET = "reset"
    STOPPING = "stopping"
    KILLED = "killed"

    @property
    def code(self) -> int:
        return MODES[self].code

    @classmethod
    def from_code(cls, code: int) -> "Mode | None":
        return _BY_CODE.get(int(code))


@dataclass(frozen=True)
class ModeSpec:
    code: int  # in the shared stats array
    describe: str


MODES = {
    Mode.RUN: ModeSpec(0, "follow the frames"),
    Mode.WATCHDOG: ModeSpec(1, "no fresh frame: wheels ramp to 0, joints hold"),
    Mode.RESET: ModeSpec(2, "ease everything to the rest pose"),
    Mode.STOPPING: ModeSpec(3, "end of run: wheels ramp to 0, joints hold, then exit"),
    Mode.KILLED: ModeSpec(4, "wheels stopped at once, torque off, nothing sent until resume"),
}
_BY_CODE = {spec.code: m for m, spec in MODES.items()}


class Command(str, enum.Enum):
    """What the parent may ask of the motor process (MotorProcess.command)."""

    KILL = "kill"
    RESET = "reset"
    RESUME = "resume"
    STOP = "stop"

    @classmethod
    def parse(cls, name: "str | Command") -> "Command":
        try:
            return cls(name)
        except ValueError:
            raise ValueError(f"unknown motor command {name!r} (known: {', '.join(c.value for c in cls)})") from None


@dataclass(frozen=True)
class CommandSpec:
    mode: Mode  # the mode the command puts the layer in
    clears_faults: bool  # an operator's word that the fault is dealt with
    describe: str


COMMANDS = {
    Command.KILL: CommandSpec(Mode.KILLED, False, "stop at once, release torque"),
    Command.RESET: CommandSpec(Mode.RESET, True, "ease to the rest pose"),
    Command.RESUME: CommandSpec(Mode.RUN, True, "follow the frames again"),
    Command.STOP: CommandSpec(Mode.STOPPING, False, "graceful end: wheels to 0, then exit"),
}


@dataclass
class Actions:
    """What one tick decided; the wrapper applies it in this order."""

    transitions: list[Mode] = field(default_factory=list)  # set_mode each, in order
    events: list[str] = field(default_factory=list)
    exit_now: bool = False  # leave before stepping (a stop while killed: nothing more is sent)
    clear_faults: bool = False  # before the new faults
    faults: list[Fault] = field(default_factory=list)  # new ones: hold (or release) these DOFs
    age: float = 0.0  # seconds since the last fresh frame


class MotorLoop:
    def __init__(self, rig: Rig, watchdog: float, now: float, *, stop_timeout: float = STOP_TIMEOUT):
        self.watchdog = float(watchdog)
        self.stop_timeout = stop_timeout
        self.mode = Mode.RUN
        self.last_fresh = now
        self.parent_alive = True
        self.stopping_since: float | None = None
        self.faults = FaultWatch(rig)

    def _to(self, mode: Mode, acts: Actions) -> None:
        if mode != self.mode:
            self.mode = mode
            acts.transitions.append(mode)

    def tick(self, now: float, commands: Sequence[Command] = (), fresh: bool = False, *,
             parent_alive: bool = True, samples: Iterable[Sample] = ()) -> Actions:
        acts = Actions()
        # the read-backs were polled before the commands were read: judge them first, so a
        # resume clears what they found and is not undone by a reply from before it
        for fault in self.faults.check(samples):
            acts.faults.append(fault)
            acts.events.append(fault.message)
        for cmd in commands:
            if cmd == Command.STOP and self.mode == Mode.KILLED:
                acts.exit_now = True  # killed stays killed: nothing more is sent
                return acts
            spec = COMMANDS[cmd]
            if spec.clears_faults and self.faults.active:
                self.faults.clear()
                acts.clear_faults = True
                acts.faults.clear()  # reported, and dealt with
            self._to(spec.mode, acts)
        if self.parent_alive and not parent_alive:
            self.parent_alive = False
            acts.events.append("synthesis process gone: stopping the wheels")
        if not self.parent_alive and self.mode != Mode.KILLED:
            self._to(Mode.STOPPING, acts)
        if fresh:
            self.last_fresh = now
        acts.age = age = now - self.last_fresh
        if self.mode == Mode.RUN and age > self.watchdog:
            self._to(Mode.WATCHDOG, acts)
            acts.events.append(f"watchdog: no frame for {age * 1e3:.0f} ms; wheels to 0, holding pose")
        elif self.mode == Mode.WATCHDOG and fresh:
            self._to(Mode.RUN, acts)
            acts.events.append("watchdog: frames again; running")
        return acts

    def quiet(self, now: float) -> bool:
        """A tick at `now` with nothing new (no command, frame, sample; the parent there)
        would change nothing: the watchdog's deadline has not passed."""
        return not (self.mode == Mode.RUN and now - self.last_fresh > self.watchdog)

    def finished(self, now: float, wheels_stopped: bool) -> bool:
        """After the step: does the loop end here?"""
        if self.mode == Mode.STOPPING:
            self.stopping_since = self.stopping_since if self.stopping_since is not None else now
            return wheels_stopped or now - self.stopping_since > self.stop_timeout
        return self.mode == Mode.KILLED and not self.parent_alive
