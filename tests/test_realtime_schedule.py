"""The 1 kHz live step's heavy work comes one piece a frame.

A piece (evaluating a block of motion, a rebuild slice's fetch, building an evaluation
plan, switching the filter's bands) costs ~0.3-0.7 ms of a 1 ms frame; two in one frame
were what pushed a step past its budget.  Counted, not timed (timing lives in
benchmarks/runtime.py): a puppeteer's session, a command every 100 ms."""
from __future__ import annotations

import collections

import numpy as np
import pytest

from animotion.compiler import build
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime


@pytest.fixture(scope="module")
def pet():
    return build("pet.act").plan


def test_no_step_does_two_heavy_pieces_of_work(pet):
    rate = 1000.0
    rt = Runtime(pet, rate=rate, behaviour="CALM", filter="NERVOUS")
    rt.prime()
    evaluations, depth, plans = [0], [0], [0]
    compute_at, layout = rt.compute_at, rt.compositor._layout

    def counted_compute(t, out=None, before=None):
        evaluations[0] += 1
        depth[0] += 1
        try:
            return compute_at(t, out, before)
        finally:
            depth[0] -= 1

    def counted_layout(active, clocks):
        if depth[0] == 0 and (active.tobytes(), clocks) not in rt.compositor._layouts:
            plans[0] += 1  # a plan built on its own (foresight), not inside an evaluation
        return layout(active, clocks)

    rt.compute_at, rt.compositor._layout = counted_compute, counted_layout
    rng = np.random.default_rng(3)
    moods = ["HAPPY", "CALM", "NERVOUS", "SURPRISED", "SLEEPY", "AFRAID"]
    seen = collections.Counter()
    for i in range(4000):
        if i and i % 100 == 0:
            k = (i // 100) % 3
            rt.command(C.Select(moods[(i // 300) % len(moods)]) if k == 0 else
                       C.Look(float(rng.uniform(0.2, 0.8)), 0.5) if k == 1 else
                       C.Drive(float(rng.uniform(-0.5, 0.5)), 0.1))
        evaluations[0] = plans[0] = 0
        pending = rt._stream.switch_frame is not None
        y = rt.step()
        switched = pending and rt._stream.switch_frame is None
        work = evaluations[0] + plans[0]
        assert work <= 1, (i, evaluations[0], plans[0])
        assert not (switched and work), (i, "the switch frame did more")
        seen["evaluations"] += evaluations[0]
        seen["plans"] += plans[0]
        seen["switches"] += switched
        assert np.isfinite(y).all()
    # the work was there to be spread: blocks, rebuild slices, foreseen plans, switches
    assert seen["evaluations"] > 400 and seen["plans"] > 10 and seen["switches"] >= 30, seen
