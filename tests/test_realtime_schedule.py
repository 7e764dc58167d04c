"""The 1 kHz live step's heavy work comes in small pieces, spread over frames.

Evaluating a block of motion (or a rebuild's fetch of the filter's look-ahead) costs
~0.3-0.7 ms of a 1 ms frame, and building an evaluation plan ~0.3 ms; two in one frame
were what pushed a step past its budget.  At 1 kHz a live command acts `lead_frames`
after the frame it follows, every evaluation runs in stages (runtime/staged.py), and a
frame does at most one other piece.  Counted, not timed (timing lives in
benchmarks/runtime.py): a puppeteer's session, a command every 100 ms."""
from __future__ import annotations

import collections

import numpy as np
import pytest

from animotion.compiler import build
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime
from animotion.runtime.realtime import is_glibc


@pytest.fixture(scope="module")
def pet():
    return build("pet.act").plan


def test_no_step_evaluates_at_once_or_does_two_pieces_of_work(pet):
    rate = 1000.0
    rt = Runtime(pet, rate=rate, behaviour="CALM", filter="NERVOUS")
    assert rt.lead_frames == 8
    rt.prime()
    step, depth = [0], [0]
    seen = collections.Counter()
    at_once: list[int] = []
    staged, layout_staged = rt.compute_staged, rt.compositor._layout_staged

    def counted_evaluation(t, out=None, before=None):
        began = step[0]
        depth[0] += 1
        try:
            result = yield from staged(t, out, before)
        finally:
            depth[0] -= 1
        seen["evaluations"] += 1
        seen["spread"] += step[0] > began
        if step[0] == began:
            at_once.append(began)
        return result

    plans = [0]
    builds: list[tuple[int, int]] = []  # (step it began in, step it was done in) of each new plan

    def counted_layout_staged(active, clocks):
        new, began, alone = (active.tobytes(), clocks) not in rt.compositor._layouts, step[0], depth[0] == 0
        lay = yield from layout_staged(active, clocks)
        if new:
            builds.append((began, step[0]))
            if alone:
                plans[0] += 1  # a plan built on its own (foresight), not inside an evaluation
        return lay

    rt.compute_staged, rt.compositor._layout_staged = counted_evaluation, counted_layout_staged
    rng = np.random.default_rng(3)
    moods = ["HAPPY", "CALM", "NERVOUS", "SURPRISED", "SLEEPY", "AFRAID"]
    for i in range(4000):
        step[0] = i
        if i and i % 100 == 0:
            k = (i // 100) % 3
            rt.command(C.Select(moods[(i // 300) % len(moods)]) if k == 0 else
                       C.Look(float(rng.uniform(0.2, 0.8)), 0.5) if k == 1 else
                       C.Drive(float(rng.uniform(-0.5, 0.5)), 0.1))
        plans[0] = 0
        pending = rt._stream.switch_frame is not None
        y = rt.step()
        assert plans[0] <= 1, (i, plans[0])
        if pending and rt._stream.switch_frame is None:
            seen["switches"] += 1
            assert plans[0] == 0, (i, "the switch frame built a plan")
        seen["plans"] += plans[0]
        assert np.isfinite(y).all()
    assert at_once == [], at_once  # every block and every fetch of the look-ahead was spread
    # new plans were built in stages, spread over the steps' spare time (a big one is ~1.7 ms
    # of work: a step runs the stages that fit STAGE_BUDGET of its frame, so small ones fit one)
    assert sum(done > began for began, done in builds) >= 10, builds
    # the work was there to be spread: blocks, rebuild fetches, foreseen plans, switches
    assert seen["spread"] > 300 and seen["plans"] > 10 and seen["switches"] >= 30, seen


def test_a_plan_built_in_stages_pauses_every_few_programs_and_is_the_plan_built_at_once(pet):
    """Compositor.build_plan_staged pauses at least every BUILD_STAGE programs (and every 8
    actions), and what it builds is what `_Layout(...)` builds at once: the same evaluations,
    rows, slots and merged program nodes."""
    from animotion.runtime.compositor import _Layout
    from animotion.runtime.programs import BUILD_STAGE
    from animotion.runtime.staged import Staged

    rt = Runtime(pet, rate=1000.0, behaviour="CALM", filter="NERVOUS")
    comp = rt.compositor
    active = np.arange(pet.n_actions, dtype=np.intp)  # every action: the biggest plan this program has
    key = (active, tuple((1.0, 1) for _ in active))
    assert not comp.has_plan(key)
    job = Staged(comp.build_plan_staged(key))
    while not job.advance():
        pass
    assert comp.has_plan(key)
    lay = comp._layouts[(active.tobytes(), key[1])]
    whole = _Layout(comp, active, key[1])
    assert job.stages >= len(lay.evals) // BUILD_STAGE + len(active) // 8, (job.stages, len(lay.evals))
    assert lay.evals == whole.evals and lay.batch.nodes == whole.batch.nodes and lay.batch.outputs == whole.batch.outputs
    for name in ("func", "col", "low", "span", "var_rows", "low_rows", "low_evals", "high_rows", "high_evals", "dofs", "slots"):
        assert np.array_equal(getattr(lay, name), getattr(whole, name), equal_nan=True), name


UNFILTERED = """
robot r {
    dof NECK absolute rest 0.6
    dof HEADYAW absolute rest 0.5
}
noise N1 seed 1
action CALMLY { (NECK, 0.55, 0.75, N1) }
action BOB tempo 2 { (NECK, 0.4, 0.8, rsin), (HEADYAW, gaze.x - 0.1, gaze.x + 0.1, N1) }
behaviour CALM group mood { [CALMLY, 1.0] }
behaviour HAPPY group mood rise 0.4 s { [BOB, 1.0] }
"""


def _unfiltered():
    from animotion.compiler import compile_source

    result = compile_source(UNFILTERED, "<unfiltered>")
    assert result.plan is not None and not result.plan.filter_names, [d.message for d in result.diagnostics]
    return result.plan


@pytest.mark.parametrize("filt", ["NERVOUS", None])
def test_a_live_command_acts_lead_frames_later_and_equals_one_given_for_then(pet, filt):
    """command() at 1 kHz = command_at() for the time lead_frames after the last frame, with
    a filter (the bands on the grid) and in a program without one (no filter stream)."""
    plan = pet if filt else _unfiltered()
    make = lambda: Runtime(plan, rate=1000.0, behaviour="CALM", filter=filt)  # noqa: E731
    a, b = make(), make()
    assert a.lead_frames == 8
    ya, yb = [], []
    for i in range(1500):
        if i == 700:
            a.command(C.Select("HAPPY"))
            b.command_at(C.Select("HAPPY"), (699 + b.lead_frames) / 1000.0)
        if i == 900:
            a.command(C.Look(0.2, 0.5))
            b.command_at(C.Look(0.2, 0.5), (899 + b.lead_frames) / 1000.0)
        ya.append(a.step())
        yb.append(b.step())
    ya, yb = np.array(ya), np.array(yb)
    np.testing.assert_array_equal(ya, yb)
    # stepwise equals batch (the batch has no lead: its events carry their times)
    rt = make()
    rt.command_at(C.Select("HAPPY"), (699 + rt.lead_frames) / 1000.0)
    rt.command_at(C.Look(0.2, 0.5), (899 + rt.lead_frames) / 1000.0)
    np.testing.assert_allclose(rt.render_frames(1500).values, ya, atol=1e-9, rtol=0)
    # and nothing moved before then: the frames up to the command's time are the unchanged run's
    c = make()
    yc = np.array([c.step() for _ in range(1500)])
    first = 699 + a.lead_frames  # the first frame that sees it (at its own time: no change yet)
    np.testing.assert_array_equal(ya[:first], yc[:first])
    assert np.abs(ya[first + 20:] - yc[first + 20:]).max() > 1e-3  # then it acts


def test_a_live_session_freezes_its_heap_out_of_the_collectors_reach():
    """After freeze_heap() a full collection no longer walks the program's objects (it took
    ~70 ms for pet.act's ~40 k: seventy frames at 1 kHz).  In a subprocess: freezing is
    process-wide, and a test process must not keep its garbage."""
    import subprocess
    import sys

    code = (
        "import gc\n"
        "from animotion.compiler import build\n"
        "from animotion.runtime.engine import Runtime\n"
        "from animotion.runtime.realtime import freeze_heap\n"
        "rt = Runtime(build('pet.act').plan, rate=1000.0, behaviour='CALM', filter='NERVOUS')\n"
        "rt.prime()\n"
        "before = len(gc.get_objects())\n"
        "freeze_heap()\n"
        "print(before, gc.get_freeze_count(), len(gc.get_objects()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    before, frozen, left = map(int, out)
    assert before > 10_000 and frozen >= 0.9 * before and left < 0.01 * before, out


@pytest.mark.skipif(not is_glibc(), reason="keep_heap() tunes glibc's allocator; elsewhere it does nothing")
def test_keep_heap_reuses_freed_blocks_without_page_faults_and_still_returns_huge_ones():
    """glibc maps each big block on its own and trims the heap's top when over twice its
    threshold is free, so the temporaries a frame or a render block frees together are faulted
    in again page by page next time (a 1 h render faulted ~730 MB that way; this test's
    pattern faults ~60 k pages without keep_heap()).  After keep_heap(), 30 rounds of eight
    1 MiB blocks alive together fault in less than one block's pages, and a block over
    KEEP_MMAP_ABOVE still goes back to the kernel when freed (the peak memory is unchanged).
    In a subprocess: the allocator's settings are process-wide."""
    import subprocess
    import sys

    code = (
        "import resource, numpy as np\n"
        "from animotion.runtime.realtime import keep_heap, KEEP_MMAP_ABOVE\n"
        "ok = keep_heap()\n"
        "def rss():\n"
        "    return int(open('/proc/self/statm').read().split()[1]) * resource.getpagesize()\n"
        "def round_():\n"
        "    blocks = [np.ones(1 << 17) for _ in range(8)]\n"
        "    for b in blocks:\n"
        "        b += 1.0\n"
        "for _ in range(3):\n"
        "    round_()\n"
        "f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "for _ in range(30):\n"
        "    round_()\n"
        "faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0\n"
        "r0 = rss(); big = np.ones(2 * KEEP_MMAP_ABOVE // 8); r1 = rss(); del big; r2 = rss()\n"
        "print(ok, faults, (1 << 20) // resource.getpagesize(), r1 - r0, r2 - r0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    ok, faults, block_pages, grown, left = out[0] == "True", *map(int, out[1:])
    assert ok, out
    assert faults < block_pages, f"{faults} minor faults over 30 rounds of eight blocks of {block_pages} pages"
    big = 2 * (32 << 20)
    assert grown > 0.9 * big and left < 0.1 * big, out


@pytest.mark.parametrize("when", [float("nan"), float("inf"), -float("inf")])
def test_a_command_at_a_time_that_is_no_number_is_refused_and_the_run_goes_on(pet, when):
    """A show's log arrives over the network: a NaN or infinite show time is a clear
    CommandError (the robot skips that entry, animotion/show/log.py), not a crash."""
    from animotion.diagnostics import CommandError

    rt = Runtime(pet, rate=1000.0, behaviour="CALM", filter="NERVOUS")
    for _ in range(50):
        rt.step()
    with pytest.raises(CommandError, match="finite"):
        rt.command_at(C.Select("HAPPY"), when)
    frames = np.array([rt.step() for _ in range(200)])
    assert np.isfinite(frames).all()


def _python(code: str) -> list[str]:
    """Run `code` in a fresh interpreter (the collector's settings are process-wide) and
    return its printed words."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()


def test_a_live_heap_collects_between_frames_after_a_quiet_one_and_gives_the_collector_back():
    """LiveHeap: automatic collection off from start(); idle() collects the young
    generations once `young_every` s have passed, after a quiet frame (a step under a
    quarter of a period), or after twice that whatever the frames; everything every
    `full_every` s; stop() turns automatic collection back on. A cycle made meanwhile is
    collected by the next idle() collection (its weak reference goes dead then, not before)."""
    out = _python(
        "import gc, weakref\n"
        "from animotion.runtime.realtime import LiveHeap\n"
        "now = [0.0]\n"
        "class Cycle:\n"
        "    pass\n"
        "def cycle():\n"
        "    c = Cycle(); c.me = c; r = weakref.ref(c); del c; return r\n"
        "heap = LiveHeap(0.001, young_every=1.0, full_every=10.0, clock=lambda: now[0])\n"
        "print(heap.idle(), gc.isenabled())\n"  # not started: nothing, automatic on
        "heap.start()\n"
        "print(gc.isenabled())\n"
        "r = cycle()\n"
        "for _ in range(5000):\n"
        "    [[] for _ in range(3)]\n"  # allocations that would have triggered collections
        "print(r() is not None, heap.idle(0.0))\n"  # not due yet
        "now[0] = 1.0\n"
        "print(heap.idle(0.0009), r() is not None)\n"  # due, but after a busy frame: waits
        "print(heap.idle(0.0001), r() is None, *heap.collections)\n"  # a quiet one: collected
        "r = cycle(); now[0] = 3.0\n"
        "print(heap.idle(0.0009), r() is None)\n"  # twice due: even after a busy frame
        "now[0] = 10.0\n"
        "print(heap.idle(0.0), *heap.collections)\n"  # the full one
        "heap.stop()\n"
        "print(gc.isenabled())\n"
    )
    assert out == ["False", "True", "False", "True", "False", "False", "True", "True", "True", "1", "0",
                   "True", "True", "True", "2", "1", "True"], out


def test_the_runtime_makes_no_cyclic_garbage_in_a_live_session(pet):
    """What lets LiveHeap collect only between frames, seldom: a puppeteer's session at 1 kHz
    (the filter on, a command every 100 ms: behaviours, gaze, drives; plans built, blocks and
    rebuilds staged and dropped) leaves nothing for the cyclic collector — everything it
    drops is freed by reference counting."""
    out = _python(
        "import gc\n"
        "import numpy as np\n"
        "from animotion.compiler import build\n"
        "from animotion.runtime import commands as C\n"
        "from animotion.runtime.engine import Runtime\n"
        "rt = Runtime(build('pet.act').plan, rate=1000.0, behaviour='CALM', filter='NERVOUS')\n"
        "rt.prime()\n"
        "gc.collect(); gc.disable()\n"
        "rng = np.random.default_rng(5)\n"
        "moods = ['HAPPY', 'CALM', 'NERVOUS', 'SURPRISED', 'SLEEPY', 'AFRAID']\n"
        "for i in range(6000):\n"
        "    if i and i % 100 == 0:\n"
        "        k = (i // 100) % 3\n"
        "        rt.command(C.Select(moods[(i // 300) % len(moods)]) if k == 0 else\n"
        "                   C.Look(float(rng.uniform(0.2, 0.8)), 0.5) if k == 1 else\n"
        "                   C.Drive(float(rng.uniform(-0.5, 0.5)), 0.1))\n"
        "    rt.step()\n"
        "print(rt.compositor.plans_built, gc.collect())\n"
    )
    built, garbage = map(int, out)
    assert built >= 5 and garbage == 0, out
