"""Event kinds: the one table of what a scene / live event is, does and says.

A plan's scene events and every live command become `Event`s; each has a kind
(`Kind`, an integer stored in ``.plan`` files as ``ev_kind``: the numbers are
part of the file format and never change). `SPECS[kind]` says, for each kind,
what its target indexes, how many values it carries and their bound, how it
changes the state (`apply`), how the dump and the plot describe it, and which
command it is again (the inverse of `commands.events_of`, for show logs).

Nothing else dispatches on event kinds: the compiler, plan check, timeline,
engine, plan dump, plot and show log all read this table.
"""
from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING, Callable

from animotion.diagnostics import CommandError
from animotion.records import Frozen, _set

from . import bounds
from . import commands as C

if TYPE_CHECKING:
    from .plan import Plan
    from .timeline import Dynamics


class Kind(IntEnum):
    """An event's kind; the values are ``ev_kind`` in plan files (keep them)."""

    SELECT = 0
    RELEASE = 1
    SET = 2
    TEMPO = 3
    REST = 4
    FILTER = 5
    CURVE = 6  # an input's target follows a keyframed curve (a: the curve's index) from its time


def _expanded(what: str):
    def refuse(*_):
        raise ValueError(f"a curve event has no {what}: scene_events turns it into set events on the frame grid first")
    return refuse


class Event(Frozen):
    __slots__ = ("time", "kind", "target", "a", "b", "derived")
    time: float
    kind: int  # a Kind
    target: int
    a: float
    b: float
    derived: bool  # fired by a drive, not by a scene or a command

    def __init__(self, time: float, kind: int, target: int = -1, a: float = 0.0, b: float = 0.0, derived: bool = False):
        _set(self, "time", time)
        _set(self, "kind", kind)
        _set(self, "target", target)
        _set(self, "a", a)
        _set(self, "b", b)
        _set(self, "derived", derived)


class EventSpec(Frozen):
    __slots__ = ("kind", "name", "target", "none_ok", "bound", "apply", "describe", "label", "command")
    kind: Kind
    name: str
    target: str | None  # the plan name table `target` indexes ("behaviour", "input", ...), None: no target
    none_ok: bool  # target -1 is allowed too (`filter none`)
    bound: bounds.Bound | None  # the bound of the value `a` it carries (checked when a plan loads); None: no value
    apply: Callable[["Dynamics", Event], None]  # what it does to the state
    describe: Callable[[str, float], str]  # the dump's text, from the target's name and `a`
    label: Callable[[str, float], str]  # a plot's label, from the target's name and `a`
    command: Callable[[str | None, float], C.Command]  # the command it is again

    def __init__(self, kind: Kind, name: str, target: str | None, none_ok: bool, bound: bounds.Bound | None,
                 apply: Callable[["Dynamics", Event], None], describe: Callable[[str, float], str],
                 label: Callable[[str, float], str], command: Callable[[str | None, float], C.Command]):
        _set(self, "kind", kind)
        _set(self, "name", name)
        _set(self, "target", target)
        _set(self, "none_ok", none_ok)
        _set(self, "bound", bound)
        _set(self, "apply", apply)
        _set(self, "describe", describe)
        _set(self, "label", label)
        _set(self, "command", command)

    @property
    def arity(self) -> int:
        """How many values the event carries (in `a`): 0 or 1."""
        return 0 if self.bound is None else 1


SPECS: dict[Kind, EventSpec] = {s.kind: s for s in (
    EventSpec(Kind.SELECT, "select", "behaviour", False, bounds.LEVEL,
              lambda d, e: d.select(e.time, e.target, e.a),
              lambda n, a: f"select {n} {a:g}", lambda n, a: n if a == 1.0 else f"{n} {a:g}",
              lambda n, a: C.Select(n, a)),
    EventSpec(Kind.RELEASE, "release", "behaviour", False, None,
              lambda d, e: d.release(e.time, e.target),
              lambda n, a: f"release {n}", lambda n, a: f"release {n}",
              lambda n, a: C.Release(n)),
    EventSpec(Kind.SET, "set", "input", False, bounds.VALUE,
              lambda d, e: d.set_input(e.time, e.target, e.a),
              lambda n, a: f"set {n} {a:g}", lambda n, a: f"{n} = {a:g}",
              lambda n, a: C.SetInput(n, a)),
    EventSpec(Kind.TEMPO, "tempo", "action", False, bounds.TEMPO,
              lambda d, e: d.set_tempo(e.time, e.target, e.a),
              lambda n, a: f"tempo {n} {a:g}", lambda n, a: f"tempo {n} {a:g}",
              lambda n, a: C.Tempo(n, a)),
    EventSpec(Kind.REST, "rest", None, False, None,
              lambda d, e: d.rest(e.time),
              lambda n, a: "rest", lambda n, a: "rest",
              lambda n, a: C.Rest()),
    EventSpec(Kind.FILTER, "filter", "filter", True, None,
              lambda d, e: d.set_filter(e.time, e.target),
              lambda n, a: f"filter {n or 'none'}", lambda n, a: f"filter {n or 'none'}",
              lambda n, a: C.SetFilter(n)),
    # never applied nor sent as it is: a Runtime (engine.curve_events) and a show log expand it into
    # `set` events on their frame grid first; its index is checked against the plan's curves on load
    EventSpec(Kind.CURVE, "curve", "input", False, bounds.Bound(0.0, float(bounds.MAX_KEYS)),  # a: the curve's index
              _expanded("state change"),
              lambda n, a: f"set {n} k{int(a)}", lambda n, a: f"{n} curve k{int(a)}",
              _expanded("command")),
)}
assert list(SPECS) == list(Kind), "one spec per kind, in code order"

NAMES: tuple[str, ...] = tuple(s.name for s in SPECS.values())  # by code: NAMES[kind]


def spec(kind: int) -> EventSpec:
    """The spec of an event kind; ValueError for a code no kind has."""
    try:
        return SPECS[Kind(kind)]
    except ValueError:
        raise ValueError(f"unknown event kind {kind}") from None


def target_name(plan: "Plan", kind: int, target: int) -> str | None:
    """The name an event's target index stands for (None: no target, or `none`)."""
    table = spec(kind).target
    if table is None or target < 0:
        return None
    return getattr(plan, f"{table}_names")[target]


def describe(plan: "Plan", kind: int, target: int, a: float) -> str:
    """The plan dump's text of an event: `select HAPPY 1`, `set gaze.x 0.2`, `rest`."""
    return spec(kind).describe(target_name(plan, kind, target) or "", a)


def label(plan: "Plan", e: Event) -> str:
    """A plot's label of an event: `HAPPY`, `SLEEPY 0.5`, `gaze.x = 0.2`, and the
    need that fired a derived select."""
    text = spec(e.kind).label(target_name(plan, e.kind, e.target) or "", e.a)
    return f"{text} (need {plan.drive_names[int(e.b)]})" if e.derived else text


def to_command(plan: "Plan", e: Event) -> C.Command:
    """The command an event is again, naming things by name (a show robot resolves
    them in its own plan)."""
    return spec(e.kind).command(target_name(plan, e.kind, e.target), e.a)


# ---------------------------------------------------------------- commands -> events
Find = Callable[[str, str], int]  # (name table, name) -> index; raises for a name the plan lacks


def idle_events(plan: "Plan", t: float) -> list[Event]:
    """Selecting the robot's idle behaviour at time t (none if the robot names none)."""
    return [Event(t, Kind.SELECT, int(plan.idle_behaviour), 1.0)] if plan.idle_behaviour >= 0 else []


def _tempo(cmd: C.Tempo) -> float:
    if not cmd.value > 0:
        raise CommandError(f"tempo must be positive, not {cmd.value}")
    if not bounds.TEMPO.contains(cmd.value):  # the plan's bound: phases stay computable
        raise CommandError(f"tempo must be {bounds.TEMPO.describe()}, not {cmd.value}")
    return float(cmd.value)


def _pair(find: Find, names: tuple[str, str], t: float, x: float, y: float) -> list[Event]:
    return [Event(t, Kind.SET, find("input", names[0]), float(x)), Event(t, Kind.SET, find("input", names[1]), float(y))]


_LOWER: dict[type, Callable[["Plan", object, float, Find], list[Event]]] = {
    C.Select: lambda p, c, t, f: [Event(t, Kind.SELECT, f("behaviour", c.behaviour), float(c.level))],
    C.Release: lambda p, c, t, f: [Event(t, Kind.RELEASE, f("behaviour", c.behaviour))],
    C.SetInput: lambda p, c, t, f: [Event(t, Kind.SET, f("input", c.name), float(c.value))],
    C.Look: lambda p, c, t, f: _pair(f, C.GAZE, t, c.x, c.y),
    C.Drive: lambda p, c, t, f: _pair(f, C.MOBILITY, t, c.forward, c.turn),
    C.Stop: lambda p, c, t, f: _pair(f, C.MOBILITY, t, 0.0, 0.0),
    C.Tempo: lambda p, c, t, f: [Event(t, Kind.TEMPO, f("action", c.action), _tempo(c))],
    C.Rest: lambda p, c, t, f: [Event(t, Kind.REST)],
    C.Reset: lambda p, c, t, f: [Event(t, Kind.REST)] + idle_events(p, t),
    C.SetFilter: lambda p, c, t, f: [Event(t, Kind.FILTER, f("filter", c.name) if c.name else -1)],
}


def events_of(plan: "Plan", cmd: C.Command, t: float, find: Find | None = None) -> list[Event]:
    """The events a command becomes at time t: the one place commands turn into events
    (scene events when compiling, live commands when running). `find` resolves names
    (default `plan.index`; the runtime's says "did you mean")."""
    lower = _LOWER.get(type(cmd))
    if lower is None:
        raise CommandError(f"not a runtime command: {cmd!r}")
    return lower(plan, cmd, float(t), find or plan.index)
