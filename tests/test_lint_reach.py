"""W411's reaches measured together (`Meter.mappings`, one Batch) are each mapping's own measure."""
from __future__ import annotations

from pathlib import Path

import pytest

from animotion.compiler import compile_file
from animotion.compiler.reach import Meter

ROOT = Path(__file__).resolve().parent.parent
FILES = sorted([*ROOT.glob("library/*.act"), *ROOT.glob("tests/golden/**/*.act")])


def _as_tuple(r):
    return None if r is None else (repr(r.low), repr(r.high), r.at_low, r.at_high)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_mappings_measured_together_are_each_ones_measure(path):
    plan = compile_file(path).plan
    if plan is None:
        pytest.skip("does not compile")
    pairs = [(a, d) for a in range(len(plan.action_names)) for d in range(len(plan.dof_names))]
    together = Meter(plan).mappings(pairs)
    one = Meter(plan)
    alone = [one.mapping(a, d) for a, d in pairs]
    assert [_as_tuple(r) for r in together] == [_as_tuple(r) for r in alone]
    assert sum(r is not None for r in together) >= 1


def test_a_swept_mappings_input_free_function_runs_once_in_the_batch():
    """pet.act's head follows gaze.x in LOW and HIGH: its function, which reads no input, is run
    with the batch (not once per corner of the sweep), and the reach is the same."""
    plan = compile_file(ROOT / "library" / "pet.act").plan
    a, d = plan.action_names.index("NEUTRAL HEAD"), plan.dof_names.index("HEADYAW")
    meter = Meter(plan)
    low, high, fn = meter._programs(a, d)
    assert meter.channels(low) and not meter.channels(fn)
    together = meter.mappings([(a, d), (a, plan.dof_names.index("HEADPITCH"))])[0]
    assert meter._key(fn) in meter._values
    assert _as_tuple(together) == _as_tuple(Meter(plan).mapping(a, d))


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_a_mappings_bounds_hold_every_value_it_measures(path):
    """W411 measures only the mappings whose bounds (`Meter.bound`) may leave the range: sound
    only if the bounds hold what measuring finds, which is checked here for every mapping."""
    plan = compile_file(path).plan
    if plan is None:
        pytest.skip("does not compile")
    meter = Meter(plan)
    bounded = 0
    for a in range(len(plan.action_names)):
        for d in range(len(plan.dof_names)):
            reach, bound = meter.mapping(a, d), meter.bound(a, d)
            if reach is None:
                assert bound is None
            elif bound is not None:
                bounded += 1
                assert bound[0] <= reach.low and reach.high <= bound[1], (plan.action_names[a], plan.dof_names[d])
    assert bounded or path.name not in ("pet.act", "lamp.act")


OPS_PROGRAM = """
robot r {
    dof A absolute
    dof W relative
}
input my.level default 0.3
noise N seed 4
function F = mix(N(t / 3), rsin(t), smoothstep(frac(t / 7)))
action B {
    (A, 0.1, 0.9, clamp(F * 1.4 - 0.2, 0, 1))
    (W, -0.5 * abs(sin(t)), 0.5, min(max(ease_in(t / 50), cos(t) / 3), ease_out(my.level)))
}
action C {
    (A, my.level, 1, -(N(t) - 1) / (2 + my.level) + 1e16 * rcos(t) - 1e16 * rcos(t))
    (W, 0, 1, trigger(rsin(t) * my.level, rate 0.5 /s, gap 1 s, length 1 s))
}
behaviour D {
    [B, 0.5]
    [C, 0.5]
}
"""


def test_bounds_hold_through_every_op():
    """Each op's interval (and the widening for rounding: `1e16 * rcos(t) - 1e16 * rcos(t)` is
    not 0 in floating point) holds the values measured."""
    from animotion.compiler import compile_source

    result = compile_source(OPS_PROGRAM, "ops.act")
    assert result.plan is not None, result.diagnostics
    plan, meter = result.plan, Meter(result.plan)
    for a in range(len(plan.action_names)):
        for d in range(len(plan.dof_names)):
            reach, bound = meter.mapping(a, d), meter.bound(a, d)
            assert bound is not None and bound[0] <= reach.low and reach.high <= bound[1]
