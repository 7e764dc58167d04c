"""The C form of every operation in the runtime's op registry (runtime/ops.py).

Keyed by op name so that a new op cannot be forgotten: `c_expression` raises
for an op without a C form, and a test checks that the two tables match and
that each form computes what the numpy kernel computes. The helpers named here
(`anim_rsin` …) are defined in `c/anim_core.c`.

Placeholders: {a} {b} {c} are argument registers (or, for `table` ops, {index}
is the noise table / trigger and {b} the argument register); {const} is the
constant's C literal; {shape} calls the trigger's shape program.
"""
from __future__ import annotations

import math

from animotion.runtime.ops import OPS, OpSpec

C_FORMS: dict[str, str] = {
    "const": "{const}",
    "time": "t",
    "input": "in[{index}]",
    "noise": "anim_noise({index}, {b})",
    "trigger": "{shape}(anim_trig_phase({index}, {b}), in)",
    "neg": "-{a}",
    "abs": "anim_abs({a})",
    "rsin": "anim_rsin({a})",
    "rcos": "anim_rcos({a})",
    "sin": "anim_sin1({a})",
    "cos": "anim_cos1({a})",
    "smoothstep": "anim_smoothstep({a})",
    "ease_in": "anim_ease_in({a})",
    "ease_out": "anim_ease_out({a})",
    "frac": "anim_frac({a})",
    "add": "{a} + {b}",
    "sub": "{a} - {b}",
    "mul": "{a} * {b}",
    "div": "anim_div({a}, {b})",
    "min": "anim_min({a}, {b})",
    "max": "anim_max({a}, {b})",
    "clamp": "anim_clamp({a}, {b}, {c})",
    "mix": "anim_mix({a}, {b}, {c})",
}

FLT_MAX = 3.4028234663852886e38


def c_float(x: float) -> str:
    """A C float literal for x (rounded to single precision; ±inf where it overflows)."""
    x = float(x)
    if math.isnan(x):
        return "(0.0f / 0.0f)"
    if abs(x) > FLT_MAX:
        return "HUGE_VALF" if x > 0 else "(-HUGE_VALF)"
    return f"{x:.9e}f"


def c_expression(spec: OpSpec, a: int, b: int, c: int, *, consts, shape: str = "") -> str:
    """The right-hand side of `r{dst} = …;` for one instruction (op, dst, a, b, c)."""
    try:
        form = C_FORMS[spec.name]
    except KeyError:
        raise NotImplementedError(f"operation {spec.name!r} has no C form (add it to codegen/c_ops.py)") from None
    if spec.kind in ("unary", "binary", "ternary"):
        return form.format(a=f"r{a}", b=f"r{b}", c=f"r{c}")
    if spec.kind == "const":
        return form.format(const=c_float(consts[a]))
    return form.format(index=a, b=f"r{b}", shape=shape)


def missing_forms() -> list[str]:
    """Ops of the registry without a C form (must be empty)."""
    return [op.name for op in OPS if op.name not in C_FORMS]
