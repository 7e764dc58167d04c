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
