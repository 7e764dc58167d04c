"""The one check every number written in a program goes through: finite, then within its bound.

The bounds themselves live in `runtime/bounds.py` (Plan.load checks the same
ones); this turns a violation into a located diagnostic.
"""
from __future__ import annotations

import math

from animotion.diagnostics import DiagnosticBag
from animotion.dsl import ast
from animotion.runtime.bounds import Bound


def check_number(bag: DiagnosticBag, n: ast.Number | ast.Quantity, bound: Bound, what: str,
                 low: tuple[str, str] | None = None) -> bool:
    """True when `n` is finite and inside `bound`; else report and return False.

    `low` = (code, message) for a value on the wrong side of the lower end (≤ 0,
    or negative): those keep their long-standing codes (E303 a tempo ≤ 0, …);
    everything else outside the bound is E324, naming the bound.
    """
    v = n.value
    if not math.isfinite(v):
        bag.error("E316", f"{what}: this number is too large to be a finite number", n.span)
        return False
    if bound.contains(v):
        return True
    if bound.lo > 0:
        below = v <= 0
    else:
        below = v <= bound.lo if bound.open_lo else v < bound.lo
    if low is not None and below:
        bag.error(low[0], low[1], n.span)
    else:
        bag.error("E324", f"{what} must be {bound.describe()} (see the bounds in docs/language.md)", n.span)
    return False
