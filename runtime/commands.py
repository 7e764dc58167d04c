"""Commands a scene, a puppeteer or a test sends to a running Runtime.

They name things by their names in the program; the Runtime resolves them
against its Plan and raises CommandError for a name the plan lacks.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Select:
    """Raise a behaviour to `level`; in a group, lower the group's others to 0."""

    behaviour: str
    level: float = 1.0


@dataclass(frozen=True, slots=True)
class Release:
    """Lower a behaviour to 0."""

    behaviour: str


@dataclass(frozen=True, slots=True)
class SetInput:
    name: str
    value: float


@dataclass(frozen=True, slots=True)
class Look:
    """Gaze target (gaze.x, gaze.y), each in [0, 1]."""

    x: float
    y: float


@dataclass(frozen=True, slots=True)
class Drive:
    """Mobility (drive.forward, drive.turn), each in [-1, 1]."""

    forward: float
    turn: float


@dataclass(frozen=True, slots=True)
class Stop:
    """Stop driving: drive.forward and drive.turn to 0."""


@dataclass(frozen=True, slots=True)
class Tempo:
    """Set an action's tempo multiplier (on top of its declared tempo)."""

    action: str
    value: float


@dataclass(frozen=True, slots=True)
class Rest:
    """Lower every behaviour: the robot eases to its rest pose."""


@dataclass(frozen=True, slots=True)
class Reset:
    """Rest, then select the robot's idle behaviour (if it names one): back to idling."""


@dataclass(frozen=True, slots=True)
class SetFilter:
    """Choose the global filter (None: none)."""

    name: str | None


Command = Select | Release | SetInput | Look | Drive | Stop | Tempo | Rest | Reset | SetFilter
