"""The filter's look-ahead is causal: it extrapolates the present state and never reads a
scheduled (or a drive's) future event. So a scene equals the same commands given live,
nothing moves before its event, and stepwise still equals batch."""
import numpy as np
import pytest
from test_runtime_integration import SOURCE as BASE

from animotion.compiler import build, compile_source
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime, entry_frame, render

# the integration tests' robot and behaviours, and a fast dip to watch for anticipation
SOURCE = BASE + """
action DIP { (NECK, 0.1, 0.15, NOISE1) }
behaviour LOW group mood rise 0.3 s { [DIP, 1.0], [BLINKING, 1.0], [GAZE, 1.0] }
scene causal {
    at 0 s CALM
    at 3 s JITTERY
    at 5 s look 0.2 0.5
    at 7 s LOW
}
scene causal_without_low {
    at 0 s CALM
    at 3 s JITTERY
    at 5 s look 0.2 0.5
}
"""
LIVE = {3.0: [C.Select("JITTERY")], 5.0: [C.Look(0.2, 0.5)], 7.0: [C.Select("LOW")]}


@pytest.fixture(scope="module")
def plan():
    result = compile_source(SOURCE, "<causal>")
    assert result.plan is not None, [d.message for d in result.diagnostics]
    return result.plan


def _live(plan, rate, seconds, filt=None):
    """The scene's commands given live, each right after the frame at its time — or, at
    rates where a live command acts `lead_frames` after the frame it follows (1 kHz: 5),
    that many frames earlier."""
    rt = Runtime(plan, rate=rate, behaviour="CALM", filter=filt)
    out = []
    for i in range(int(round(seconds * rate))):
        out.append(rt.step())
        for cmd in LIVE.get(round((i + rt.lead_frames) / rate, 9), []):
            rt.command(cmd)
    return np.array(out)


@pytest.mark.parametrize("rate, seconds, filt", [(30.0, 12.0, None), (30.0, 12.0, "LUGUBRIOUS"), (1000.0, 8.0, None)])
def test_a_scene_equals_the_same_commands_given_live(plan, rate, seconds, filt):
    live = _live(plan, rate, seconds, filt)
    rt = Runtime(plan, rate=rate, scene="causal", filter=filt)
    scene = np.array([rt.step() for _ in range(len(live))])
    batch = render(plan, scene="causal", duration=seconds, rate=rate, filter=filt).values
    np.testing.assert_allclose(scene, live, atol=1e-9, rtol=0)
    np.testing.assert_allclose(batch, live, atol=1e-9, rtol=0)
    # the filter did act: JITTERY's NERVOUS filter changes the neck against the raw motion
    raw = Runtime(plan, rate=rate, scene="causal", filter=filt).compute(0, len(live)).x
    assert np.max(np.abs(scene[:, 0] - raw[:, 0])) > 1e-3


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_nothing_moves_before_its_event(plan, rate):
    """The same filtered run with and without the 7 s event: identical up to and including
    the frame at 7 s (the old look-ahead dipped the neck seconds before)."""
    with_low = render(plan, scene="causal", duration=10.0, rate=rate, filter="NERVOUS").values
    without = render(plan, scene="causal_without_low", duration=10.0, rate=rate, filter="NERVOUS").values
    t = np.arange(len(with_low)) / rate
    before = t <= 7.0
    np.testing.assert_array_equal(with_low[before], without[before])
    assert np.max(np.abs(with_low[~before, 0] - without[~before, 0])) > 0.1  # and then it dips
    # stepwise too, frame for frame
    rt = Runtime(plan, rate=rate, scene="causal", filter="NERVOUS")
    np.testing.assert_allclose([rt.step() for _ in range(len(t))], with_low, atol=1e-9, rtol=0)


def test_the_change_enters_continuously(plan):
    """At 1 kHz the neck's position and velocity stay continuous across each event."""
    x = render(plan, scene="causal", duration=8.0, rate=1000.0).values[:, 0]
    v = np.diff(x) * 1000.0
    a = np.abs(np.diff(v))
    for t in (3.0, 5.0, 7.0):
        f = entry_frame(t, 1000.0)
        assert np.abs(x[f] - x[f - 1]) < 2e-3
        assert a[f - 5 : f + 5].max() < 1.0


def test_30hz_and_1khz_agree_on_a_filtered_scene(plan):
    lo = render(plan, scene="causal", duration=10.0, rate=30.0, filter="LUGUBRIOUS").values
    hi = render(plan, scene="causal", duration=10.0, rate=1000.0, filter="LUGUBRIOUS").values
    # common instants every 0.1 s. Until the first event after the start the bank alone
    # differs (docs/filterbank.md); after one, each rate takes it in at its next frame,
    # 33 ms after the event at 30 Hz and 1 ms at 1 kHz, which a fast move (LOW rises in
    # 0.3 s) shows for a few tenths of a second
    t = np.arange(len(lo[::3])) * 0.1
    first = t <= 3.0
    np.testing.assert_allclose(lo[::3][first], hi[::100][first], atol=2e-5)
    np.testing.assert_allclose(lo[::3], hi[::100], atol=1.5e-2)
    later = np.abs(lo[::3] - hi[::100]).max(axis=1)
    assert np.mean(later[~first] < 5e-3) > 0.9  # most of the time much closer


def test_a_drive_fires_without_being_anticipated():
    """pet.act's boredom drive selects CURIOUS by itself: a derived event, entered like any other."""
    pet = build("pet.act").plan
    r = render(pet, behaviour="CALM", duration=40.0, rate=30.0, filter="NERVOUS")
    fired = [t for t, label in r.events if "(need " in label]
    assert fired, r.events
    rt = Runtime(pet, rate=30.0, behaviour="CALM", filter="NERVOUS")
    np.testing.assert_allclose([rt.step() for _ in range(len(r.times))], r.values, atol=1e-9, rtol=0)
    # up to the firing, the same as a run that never gets bored
    quiet = Runtime(pet, rate=30.0, behaviour="CALM", filter="NERVOUS")
    quiet.timeline._drives = False  # noqa: SLF001 - a run without the drive's events, to compare against
    ref = quiet.render_frames(len(r.times)).values
    before = r.times <= fired[0]
    np.testing.assert_array_equal(r.values[before], ref[before])
    assert np.max(np.abs(r.values[~before] - ref[~before])) > 1e-2


def test_entry_frame_is_the_first_frame_after_the_event():
    assert entry_frame(0.0, 30.0) == 0
    assert entry_frame(3.0, 30.0) == 91  # frame 90 is at 3.0 s: it comes first, unchanged
    assert entry_frame(0.1, 30.0) == 4
    assert entry_frame(0.101, 30.0) == 4
    assert entry_frame(7.0, 1000.0) == 7001


class _Counting(Runtime):
    """A real runtime that counts the frames it synthesizes."""

    computed = 0

    def compute_staged(self, t, out=None, before=None):  # every evaluation, at once or in stages, comes here
        self.computed += len(t)
        return (yield from super().compute_staged(t, out, before))


@pytest.mark.parametrize("rate", [30.0, 1000.0])
def test_prime_does_the_first_steps_work_ahead_and_changes_nothing(plan, rate):
    plain = Runtime(plan, rate=rate, scene="causal", filter="LUGUBRIOUS")
    primed = _Counting(plan, rate=rate, scene="causal", filter="LUGUBRIOUS")
    primed.prime()
    ahead = primed.computed
    assert ahead >= primed._stream.horizon  # noqa: SLF001 - the whole look-ahead is there
    primed.computed = 0
    a, b = [primed.step()], [plain.step()]
    assert primed.computed <= 2 * primed.block  # the first step only tops up
    for i in range(1, int(4.0 * rate)):
        if i == int(2.0 * rate):  # and after a live command, prime() does the rebuild
            for rt in (primed, plain):
                rt.command_at(C.Select("JITTERY"), rt.time)  # at once (command() at 1 kHz acts later)
            primed.prime()
            primed.computed = 0
        a.append(primed.step())
        b.append(plain.step())
        if i == int(2.0 * rate):
            assert primed.computed <= 2 * primed.block
    np.testing.assert_array_equal(a, b)
