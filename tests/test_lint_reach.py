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
