"""Commands a scene, a puppeteer or a test sends to a running Runtime, and their JSON.

They name things by their names in the program; the Runtime resolves them
against its Plan and raises CommandError for a name the plan lacks. What each
becomes is `events.events_of` (the one commands → events); their JSON form
(the preview page's POST /command, a show's command log) is `parse_command` /
`to_json` here, the one parser for both.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from animotion.diagnostics import CommandError
from animotion.records import Frozen, _set

if TYPE_CHECKING:
    from .plan import Plan

# The built-in inputs every program has, which `look` and `drive` set.
GAZE = ("gaze.x", "gaze.y")  # look: each in [0, 1]
MOBILITY = ("drive.forward", "drive.turn")  # drive / stop: each in [-1, 1]
BUILTIN_INPUTS = {  # name: (default, follow seconds)
    "gaze.x": (0.5, 0.15),
    "gaze.y": (0.5, 0.15),
    "drive.forward": (0.0, 0.25),
    "drive.turn": (0.0, 0.25),
}
BUILTIN_RANGES = {**{n: (0.0, 1.0) for n in GAZE}, **{n: (-1.0, 1.0) for n in MOBILITY}}  # the values they take


class Select(Frozen):
    """Raise a behaviour to `level`; in a group, lower the group's others to 0."""

    __slots__ = ("behaviour", "level")
    behaviour: str
    level: float

    def __init__(self, behaviour: str, level: float = 1.0):
        _set(self, "behaviour", behaviour)
        _set(self, "level", level)


class Release(Frozen):
    """Lower a behaviour to 0."""

    __slots__ = ("behaviour",)
    behaviour: str

    def __init__(self, behaviour: str):
        _set(self, "behaviour", behaviour)


class SetInput(Frozen):
    __slots__ = ("name", "value")
    name: str
    value: float

    def __init__(self, name: str, value: float):
        _set(self, "name", name)
        _set(self, "value", value)


class Look(Frozen):
    """Gaze target (gaze.x, gaze.y), each in [0, 1]."""

    __slots__ = ("x", "y")
    x: float
    y: float

    def __init__(self, x: float, y: float):
        _set(self, "x", x)
        _set(self, "y", y)


class Drive(Frozen):
    """Mobility (drive.forward, drive.turn), each in [-1, 1]."""

    __slots__ = ("forward", "turn")
    forward: float
    turn: float

    def __init__(self, forward: float, turn: float):
        _set(self, "forward", forward)
        _set(self, "turn", turn)


class Stop(Frozen):
    """Stop driving: drive.forward and drive.turn to 0."""

    __slots__ = ()


class Tempo(Frozen):
    """Set an action's tempo multiplier (on top of its declared tempo)."""

    __slots__ = ("action", "value")
    action: str
    value: float

    def __init__(self, action: str, value: float):
        _set(self, "action", action)
        _set(self, "value", value)


class Rest(Frozen):
    """Lower every behaviour: the robot eases to its rest pose."""

    __slots__ = ()


class Reset(Frozen):
    """Rest, then select the robot's idle behaviour (if it names one): back to idling."""

    __slots__ = ()


class SetFilter(Frozen):
    """Choose the global filter (None: none)."""

    __slots__ = ("name",)
    name: str | None

    def __init__(self, name: str | None):
        _set(self, "name", name)


Command = Select | Release | SetInput | Look | Drive | Stop | Tempo | Rest | Reset | SetFilter


# ---------------------------------------------------------------- JSON
class CommandRejected(ValueError):
    """A JSON command that is not a valid command (the preview answers it with 400)."""


KEYS = ("select", "release", "look", "drive", "stop", "rest", "filter", "set", "tempo")
MAX_NAME = 200  # characters of a behaviour / filter / input / action name in a command
INPUT_LIMIT = 1e6  # an input other than a built-in: finite and within ±1e6


def _name(value: Any, what: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise CommandRejected(f"{what} must be a non-empty string, not {_json(value)}")
    if len(value) > MAX_NAME:
        raise CommandRejected(f"{what} is longer than {MAX_NAME} characters")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)  # a bool is an int, not a number


def _number(value: Any, lo: float, hi: float, what: str) -> float:
    if not _is_number(value):
        raise CommandRejected(f"{what} must be a number, not {_json(value)}")
    v = float(value)
    if not math.isfinite(v) or not lo <= v <= hi:
        raise CommandRejected(f"{what} must be in [{lo:g}, {hi:g}], not {value}")
    return v


def _pair(value: Any, lo: float, hi: float, what: str, names: tuple[str, str]) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise CommandRejected(f"{what} takes a list of two numbers [{names[0]}, {names[1]}], not {_json(value)}")
    return _number(value[0], lo, hi, f"{what} {names[0]}"), _number(value[1], lo, hi, f"{what} {names[1]}")


def _true(value: Any, what: str) -> None:
    if value is not True:
        raise CommandRejected(f'{what} takes true: {{"{what}": true}}')


def parse_command(obj: Any, plan: "Plan") -> Command:
    """One command from its decoded JSON (a POST /command body, a show log line), or
    CommandRejected.

    Names are checked by the runtime (which raises CommandError with a
    "did you mean" hint); types and ranges are checked here.
    """
    if not isinstance(obj, dict):
        raise CommandRejected('a command is a JSON object, like {"select": "HAPPY"}')
    keys = [k for k in obj if k != "level"]
    if len(keys) != 1 or keys[0] not in KEYS:
        unknown = [k for k in keys if k not in KEYS]
        lead = f"unknown command {unknown[0]!r}; " if unknown else ""
        raise CommandRejected(f"{lead}give exactly one of: {', '.join(KEYS)}")
    key = keys[0]
    value = obj[key]
    if "level" in obj and key != "select":
        raise CommandRejected('"level" goes with "select" only')
    if key == "select":
        return Select(_name(value, "select"), _number(obj.get("level", 1.0), 0.0, 1.0, "level"))
    if key == "release":
        return Release(_name(value, "release"))
    if key in ("look", "drive"):
        needed = GAZE if key == "look" else MOBILITY
        if not all(n in plan.input_names for n in needed):
            raise CommandError(f"this program has no {' / '.join(needed)} inputs to {key} with")
        lo, hi = BUILTIN_RANGES[needed[0]]
        if key == "look":
            return Look(*_pair(value, lo, hi, "look", ("x", "y")))
        return Drive(*_pair(value, lo, hi, "drive", ("forward", "turn")))
    if key in ("stop", "rest"):
        _true(value, key)
        return Stop() if key == "stop" else Rest()
    if key == "filter":
        return SetFilter(None if value is None else _name(value, "filter"))
    if key == "tempo":  # the runtime checks the value's range
        if not (isinstance(value, list) and len(value) == 2 and isinstance(value[0], str) and _is_number(value[1])):
            raise CommandRejected('tempo takes [action name, value], like {"tempo": ["BOB", 1.5]}')
        return Tempo(value[0], float(value[1]))
    # set: [input name, value]
    if not isinstance(value, list) or len(value) != 2:
        raise CommandRejected(f'set takes [input name, value], like {{"set": ["gaze.x", 0.3]}}, not {_json(value)}')
    name = _name(value[0], "the input name")
    if name in plan.input_names and int(plan.input_source[plan.input_names.index(name)]) >= 0:
        source = plan.input_names[int(plan.input_source[plan.input_names.index(name)])]
        raise CommandRejected(f"input {name!r} follows {source!r}; set {source!r} instead")
    lo, hi = BUILTIN_RANGES.get(name, (-INPUT_LIMIT, INPUT_LIMIT))
    return SetInput(name, _number(value[1], lo, hi, f"input {name}"))


def to_json(cmd: Command) -> str:
    """A command's JSON text: the inverse of `parse_command`."""
    if isinstance(cmd, Select):
        obj: dict[str, Any] = {"select": cmd.behaviour, "level": cmd.level}
    elif isinstance(cmd, Release):
        obj = {"release": cmd.behaviour}
    elif isinstance(cmd, SetInput):
        obj = {"set": [cmd.name, cmd.value]}
    elif isinstance(cmd, Look):
        obj = {"look": [cmd.x, cmd.y]}
    elif isinstance(cmd, Drive):
        obj = {"drive": [cmd.forward, cmd.turn]}
    elif isinstance(cmd, (Stop, Rest)):
        obj = {"stop" if isinstance(cmd, Stop) else "rest": True}
    elif isinstance(cmd, SetFilter):
        obj = {"filter": cmd.name}
    elif isinstance(cmd, Tempo):
        obj = {"tempo": [cmd.action, cmd.value]}
    else:
        raise CommandError(f"not a runtime command: {cmd!r}")
    import json

    return json.dumps(obj, separators=(",", ":"))


def _json(value: Any) -> str:
    """`value` as JSON, for a message (json is imported where commands are read or written:
    a lint imports this module for the built-in inputs' names only)."""
    import json

    return json.dumps(value)


def reject_constant(name: str) -> None:
    """json.loads's parse_constant: NaN and Infinity are no numbers a command takes."""
    raise CommandRejected(f"{name} is not a number a command can carry")


def from_json(text: str | bytes, plan: "Plan") -> Command:
    """One command from its JSON text, or CommandRejected (bad JSON, bad command)."""
    import json

    try:
        obj = json.loads(text, parse_constant=reject_constant)
    except (ValueError, RecursionError) as e:  # not UTF-8, not JSON, nested too deep
        if isinstance(e, CommandRejected):
            raise
        raise CommandRejected(f"a command must be JSON: {str(e)[:200]}") from None
    return parse_command(obj, plan)
