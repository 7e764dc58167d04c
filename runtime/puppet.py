"""Puppet control: a game controller steers the robot's behaviour layer.

The paper's three puppetry controls (ICAR '99, "Puppet control of the robot"):
the left stick sets the gaze, the right stick drives, the right buttons pick
facial emotions and the left buttons body moods; a few more buttons kill and
reset. The operator says *where* to look and go; the robot does it in its
current mood, because the commands go through the same behaviour layer as a
scene (smoothed inputs, eased weights).

`Puppeteer.update(state)` turns a controller state into the few Runtime
commands that changed since the last one (sticks inside a dead band, small
stick jitter and repeated button presses send nothing).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from . import commands as C
from .plan import Plan

DEAD_BAND = 0.06  # stick travel ignored around the centre
STICK_STEP = 0.02  # smaller stick changes than this send no command


@dataclass
class ControllerState:
    """Sticks in [-1, 1] (x right, y up); buttons by name ("face1", "mood2", "kill", "reset", "stop")."""

    left: tuple[float, float] = (0.0, 0.0)
    right: tuple[float, float] = (0.0, 0.0)
    pressed: frozenset[str] = field(default_factory=frozenset)


@dataclass(frozen=True)
class Kill:
    """Stop at once: the motor layer zeroes the wheels and drops torque."""


@dataclass(frozen=True)
class Quit:
    """The operator ended the session."""


def _dead(v: float) -> float:
    v = max(-1.0, min(1.0, float(v)))
    if abs(v) < DEAD_BAND:
        return 0.0
    # rescale so the output still spans [-1, 1] outside the dead band
    return (abs(v) - DEAD_BAND) / (1.0 - DEAD_BAND) * (1 if v > 0 else -1)


class PuppetMap:
    """Which behaviours the buttons choose: faces from one group, moods from another."""

    def __init__(self, plan: Plan, faces: str = "face", moods: str = "body"):
        def members(group: str) -> list[str]:
            if group not in plan.group_names:
                return []
            g = plan.group_names.index(group)
            return [n for b, n in enumerate(plan.behaviour_names) if plan.behaviour_group[b] == g]

        self.faces = members(faces)
        self.moods = members(moods)
        if not self.faces and not self.moods:  # a robot without those groups: all behaviours
            self.faces = list(plan.behaviour_names)

    def button_behaviour(self, button: str) -> str | None:
        for prefix, names in (("face", self.faces), ("mood", self.moods)):
            if button.startswith(prefix) and button[len(prefix) :].isdigit():
                i = int(button[len(prefix) :]) - 1
                return names[i] if 0 <= i < len(names) else None
        return None

    def legend(self) -> list[str]:
        lines = [f"face{i + 1}: {n}" for i, n in enumerate(self.faces)]
        lines += [f"mood{i + 1}: {n}" for i, n in enumerate(self.moods)]
        return lines


class Puppeteer:
    def __init__(self, mapping: PuppetMap):
        self.mapping = mapping
        self._gaze: tuple[float, float] | None = None
        self._drive: tuple[float, float] | None = None
        self._pressed: frozenset[str] = frozenset()

    def update(self, state: ControllerState) -> list:
        """Commands (runtime commands, Kill or Quit) for what changed."""
        out: list = []
        new = state.pressed - self._pressed  # act on presses, not on held buttons
        self._pressed = state.pressed
        if "quit" in new:
            return [Quit()]
        if "kill" in new:
            return [Kill()]
        if "reset" in new:  # back to idling: rest, then the robot's idle behaviour
            out.append(C.Reset())
        for button in sorted(new):
            name = self.mapping.button_behaviour(button)
            if name is not None:
                out.append(C.Select(name))
        lx, ly = (_dead(v) for v in state.left)
        gaze = (0.5 + 0.5 * lx, 0.5 + 0.5 * ly)
        if self._gaze is None or max(abs(a - b) for a, b in zip(gaze, self._gaze)) >= STICK_STEP or (gaze != self._gaze and gaze == (0.5, 0.5)):
            self._gaze = gaze
            out.append(C.Look(*gaze))
        rx, ry = (_dead(v) for v in state.right)
        drive = (ry, rx)  # stick up = forward, right = turn right
        if "stop" in new:
            drive = (0.0, 0.0)
        if self._drive is None or max(abs(a - b) for a, b in zip(drive, self._drive)) >= STICK_STEP or (drive != self._drive and drive == (0.0, 0.0)):
            self._drive = drive
            out.append(C.Stop() if drive == (0.0, 0.0) else C.Drive(*drive))
        return out
