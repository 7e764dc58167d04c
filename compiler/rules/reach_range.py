"""W411 leaves-range: a mapping whose motion leaves the DOF's range.

LOW and HIGH inside the range say little: `(ARM, 0.1, 0.9, sin)` swings from
-0.7 to 0.9 because `sin` spans [-1, 1], and `HIGH = drive.forward +
drive.turn` reaches 2 at a full diagonal stick. The motor layer clamps such
motion flat against the limit. So this rule measures what the lowered
mapping actually reaches (`compiler/reach.py`, the runtime's own evaluator)
and says by how much it leaves the range. A mapping whose bounds (interval
arithmetic over its programs, `Meter.bound`) lie in the range cannot leave it
and is not measured: most of a program's mappings.
"""
from __future__ import annotations

from animotion.diagnostics import warning

from ..lint import rule
from ._support import lowered

TOLERANCE = 1e-6  # normalized units: rounding, not motion
# Motion centred on an input (`LOOKX - 0.06 .. LOOKX + 0.06`) presses a little
# against the limit when the stick is at its end: that is the head turned as far
# as it goes, and expected. Beyond this share of the travel it is a flattened
# scan or a saturated wheel, and worth a warning.
INPUT_MARGIN = 0.1


def _within(meter, a: int, d: int, lo: float, hi: float) -> bool:
    """Whether mapping (a, d) is bounded within what the rule allows (below, as `leaves_range`
    takes it: a reach read at some input values is allowed INPUT_MARGIN; half the tolerance
    spare for the roundings between)."""
    bound = meter.bound(a, d)
    if bound is None:
        return False
    allowed = INPUT_MARGIN * (hi - lo) if meter.inputs_of(a, d) else TOLERANCE
    return bound[0] >= lo - allowed + TOLERANCE / 2 and bound[1] <= hi + allowed - TOLERANCE / 2


def _inputs(at: dict[str, float]) -> str:
    return " with " + ", ".join(f"{k} = {v:g}" for k, v in at.items()) if at else ""


def _advice(reach) -> str:
    if reach.at_low or reach.at_high:
        return ("clamp the input-driven LOW / HIGH (e.g. `clamp(drive.forward + drive.turn, -1, 1)`),"
                " narrow the swing, or `# noqa: W411` when pressing against the limit is the point")
    return "keep FUNCTION in [0, 1] (e.g. rsin instead of sin) or narrow LOW..HIGH"


@rule("W411", "leaves-range", "a mapping whose reachable motion leaves the DOF's range")
def leaves_range(model, ctx):
    plan = ctx.plan
    if plan is None:  # the program has errors: nothing to measure
        return
    action_index = {n: i for i, n in enumerate(plan.action_names)}
    dof_index = {n: i for i, n in enumerate(plan.dof_names)}
    found = []
    for action in model.actions.values():
        if not model.defined_in_main(action):
            continue
        for m in action.maps:
            a, d = action_index.get(action.name.text), dof_index.get(m.dof.text)
            if a is not None and d is not None:
                found.append((m, a, d))
    meter = lowered(model, ctx).meter
    dof_lo, dof_hi = plan.dof_lo.tolist(), plan.dof_hi.tolist()
    # measured only where it may leave the range by more than it is allowed: the bounds hold
    # every value measuring could find, so a mapping bounded inside has nothing to report
    found = [(m, a, d) for m, a, d in found if not _within(meter, a, d, dof_lo[d], dof_hi[d])]
    reaches = meter.mappings([(a, d) for _, a, d in found]) if found else []
    for (m, a, d), reach in zip(found, reaches):
        if reach is None:
            continue
        lo, hi = dof_lo[d], dof_hi[d]
        below, above = lo - reach.low, reach.high - hi
        allowed_below = INPUT_MARGIN * (hi - lo) if reach.at_low else TOLERANCE
        allowed_above = INPUT_MARGIN * (hi - lo) if reach.at_high else TOLERANCE
        if below <= allowed_below and above <= allowed_above:
            continue
        parts = []
        if below > TOLERANCE:
            parts.append(f"down to {reach.low:.3g}{_inputs(reach.at_low)}, {below:.3g} below")
        if above > TOLERANCE:
            parts.append(f"up to {reach.high:.3g}{_inputs(reach.at_high)}, {above:.3g} above")
        yield warning(
            "W411",
            f"this mapping reaches {' and '.join(parts)} the range [{lo:g}, {hi:g}] of {m.dof.text}:"
            f" the motor layer clamps it there, flattening the motion; {_advice(reach)}",
            m.span,
        )
