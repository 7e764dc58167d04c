"""Evaluation plans built ahead in quiet frames (Runtime._foresee): the step that takes a
live Select in finds its plan built, and nothing the runtime outputs changes."""
from __future__ import annotations

import numpy as np
import pytest

from animotion.compiler import build
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime


@pytest.fixture(scope="module")
def pet():
    return build("pet.act").plan


def _session(plan, foresee: bool, monkeypatch) -> tuple[np.ndarray, list[int]]:
    """1 kHz, filter on, a Select or a Look every 150 ms; per command, the plans its step built."""
    with monkeypatch.context() as m:
        if not foresee:
            m.setattr(Runtime, "_foresee", lambda self, n, t0: None)
        rt = Runtime(plan, rate=1000.0, behaviour="CALM", filter="NERVOUS")
        rt.prime()
        out, built = [], []
        cmds = [C.Select("HAPPY"), C.Look(0.3, 0.6), C.Select("SURPRISED"), C.Select("SLEEPY"), C.Look(0.7, 0.4)]
        before = 0
        for i in range(900):
            if i and i % 150 == 0:
                before = rt.compositor.plans_built
                rt.command(cmds[i // 150 - 1])
            out.append(rt.step())
            # the steps that take the command in: its own, and the lead_frames after it
            # (at 1 kHz the command acts then, its block evaluated in stages before)
            if i > 150 and i % 150 == rt.lead_frames:
                built.append(rt.compositor.plans_built - before)
        return np.array(out), built


def test_a_select_finds_its_plan_built_and_the_output_is_unchanged(pet, monkeypatch):
    y, built = _session(pet, True, monkeypatch)
    y0, built0 = _session(pet, False, monkeypatch)
    assert np.array_equal(y, y0)  # plans are a cache: bit-identical
    assert np.isfinite(y).all()
    # without foresight each Select's step builds its crossfade's plan; with it, none does
    assert sum(built0[k] for k in (0, 2, 3)) >= 2, built0
    assert [built[k] for k in (0, 2, 3)] == [0, 0, 0], built


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_catch_up_reaches_the_state_stepping_reaches(pet, rate):
    """A show's late joiner: catch_up(n) (no plans foreseen on the way) leaves the runtime
    where n steps do -- every frame after it bit-identical, commands on the way included."""
    def session():
        rt = Runtime(pet, rate=rate, seed=3)
        for t, cmd in [(0.0, C.Select("HAPPY")), (0.5, C.Drive(0.6, 0.2)), (1.2, C.Select("SAD")), (2.0, C.Look(0.3, 0.6))]:
            rt.command_at(cmd, t)
        return rt
    a, b = session(), session()
    n = int(2.5 * rate)
    a.catch_up(n)
    for _ in range(n):
        b.step()
    assert a.frame == b.frame == n
    np.testing.assert_array_equal(np.array([a.step() for _ in range(60)]), np.array([b.step() for _ in range(60)]))
