"""The AST of an .act file: frozen nodes (value equality, like frozen dataclasses), every node with its span.

The tree is structural — it says what was written, not whether it makes
sense; names are not resolved and numbers are not range-checked here (that is
the compiler's job, so it can report every problem with its own code).
Optional parts that were not written are ``None``: the compiler applies the
defaults, so a lint rule can tell "rise 0.5 s" from "no rise".
"""
from __future__ import annotations

from typing import Union

from animotion.diagnostics import Span
from animotion.records import Frozen as Node  # the frozen nodes' base: value equality, as frozen dataclasses
from animotion.records import _set


class Name(Node):
    """A one-or-more-word name; quoted and unquoted spellings give equal `text`."""

    __slots__ = ("text", "span", "quoted")
    text: str
    span: Span
    quoted: bool

    def __init__(self, text: str, span: Span, quoted: bool = False):
        _set(self, "text", text)
        _set(self, "span", span)
        _set(self, "quoted", quoted)


class Number(Node):
    __slots__ = ("value", "span")
    value: float
    span: Span

    def __init__(self, value: float, span: Span):
        _set(self, "value", value)
        _set(self, "span", span)


class Quantity(Node):
    """A number with a unit, converted to seconds (durations) or events per second (rates)."""

    __slots__ = ("value", "unit", "span")
    value: float
    unit: str  # as written: "s", "ms", "/s", "Hz"
    span: Span

    def __init__(self, value: float, unit: str, span: Span):
        _set(self, "value", value)
        _set(self, "unit", unit)
        _set(self, "span", span)


# ---------------------------------------------------------------- expressions


class Time(Node):
    __slots__ = ("span",)
    span: Span

    def __init__(self, span: Span):
        _set(self, "span", span)


class InputRef(Node):
    __slots__ = ("name", "span")
    name: str
    span: Span

    def __init__(self, name: str, span: Span):
        _set(self, "name", name)
        _set(self, "span", span)


class NameRef(Node):
    """A bare function / noise / built-in name: means f(t)."""

    __slots__ = ("name", "span")
    name: Name
    span: Span

    def __init__(self, name: Name, span: Span):
        _set(self, "name", name)
        _set(self, "span", span)


class Unary(Node):
    __slots__ = ("op", "operand", "span")
    op: str  # "neg"
    operand: "Expr"
    span: Span

    def __init__(self, op: str, operand: "Expr", span: Span):
        _set(self, "op", op)
        _set(self, "operand", operand)
        _set(self, "span", span)


class Binary(Node):
    __slots__ = ("op", "left", "right", "span")
    op: str  # "add" | "sub" | "mul" | "div"
    left: "Expr"
    right: "Expr"
    span: Span

    def __init__(self, op: str, left: "Expr", right: "Expr", span: Span):
        _set(self, "op", op)
        _set(self, "left", left)
        _set(self, "right", right)
        _set(self, "span", span)


class Call(Node):
    __slots__ = ("func", "args", "span")
    func: Name
    args: tuple["Expr", ...]
    span: Span

    def __init__(self, func: Name, args: tuple["Expr", ...], span: Span):
        _set(self, "func", func)
        _set(self, "args", args)
        _set(self, "span", span)


class Follow(Node):
    """follow(INPUT, DURATION): the input smoothed with its own follow time."""

    __slots__ = ("input", "time", "span")
    input: InputRef
    time: Quantity
    span: Span

    def __init__(self, input: InputRef, time: Quantity, span: Span):
        _set(self, "input", input)
        _set(self, "time", time)
        _set(self, "span", span)


class TriggerOption(Node):
    __slots__ = ("key", "value", "span")
    key: str  # "rate" | "gap" | "length" | "seed"
    value: Union[Quantity, Number]
    span: Span

    def __init__(self, key: str, value: Union[Quantity, Number], span: Span):
        _set(self, "key", key)
        _set(self, "value", value)
        _set(self, "span", span)


class Trigger(Node):
    __slots__ = ("shape", "options", "span")
    shape: "Expr"
    options: tuple[TriggerOption, ...]
    span: Span

    def __init__(self, shape: "Expr", options: tuple[TriggerOption, ...], span: Span):
        _set(self, "shape", shape)
        _set(self, "options", options)
        _set(self, "span", span)


class Key(Node):
    """`TIME: VALUE [ease]` inside keys(…)."""

    __slots__ = ("time", "value", "ease", "span")
    time: Number
    value: Number
    ease: bool
    span: Span

    def __init__(self, time: Number, value: Number, ease: bool, span: Span):
        _set(self, "time", time)
        _set(self, "value", value)
        _set(self, "ease", ease)
        _set(self, "span", span)


class Keys(Node):
    """keys(KEY, KEY, … [, loop]): a keyframed curve of t (runtime/keyframes.py)."""

    __slots__ = ("keys", "loop", "span")
    keys: tuple[Key, ...]
    loop: bool
    span: Span

    def __init__(self, keys: tuple[Key, ...], loop: bool, span: Span):
        _set(self, "keys", keys)
        _set(self, "loop", loop)
        _set(self, "span", span)


Expr = Union[Number, Time, InputRef, NameRef, Unary, Binary, Call, Follow, Trigger, Keys]


# ---------------------------------------------------------------- declarations


class Import(Node):
    __slots__ = ("target", "span")
    target: str  # the path as written, without quotes
    span: Span

    def __init__(self, target: str, span: Span):
        _set(self, "target", target)
        _set(self, "span", span)


class Dof(Node):
    __slots__ = ("name", "kind", "rest", "range", "filtered", "span", "rest_span")
    name: Name
    kind: str  # "absolute" | "relative"
    rest: Number | None
    range: tuple[Number, Number] | None
    filtered: bool | None
    span: Span
    rest_span: Span | None  # the whole `rest X` option, for E308

    def __init__(
        self,
        name: Name,
        kind: str,
        rest: Number | None,
        range: tuple[Number, Number] | None,
        filtered: bool | None,
        span: Span,
        rest_span: Span | None = None,
    ):
        _set(self, "name", name)
        _set(self, "kind", kind)
        _set(self, "rest", rest)
        _set(self, "range", range)
        _set(self, "filtered", filtered)
        _set(self, "span", span)
        _set(self, "rest_span", rest_span)


class Idle(Node):
    __slots__ = ("behaviour", "span")
    behaviour: Name  # `idle NAME`: the behaviour live sessions start in and `reset` returns to
    span: Span

    def __init__(self, behaviour: Name, span: Span):
        _set(self, "behaviour", behaviour)
        _set(self, "span", span)


class Robot(Node):
    __slots__ = ("name", "dofs", "span", "idle")
    name: Name
    dofs: tuple[Dof, ...]
    span: Span
    idle: tuple[Idle, ...]  # as written (the compiler allows one)

    def __init__(self, name: Name, dofs: tuple[Dof, ...], span: Span, idle: tuple[Idle, ...] = ()):
        _set(self, "name", name)
        _set(self, "dofs", dofs)
        _set(self, "span", span)
        _set(self, "idle", idle)


class InputDecl(Node):
    __slots__ = ("name", "follow", "default", "span")
    name: InputRef
    follow: Quantity | None
    default: Number | None
    span: Span

    def __init__(self, name: InputRef, follow: Quantity | None, default: Number | None, span: Span):
        _set(self, "name", name)
        _set(self, "follow", follow)
        _set(self, "default", default)
        _set(self, "span", span)


class NoiseDecl(Node):
    __slots__ = ("name", "seed", "span")
    name: Name
    seed: Number | None
    span: Span

    def __init__(self, name: Name, seed: Number | None, span: Span):
        _set(self, "name", name)
        _set(self, "seed", seed)
        _set(self, "span", span)


class FunctionDecl(Node):
    __slots__ = ("name", "body", "span")
    name: Name
    body: Expr
    span: Span

    def __init__(self, name: Name, body: Expr, span: Span):
        _set(self, "name", name)
        _set(self, "body", body)
        _set(self, "span", span)


class DofMap(Node):
    """One `(DOF, LOW, HIGH, FUNCTION)` tuple of an action."""

    __slots__ = ("dof", "low", "high", "func", "span")
    dof: Name
    low: Expr
    high: Expr
    func: Expr
    span: Span

    def __init__(self, dof: Name, low: Expr, high: Expr, func: Expr, span: Span):
        _set(self, "dof", dof)
        _set(self, "low", low)
        _set(self, "high", high)
        _set(self, "func", func)
        _set(self, "span", span)


class ActionDecl(Node):
    __slots__ = ("name", "tempo", "maps", "span")
    name: Name
    tempo: Number | None
    maps: tuple[DofMap, ...]
    span: Span

    def __init__(self, name: Name, tempo: Number | None, maps: tuple[DofMap, ...], span: Span):
        _set(self, "name", name)
        _set(self, "tempo", tempo)
        _set(self, "maps", maps)
        _set(self, "span", span)


class Weighted(Node):
    """One `[ACTION, WEIGHT]` item of a behaviour."""

    __slots__ = ("action", "weight", "span")
    action: Name
    weight: Number
    span: Span

    def __init__(self, action: Name, weight: Number, span: Span):
        _set(self, "action", action)
        _set(self, "weight", weight)
        _set(self, "span", span)


class BehaviourDecl(Node):
    __slots__ = ("name", "group", "rise", "fall", "filter", "items", "span")
    name: Name
    group: Name | None
    rise: Quantity | None
    fall: Quantity | None
    filter: Name | None
    items: tuple[Weighted, ...]
    span: Span

    def __init__(
        self,
        name: Name,
        group: Name | None,
        rise: Quantity | None,
        fall: Quantity | None,
        filter: Name | None,
        items: tuple[Weighted, ...],
        span: Span,
    ):
        _set(self, "name", name)
        _set(self, "group", group)
        _set(self, "rise", rise)
        _set(self, "fall", fall)
        _set(self, "filter", filter)
        _set(self, "items", items)
        _set(self, "span", span)


class InhibitDecl(Node):
    __slots__ = ("source", "target", "strength", "span")
    source: Name
    target: Name
    strength: Number
    span: Span

    def __init__(self, source: Name, target: Name, strength: Number, span: Span):
        _set(self, "source", source)
        _set(self, "target", target)
        _set(self, "strength", strength)
        _set(self, "span", span)


class NeedDecl(Node):
    """`need NAME rate R decay R start X urge BEHAVIOUR [LEVEL] sated by B, …` (feedback)"""

    __slots__ = ("name", "rate", "decay", "start", "urge", "level", "sated", "span")
    name: Name
    rate: Quantity | None
    decay: Quantity | None
    start: Number | None
    urge: Name | None
    level: Number | None
    sated: tuple[Name, ...]
    span: Span

    def __init__(
        self,
        name: Name,
        rate: Quantity | None,
        decay: Quantity | None,
        start: Number | None,
        urge: Name | None,
        level: Number | None,
        sated: tuple[Name, ...],
        span: Span,
    ):
        _set(self, "name", name)
        _set(self, "rate", rate)
        _set(self, "decay", decay)
        _set(self, "start", start)
        _set(self, "urge", urge)
        _set(self, "level", level)
        _set(self, "sated", sated)
        _set(self, "span", span)


class FilterDecl(Node):
    __slots__ = ("name", "gains", "span")
    name: Name
    gains: tuple[Number, ...]
    span: Span

    def __init__(self, name: Name, gains: tuple[Number, ...], span: Span):
        _set(self, "name", name)
        _set(self, "gains", gains)
        _set(self, "span", span)


class Event(Node):
    """`at TIME <what>`; `kind` is select/release/look/drive/stop/set/tempo/rest/filter.

    `target` is the behaviour, action or filter name (None for `filter none`),
    `input` the input of `set`, `args` the numbers (or, for look/drive/set, the
    keyframed curves) that follow.
    """

    __slots__ = ("time", "kind", "target", "input", "args", "span")
    time: Quantity
    kind: str
    target: Name | None
    input: InputRef | None
    args: tuple[Union[Number, "Keys"], ...]
    span: Span

    def __init__(
        self,
        time: Quantity,
        kind: str,
        target: Name | None,
        input: InputRef | None,
        args: tuple[Union[Number, "Keys"], ...],
        span: Span,
    ):
        _set(self, "time", time)
        _set(self, "kind", kind)
        _set(self, "target", target)
        _set(self, "input", input)
        _set(self, "args", args)
        _set(self, "span", span)


class SceneDecl(Node):
    __slots__ = ("name", "events", "span")
    name: Name
    events: tuple[Event, ...]
    span: Span

    def __init__(self, name: Name, events: tuple[Event, ...], span: Span):
        _set(self, "name", name)
        _set(self, "events", events)
        _set(self, "span", span)


Decl = Union[Import, Robot, InputDecl, NoiseDecl, FunctionDecl, ActionDecl, BehaviourDecl, InhibitDecl, NeedDecl, FilterDecl, SceneDecl]


class Module(Node):
    __slots__ = ("path", "body", "span", "broken")
    path: str
    body: tuple[Decl, ...]
    span: Span
    # (keyword, name) of statements lost to a syntax error, e.g. ("action", "HAPPY FACE"):
    # the compiler does not call them unknown, which would only repeat the syntax error.
    broken: tuple[tuple[str, str], ...]

    def __init__(self, path: str, body: tuple[Decl, ...], span: Span, broken: tuple[tuple[str, str], ...] = ()):
        _set(self, "path", path)
        _set(self, "body", body)
        _set(self, "span", span)
        _set(self, "broken", broken)
