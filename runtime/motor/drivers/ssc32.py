"""Lynxmotion SSC-32: one group move per frame.

SSC-32 manual ("Servo Move or Group Move"): ``# <ch> P <pw> ... T <time> <cr>``,
channel 0-31 in decimal, pulse width 500-2500 µs, T the time in ms for the
whole move (65535 max); "the servos will both start and stop moving at the
same time". T = the frame period, so each frame's move ends as the next begins.
The manual warns not to send a speed or time as the very first command (the
board would assume it starts at 500 µs and zip from there), so the first frame
after every (re)connect is sent without T.

Kill: after the wheels' neutral pulse, ``#<ch> P0`` on every channel stops the
pulse train, which releases the servo (undocumented in the manual, confirmed
by Lynxmotion/RobotShop support for the SSC-32U and used by the Phoenix hexapod
code for the SSC-32). The next frame after a resume restarts the pulses.
"""
from __future__ import annotations

import numpy as np

from .base import Driver


def group_move(pairs, t_ms: int | None) -> bytes:
    body = " ".join(f"#{int(ch)} P{int(pw)}" for ch, pw in pairs)
    if t_ms is not None:
        body += f" T{int(t_ms)}"
    return body.encode("ascii") + b"\r"


class Ssc32Driver(Driver):
    name = "ssc32"

    def __init__(self, rig, rate, **kw):
        super().__init__(rig, rate, **kw)
        self.t_ms = int(min(65535, max(1, round(self.period * 1000))))
        self._first = True
        self._was_first = True

    def start_up(self) -> None:
        self._first = True

    def encode_frame(self, dev: np.ndarray, rate: np.ndarray) -> bytes:
        t = None if self._first else self.t_ms
        self._was_first, self._first = self._first, False
        return group_move(zip(self.channels, dev), t)

    def frame_dropped(self) -> None:
        self._first = self._was_first  # the first move (without T) did not get out: the next one is first

    def kill(self) -> None:
        super().kill()  # wheels to their neutral pulse at once
        self.write(group_move(((ch, 0) for ch in self.channels), None))  # P0: pulses off
        self._first = True  # a resume must not send T as its first move
