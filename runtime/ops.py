"""The registry of operations a compiled FUNCTION / LOW / HIGH program may use.

Expressions are never `eval`ed: the compiler lowers each one to a short list of
register instructions ``(op, dst, a, b, c)`` whose opcodes index ``OPS`` below.
A plan stores the op *names* it was compiled against, so a plan file stays
readable when ops are added here (new ops go at the end).

Operand meaning by ``kind``:

==========  =====================================================
kind        operands
==========  =====================================================
``const``   a = index into the plan's constant pool
``time``    (none) — the program's time variable: an action's phase,
            or ``u`` in [0, 1) inside a trigger shape
``input``   a = input channel index
``table``   a = noise table / trigger / keyframed curve index, b = argument register
``unary``   a = argument register
``binary``  a, b = argument registers
``ternary`` a, b, c = argument registers
==========  =====================================================
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from animotion.records import Frozen, _set


class OpSpec(Frozen):
    __slots__ = ("name", "kind", "fn", "doc")
    name: str
    kind: str
    fn: Callable | None  # for unary/binary/ternary ops: the numpy kernel
    doc: str

    def __init__(self, name: str, kind: str, fn: Callable | None = None, doc: str = ""):
        _set(self, "name", name)
        _set(self, "kind", kind)
        _set(self, "fn", fn)
        _set(self, "doc", doc)


def _raised(fn, x):
    # (1 + fn(2πx)) / 2 computed in place: this is the hottest kernel of a render
    y = np.multiply(x, 2.0 * np.pi)
    if y.ndim == 0:  # a scalar (constant folding): nothing to do in place
        return 0.5 + 0.5 * fn(y)
    fn(y, out=y)
    y *= 0.5
    y += 0.5
    return y


def _rsin(x):
    return _raised(np.sin, x)


def _rcos(x):
    return _raised(np.cos, x)


def _unit(x):
    return np.minimum(np.maximum(x, 0.0), 1.0)  # np.clip's values in half its time (a hot kernel)


def _smoothstep(x):
    u = _unit(x)
    return u * u * (3.0 - 2.0 * u)


def _ease_in(x):
    u = _unit(x)
    return u * u


def _ease_out(x):
    u = _unit(x)
    return u * (2.0 - u)


def _div(a, b):
    # Division by zero yields 0, not inf/NaN: nothing non-finite may reach a motor.
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.divide(a, b)
    return np.where(b == 0.0, 0.0, q)


def _frac(x):
    return x - np.floor(x)


def _mix(a, b, t):
    return a + (b - a) * t


def _clamp(x, lo, hi):
    return np.minimum(np.maximum(x, lo), hi)


OPS: tuple[OpSpec, ...] = (
    OpSpec("const", "const", doc="a constant"),
    OpSpec("time", "time", doc="the local time t (seconds of phase)"),
    OpSpec("input", "input", doc="a live input channel"),
    OpSpec("noise", "table", doc="periodic gradient noise in [0,1], 0.5 at integers"),
    OpSpec("trigger", "table", doc="random-triggered shape (Poisson events with a gap)"),
    OpSpec("neg", "unary", np.negative),
    OpSpec("abs", "unary", np.abs),
    OpSpec("rsin", "unary", _rsin, "(1 + sin 2πx) / 2"),
    OpSpec("rcos", "unary", _rcos, "(1 + cos 2πx) / 2"),
    OpSpec("sin", "unary", lambda x: np.sin(2.0 * np.pi * x), "sin 2πx (period 1)"),
    OpSpec("cos", "unary", lambda x: np.cos(2.0 * np.pi * x), "cos 2πx (period 1)"),
    OpSpec("smoothstep", "unary", _smoothstep, "3u² − 2u³ on u = clamp(x, 0, 1)"),
    OpSpec("ease_in", "unary", _ease_in, "u² on u = clamp(x, 0, 1)"),
    OpSpec("ease_out", "unary", _ease_out, "1 − (1 − u)² on u = clamp(x, 0, 1)"),
    OpSpec("frac", "unary", _frac, "x − floor(x)"),
    OpSpec("add", "binary", np.add),
    OpSpec("sub", "binary", np.subtract),
    OpSpec("mul", "binary", np.multiply),
    OpSpec("div", "binary", _div, "a / b, 0 where b = 0"),
    OpSpec("min", "binary", np.minimum),
    OpSpec("max", "binary", np.maximum),
    OpSpec("clamp", "ternary", _clamp, "clamp(x, lo, hi)"),
    OpSpec("mix", "ternary", _mix, "mix(a, b, t) = a + (b − a)·t"),
    OpSpec("keys", "table", doc="a keyframed curve (monotone cubic Hermite, runtime/keyframes.py)"),
)

OP_INDEX: dict[str, int] = {op.name: i for i, op in enumerate(OPS)}

# Built-in functions callable by name in the language, with their arity. Names
# bound to a table op (noise tables, triggers) are declared by the program.
CALLABLE: dict[str, int] = {
    op.name: {"unary": 1, "binary": 2, "ternary": 3}[op.kind]
    for op in OPS
    if op.kind in ("unary", "binary", "ternary") and op.name not in ("neg", "add", "sub", "mul", "div")
}

# Built-ins that mean f(t) when written as a bare name: `(NECK, 0, 1, rsin)`.
PERIODIC = ("rsin", "rcos", "sin", "cos")
