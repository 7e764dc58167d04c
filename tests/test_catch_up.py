"""Runtime.catch_up: a show's late joiner reaches the show's present without computing the
frames before it, in exactly the state of a runtime stepped there all along (every later
frame equal within 1e-9, the next command's blend included), at a cost that does not grow
with the show's length."""
from __future__ import annotations

import numpy as np
import pytest

from animotion.compiler import build, compile_source
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime

from conftest import PAPER

# (show time, command): a cluster early on, a quiet stretch, then a late cluster whose
# commands come closer together than a blend (0.5 s), the last at 9.8 s
LOG = [(0.0, C.Select("ALIVE")), (0.0, C.Select("HAPPY")), (0.5, C.Drive(0.6, 0.2)), (1.2, C.Select("SAD")),
       (2.0, C.Look(0.3, 0.6)), (3.0, C.Stop()), (3.0, C.Release("SAD")), (8.9, C.Select("CUTE")),
       (9.3, C.Look(0.7, 0.4)), (9.8, C.Drive(0.4, 0.0))]
AFTER = 300  # frames compared after the catch-up


@pytest.fixture(scope="module")
def pet():
    return build("pet.act").plan


@pytest.fixture(scope="module")
def unfiltered():
    source = "\n".join(ln for ln in PAPER.splitlines() if not ln.lstrip().startswith("filter "))
    plan = compile_source(source, "paper.act").plan
    assert plan.filter_names == []
    return plan


def session(plan, rate: float, filter: str | None = None, log=LOG) -> Runtime:
    rt = Runtime(plan, rate=rate, seed=3, filter=filter)
    names = set(plan.behaviour_names)
    for t, cmd in log:
        if not isinstance(cmd, (C.Select, C.Release)) or cmd.behaviour in names:
            rt.command_at(cmd, t)
    return rt


def counting_steps(rt: Runtime) -> list[int]:
    """The frames `rt.step()` is called at from now on (catch_up's own steps included)."""
    calls: list[int] = []
    step = rt.step

    def counted(dt=None):
        calls.append(rt.frame)
        return step(dt)

    rt.step = counted
    return calls


def stepped_to(rt: Runtime, n: int) -> Runtime:
    while rt.frame < n:
        rt.step()
    return rt


def assert_same_from_here(a: Runtime, b: Runtime, command: C.Command | None = None) -> None:
    """The next AFTER frames of a and b agree within 1e-9 (a live command half way, if given:
    its switch blends from what each had before)."""
    assert a.frame == b.frame and a.time == b.time
    ya, yb = [], []
    for i in range(AFTER):
        if command is not None and i == AFTER // 2:
            a.command(command)
            b.command(command)
        ya.append(a.step())
        yb.append(b.step())
    ya, yb = np.array(ya), np.array(yb)
    assert np.isfinite(ya).all()
    np.testing.assert_allclose(ya, yb, rtol=0, atol=1e-9)
    assert np.abs(np.diff(yb, axis=0)).max() > 1e-4  # the frames compared move


@pytest.mark.parametrize("rate", [30.0, 100.0, 250.0])
@pytest.mark.parametrize("filter", [None, "NERVOUS", "LUGUBRIOUS"])  # LUGUBRIOUS: the low bands, 8.5 s of memory
@pytest.mark.parametrize("at", [7.5, 10.1, 14.0])  # in the quiet stretch, inside the late cluster, after it
def test_catch_up_is_the_state_stepping_reaches(pet, rate, filter, at):
    n = int(at * rate)
    a, b = session(pet, rate, filter), stepped_to(session(pet, rate, filter), n)
    steps = counting_steps(a)
    a.catch_up(n)
    assert a.frame == n
    # it started afresh after the last quiet stretch: never from the start of the show
    assert not steps or steps[0] > 3.5 * rate, steps[:3]
    if at == 7.5:  # nothing under way since 3 s: no step at all
        assert steps == []
    assert_same_from_here(a, b, C.Select("SURPRISED"))


def test_at_1khz_with_its_staged_rebuilds(pet):
    n = int(10.1 * 1000.0)  # inside the late cluster: its rebuilds' slices and staged fetches on the way
    a, b = session(pet, 1000.0, "LUGUBRIOUS"), stepped_to(session(pet, 1000.0, "LUGUBRIOUS"), n)
    a.catch_up(n)
    assert_same_from_here(a, b, C.Select("SURPRISED"))


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_a_filter_chosen_by_command_and_a_drive_firing_on_the_way(pet, rate):
    # the global filter blended in by a command, the BOREDOM drive firing by itself (derived events)
    log = LOG[:7] + [(4.0, C.SetFilter("LUGUBRIOUS"))]
    n = int(40.0 * rate)
    a, b = session(pet, rate, log=log), stepped_to(session(pet, rate, log=log), n)
    derived = [e for e in b.timeline.events if e.derived]
    assert derived, "the drive fired on the way"
    a.catch_up(n)
    assert_same_from_here(a, b, C.Look(0.2, 0.8))


def test_without_a_filter_it_jumps(unfiltered):
    log = [(0.0, C.Select("HAPPY")), (4.0, C.Look(0.3, 0.6)), (5.5, C.Select("SAD"))]
    for rate in (30.0, 100.0):
        n = int(5.6 * rate)  # just after the last command: still no step needed
        a, b = session(unfiltered, rate, log=log), stepped_to(session(unfiltered, rate, log=log), n)
        steps = counting_steps(a)
        a.catch_up(n)
        assert steps == []
        assert_same_from_here(a, b, C.Release("SAD"))


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_a_stall_mid_run_with_a_command_under_way(pet, rate):
    """A running robot that stalls: a live command's blend is under way when it catches up."""
    a, b = session(pet, rate, "LUGUBRIOUS"), session(pet, rate, "LUGUBRIOUS")
    k = int(11.0 * rate)
    for rt in (a, b):
        stepped_to(rt, k)
        rt.command(C.Select("SURPRISED"))  # at once: its switch and blend start at the next frame
        rt.step()
    for n in (k + 3, k + int(0.3 * rate), k + int(2.0 * rate)):  # inside its blend, and well after it
        a.catch_up(n)
        stepped_to(b, n)
        assert a.frame == b.frame == n
    assert_same_from_here(a, b, C.Release("SURPRISED"))


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_its_cost_does_not_grow_with_the_show(pet, rate):
    """Steps taken to catch up: the same 20 s into a show as 10 minutes into it."""
    def steps_to(at: float) -> int:
        rt = session(pet, rate, "NERVOUS", log=LOG[:7] + [(at - 0.3, C.Look(0.2, 0.2))])  # a command just before
        steps = counting_steps(rt)
        rt.catch_up(int(at * rate))
        return len(steps)

    short, long = steps_to(20.0), steps_to(600.0)
    assert 0 < short <= 0.3 * rate + 2 and long == short


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_a_late_command_then_a_stall(pet, rate):
    """A show robot applies a command that came late at its show time: frames already computed
    went without it, and the filter's past keeps them so. A stall soon after is stepped."""
    a, b = session(pet, rate, "LUGUBRIOUS"), session(pet, rate, "LUGUBRIOUS")  # low bands: a long memory
    k = int(11.0 * rate)
    for rt in (a, b):
        stepped_to(rt, k)
        rt.command_at(C.Select("SURPRISED"), (k - 0.8 * rate) / rate)  # 0.8 s late
        rt.step()
    n = k + int(3.0 * rate)  # past its blend, within the filter's memory of the frames without it
    a.catch_up(n)
    stepped_to(b, n)
    assert_same_from_here(a, b, C.Release("SURPRISED"))
