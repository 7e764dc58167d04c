"""Controllers for puppet control, each decoding real bytes into a ControllerState.

- `SerialController` — the paper's retrofitted game pad spoke RS-232; ours speaks
  a line protocol over any pyserial URL (docs/puppet.md):
  ``L x y`` / ``R x y`` (sticks, −1..1, y up), ``P name`` / ``U name``
  (press / release a button: face1…, mood1…, stop, reset, kill, quit).
- `JoystickController` — a Linux game pad through the kernel joystick API
  (``/dev/input/js0``): 8-byte ``struct js_event {u32 time; s16 value;
  u8 type; u8 number}``, type 1 button, 2 axis, 0x80 the initial-state flag.
- `KeyboardController` — a terminal: WASD gaze, IJKL drive, 1–9 faces,
  shift+1–9 moods, space stop, r reset, x kill, q quit.

All are non-blocking: `poll()` takes what has arrived and returns the state;
`take_report()` says what the controller refused since it was last asked.
"""
from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass, field

from .puppet import ControllerState

BUTTONS = ("stop", "reset", "kill", "quit")


@dataclass
class _State:
    left: list[float] = field(default_factory=lambda: [0.0, 0.0])
    right: list[float] = field(default_factory=lambda: [0.0, 0.0])
    pressed: set[str] = field(default_factory=set)

    def freeze(self) -> ControllerState:
        return ControllerState(tuple(self.left), tuple(self.right), frozenset(self.pressed))


def _valid_button(name: str) -> bool:
    return name in BUTTONS or any(name.startswith(p) and name[len(p) :].isdigit() for p in ("face", "mood"))


class LineDecoder:
    """The serial line protocol, fed bytes in any chunking. Bad lines are counted, not
    fatal; a line longer than MAX_LINE bytes (its `\r\n` aside) is refused whole, even
    when it ends in a later read, and decoding resumes after its newline."""

    MAX_LINE = 256

    def __init__(self) -> None:
        self.state = _State()
        self.malformed_lines = 0
        self.long_lines = 0
        self._buf = b""
        self._skipping = False  # inside a line already refused as too long

    def feed(self, data: bytes) -> None:
        self._buf += data
        *lines, self._buf = self._buf.split(b"\n")
        for raw in lines:
            if self._skipping:  # the end of the refused line
                self._skipping = False
            elif len(raw.removesuffix(b"\r")) > self.MAX_LINE:
                self._refuse_long()
            else:
                self._line(raw.strip(b"\r \t"))
        if len(self._buf) > self.MAX_LINE:  # too long already, and not ended yet
            if not self._skipping:
                self._refuse_long()
            self._buf, self._skipping = b"", True

    def _refuse_long(self) -> None:
        self.long_lines += 1

    @property
    def bad_lines(self) -> int:
        """Every line refused, malformed or too long."""
        return self.malformed_lines + self.long_lines

    def _line(self, raw: bytes) -> None:
        if not raw or raw.startswith(b"#"):
            return
        try:
            words = raw.decode("ascii").split()
            cmd, args = words[0].upper(), words[1:]
            if cmd in ("L", "R") and len(args) == 2:
                x, y = (float(a) for a in args)
                if not (math.isfinite(x) and math.isfinite(y)):
                    raise ValueError
                x, y = max(-1.0, min(1.0, x)), max(-1.0, min(1.0, y))
                (self.state.left if cmd == "L" else self.state.right)[:] = [x, y]
            elif cmd in ("P", "U") and len(args) == 1 and _valid_button(args[0].lower()):
                (self.state.pressed.add if cmd == "P" else self.state.pressed.discard)(args[0].lower())
            else:
                raise ValueError
        except (UnicodeDecodeError, ValueError, IndexError):
            self.malformed_lines += 1


class SerialController:
    def __init__(self, url: str, baud: int = 115200):
        import serial

        self.port = serial.serial_for_url(url, baudrate=baud, timeout=0)
        self.decoder = LineDecoder()
        self._reported = (0, 0)  # (long, malformed) lines already reported

    def take_report(self) -> str | None:
        """What was refused since the last report, for the operator; None when nothing was."""
        d = self.decoder
        long, malformed = d.long_lines - self._reported[0], d.malformed_lines - self._reported[1]
        self._reported = (d.long_lines, d.malformed_lines)
        parts = []
        if long:
            parts.append(f"{long} line{'s' * (long != 1)} over {d.MAX_LINE} bytes refused")
        if malformed:
            parts.append(f"{malformed} malformed line{'s' * (malformed != 1)} ignored")
        return "controller: " + ", ".join(parts) if parts else None

    def poll(self) -> ControllerState:
        waiting = self.port.in_waiting
        if waiting:
            self.decoder.feed(self.port.read(waiting))
        return self.decoder.state.freeze()

    def close(self) -> None:
        self.port.close()


JS_EVENT = struct.Struct("<IhBB")  # linux/joystick.h: time (ms), value, type, number
JS_BUTTON, JS_AXIS, JS_INIT = 0x01, 0x02, 0x80


class JoystickDecoder:
    """Kernel joystick events → state. Default map fits common dual-stick pads."""

    def __init__(self, axes: dict[int, tuple[str, int, int]] | None = None, buttons: dict[int, str] | None = None):
        # axis number → (stick, component 0=x 1=y, sign); the kernel's y grows downwards
        self.axes = axes or {0: ("left", 0, 1), 1: ("left", 1, -1), 3: ("right", 0, 1), 4: ("right", 1, -1)}
        self.buttons = buttons or {0: "face1", 1: "face2", 2: "face3", 3: "face4", 4: "mood1", 5: "mood2", 6: "reset", 7: "stop", 8: "kill"}
        self.state = _State()
        self._buf = b""

    def feed(self, data: bytes) -> None:
        self._buf += data
        n = len(self._buf) // JS_EVENT.size
        for i in range(n):
            _, value, kind, number = JS_EVENT.unpack_from(self._buf, i * JS_EVENT.size)
            kind &= ~JS_INIT
            if kind == JS_AXIS and number in self.axes:
                stick, comp, sign = self.axes[number]
                getattr(self.state, stick)[comp] = sign * max(-1.0, value / 32767.0)
            elif kind == JS_BUTTON and number in self.buttons:
                (self.state.pressed.add if value else self.state.pressed.discard)(self.buttons[number])
        self._buf = self._buf[n * JS_EVENT.size :]


class JoystickController:
    def __init__(self, path: str = "/dev/input/js0"):
        self.fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        self.decoder = JoystickDecoder()

    def poll(self) -> ControllerState:
        while True:
            try:
                data = os.read(self.fd, JS_EVENT.size * 64)
            except BlockingIOError:
                break
            if not data:
                break
            self.decoder.feed(data)
        return self.decoder.state.freeze()

    def take_report(self) -> str | None:
        return None

    def close(self) -> None:
        os.close(self.fd)


class KeyDecoder:
    """Terminal keys → state. Keys move the sticks in steps (a keyboard has no springs)."""

    STEP = 0.25
    MOODS = "!@#$%^&*("  # shift + 1..9 on a US layout

    def __init__(self) -> None:
        self.state = _State()
        self._pending: set[str] = set()

    def feed(self, data: bytes) -> None:
        self.state.pressed = set()  # key presses are momentary
        for ch in data.decode("latin-1"):
            self._key(ch)

    def _nudge(self, stick: list[float], comp: int, d: float) -> None:
        stick[comp] = max(-1.0, min(1.0, stick[comp] + d))

    def _key(self, ch: str) -> None:
        s, k = self.state, ch.lower()
        moves = {"a": (s.left, 0, -1), "d": (s.left, 0, 1), "w": (s.left, 1, 1), "s": (s.left, 1, -1),
                 "j": (s.right, 0, -1), "l": (s.right, 0, 1), "i": (s.right, 1, 1), "k": (s.right, 1, -1)}
        if k in moves:
            stick, comp, sign = moves[k]
            self._nudge(stick, comp, sign * self.STEP)
        elif ch.isdigit() and ch != "0":
            s.pressed.add(f"face{ch}")
        elif ch in self.MOODS:
            s.pressed.add(f"mood{self.MOODS.index(ch) + 1}")
        elif ch == " ":
            s.right[:] = [0.0, 0.0]
            s.pressed.add("stop")
        elif k == "c":
            s.left[:] = [0.0, 0.0]
        elif k == "r":
            s.pressed.add("reset")
        elif k == "x":
            s.pressed.add("kill")
        elif k == "q" or ch == "\x03":
            s.pressed.add("quit")


class KeyboardController:
    """Reads the controlling terminal in cbreak mode; restores it on close."""

    def __init__(self, fd: int | None = None):
        import sys
        import termios
        import tty

        self.fd = sys.stdin.fileno() if fd is None else fd
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self.decoder = KeyDecoder()

    def poll(self) -> ControllerState:
        import select

        data = b""
        while select.select([self.fd], [], [], 0)[0]:
            chunk = os.read(self.fd, 64)
            if not chunk:
                break
            data += chunk
        self.decoder.feed(data)
        return self.decoder.state.freeze()

    def take_report(self) -> str | None:
        return None

    def close(self) -> None:
        import termios

        termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
