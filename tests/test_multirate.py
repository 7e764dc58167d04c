"""Above 60 Hz the filter's bands run on a 120 Hz grid and are interpolated to the frames
(runtime/multirate.py): measured through the whole runtime, the response is the bank's,
30 Hz and 1 kHz agree exactly at shared instants, and a command costs a fraction, spread
over the frames before its switch."""
import numpy as np
import pytest

from animotion.compiler import compile_source
from animotion.runtime import commands as C
from animotion.runtime.engine import Runtime, render
from animotion.runtime.filterbank import FilterBank
from animotion.runtime.multirate import catmull_rom, uses_coarse_grid

NERVOUS = [2.0, 2.0, 1.6, 1.3, 1.0, 1.0, 1.0]


def _sine_plan(freq: float):
    src = f"""
robot r {{ dof NECK absolute rest 0.5 }}
filter NERVOUS gains {' '.join(map(str, NERVOUS))}
action SINE tempo {freq} {{ (NECK, 0.3, 0.7, rsin) }}
behaviour ON {{ [SINE, 1.0] }}
"""
    result = compile_source(src, "<sine>")
    assert result.plan is not None, [d.message for d in result.diagnostics]
    return result.plan


def _amplitude(y: np.ndarray, t: np.ndarray, freq: float) -> float:
    basis = np.stack([np.sin(2 * np.pi * freq * t), np.cos(2 * np.pi * freq * t), np.ones_like(t)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


@pytest.mark.parametrize("freq", [0.25, 0.5, 1.0, 2.0, 4.0, 8.0])
def test_the_measured_response_at_1khz_is_the_banks(freq):
    plan = _sine_plan(freq)
    assert uses_coarse_grid(1000.0)
    filtered = render(plan, behaviour="ON", duration=24.0, rate=1000.0, filter="NERVOUS")
    raw = render(plan, behaviour="ON", duration=24.0, rate=1000.0)
    keep = (filtered.times > 10.0) & (filtered.times < 14.0)  # steady: far from the start
    t = filtered.times[keep]
    measured = _amplitude(filtered.values[keep, 0], t, freq) / _amplitude(raw.values[keep, 0], t, freq)
    expected = float(FilterBank(30.0).response(np.array([freq]), NERVOUS)[0])  # sum g_k L_k(f)
    assert abs(measured / expected - 1.0) < 0.02, (freq, measured, expected)


def test_30hz_and_1khz_agree_exactly_at_shared_instants():
    plan = _sine_plan(1.3)
    lo = render(plan, behaviour="ON", duration=12.0, rate=30.0, filter="NERVOUS").values
    hi = render(plan, behaviour="ON", duration=12.0, rate=1000.0, filter="NERVOUS").values
    np.testing.assert_allclose(lo[::3], hi[::100], atol=1e-12, rtol=0)


def test_stepwise_equals_batch_and_a_command_rebuilds_on_the_grid():
    plan = _sine_plan(2.0)
    r = render(plan, behaviour="ON", duration=3.0, rate=1000.0, filter="NERVOUS")
    rt = Runtime(plan, rate=1000.0, behaviour="ON", filter="NERVOUS")
    np.testing.assert_allclose([rt.step() for _ in range(len(r.times))], r.values, atol=1e-9, rtol=0)
    # a command's rebuild reads ~8.5 s of the motion on the 120 Hz grid, not at 1 kHz
    counted = []
    orig = rt.compute_staged  # every evaluation, at once or in stages

    def counting(t, out=None, before=None):
        counted.append(len(t))
        return (yield from orig(t, out, before))

    rt.compute_staged = counting
    rt.command(C.Tempo("SINE", 1.5))
    for _ in range(20):
        rt.step()
    assert 0 < sum(counted) < 2000, counted  # at 1 kHz the look-ahead alone is 8477 frames


def test_catmull_rom_interpolates_and_is_c1():
    w = catmull_rom(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(w[0], [0, 1, 0, 0])
    np.testing.assert_array_equal(w[1], [0, 0, 1, 0])
    np.testing.assert_allclose(catmull_rom(np.linspace(0, 1, 7)).sum(axis=1), 1.0)  # constants kept
    # slope at the right end of one interval equals the slope at the left end of the next
    nodes = np.array([0.3, -1.0, 2.0, 0.5, 1.5])
    eps = 1e-6
    left = (catmull_rom(np.array([1.0]))[0] - catmull_rom(np.array([1.0 - eps]))[0]) @ nodes[:4] / eps
    right = (catmull_rom(np.array([eps]))[0] - catmull_rom(np.array([0.0]))[0]) @ nodes[1:] / eps
    assert abs(left - right) < 1e-4


BURST = """
robot r { dof NECK absolute rest 0.5  dof TAIL absolute rest 0.5 }
filter NERVOUS gains 2.0 2.0 1.6 1.3 1.0 1.0 1.0
filter LUGUBRIOUS gains 0.5 0.7 1.0 1.6 2.0 2.0 1.5
input lean.x follow 0.2 s
action SWAY tempo 0.7 { (NECK, 0.2, 0.8, rsin), (TAIL, 0.3, 0.7, rcos) }
action LEAN { (NECK, 0.1, 0.9, lean.x) }
behaviour CALM group mood rise 0.4 s { [SWAY, 1.0] }
behaviour ALERT group mood rise 0.2 s filter NERVOUS { [SWAY, 0.5], [LEAN, 1.0] }
scene burst {
    at 0 s CALM
    at 1 s ALERT
    at 1.01 s set lean.x 0.9
    at 1.02 s set lean.x 0.1
    at 1.5 s CALM
    at 1.52 s set lean.x 0.6
    at 2.5 s ALERT
}
"""
LIVE = {1.0: [C.Select("ALERT")], 1.01: [C.SetInput("lean.x", 0.9)], 1.02: [C.SetInput("lean.x", 0.1)],
        1.5: [C.Select("CALM")], 1.52: [C.SetInput("lean.x", 0.6)], 2.5: [C.Select("ALERT")]}


@pytest.fixture(scope="module")
def burst():
    result = compile_source(BURST, "<burst>")
    assert result.plan is not None, [d.message for d in result.diagnostics]
    return result.plan


@pytest.mark.parametrize("rate", [1000.0, 100.0])
def test_commands_closer_than_the_switch_delay_are_taken_in_together_and_batch_agrees(burst, rate):
    """Commands a few ms apart arrive while a rebuild is deferred: it restarts with each, and
    the switch (at most 2 delays after the first) is where the batch render puts it."""
    assert uses_coarse_grid(rate)
    seconds = 4.0
    rt = Runtime(burst, rate=rate, behaviour="CALM", filter="LUGUBRIOUS")
    times = {round(t * rate) - rt.lead_frames: cmds for t, cmds in LIVE.items()}  # a live command acts lead_frames later
    assert len(times) == len(LIVE)  # each command after its own frame
    live, switches = [], []
    for i in range(int(seconds * rate)):
        live.append(rt.step())
        if rt._stream.switch_frame is not None:
            switches.append(rt._stream.switch_frame)
        for cmd in times.get(i, []):
            rt.command(cmd)
    live = np.array(live)
    batch = render(burst, scene="burst", duration=seconds, rate=rate, filter="LUGUBRIOUS").values
    np.testing.assert_allclose(batch, live, atol=1e-9, rtol=0)
    scene = Runtime(burst, rate=rate, scene="burst", filter="LUGUBRIOUS")
    np.testing.assert_allclose([scene.step() for _ in range(len(live))], live, atol=1e-9, rtol=0)
    # three bursts, so three distinct switches: the commands of a burst were merged
    assert len(set(switches)) >= 3
    # position and velocity stay continuous through the merged switches: the filtered
    # motion's largest acceleration is the unfiltered motion's (the input's own ease),
    # where a velocity step at a switch would give ~rate x the step
    raw = render(burst, scene="burst", duration=seconds, rate=rate).values
    accel = np.abs(np.diff(live, 2, axis=0)).max() * rate * rate
    assert accel < 1.2 * np.abs(np.diff(raw, 2, axis=0)).max() * rate * rate


@pytest.mark.parametrize("rate", [1000.0, 100.0])
def test_a_commands_rebuild_is_spread_over_the_frames_before_its_switch(burst, rate):
    """No single step evaluates the ~1280 grid frames of new future a command needs: each
    evaluates at most a slice, and the slices together are the whole rebuild."""
    rt = Runtime(burst, rate=rate, behaviour="CALM", filter="NERVOUS")
    rt.prime()
    for _ in range(int(rate)):
        rt.step()
    per_step: list[int] = []
    orig = rt.compute_staged  # every evaluation, at once or in stages

    def counting(t, out=None, before=None):
        per_step[-1] += len(t)
        return (yield from orig(t, out, before))

    rt.compute_staged = counting
    rt.command(C.Select("ALERT"))
    for _ in range(int(0.3 * rate)):
        per_step.append(0)
        rt.step()
    assert sum(per_step) > rt._bank.lookahead  # the new 8.5 s of future were evaluated ...
    assert max(per_step) <= rt._stream.slices.fetch + 64, per_step[:20]  # ... at most a slice and a refill a step
    assert sum(1 for n in per_step[:40] if n > 64) >= 2, per_step[:40]  # in more than one step
    assert rt._stream.switch_frame is None  # and it has switched


def test_work_and_prime_change_no_output(burst):
    """Slices done early (prime) or late (all at the switch) give the same frames."""
    def run(mode: str) -> np.ndarray:
        rt = Runtime(burst, rate=1000.0, behaviour="CALM", filter="NERVOUS")
        out = []
        for i in range(2500):
            out.append(rt.step())
            if i == 1200:  # at once (command(), at 1 kHz, would act lead_frames later: nothing to prime yet)
                rt.command_at(C.Select("ALERT"), rt.time)
                if mode == "prime":
                    rt.prime()
                    assert rt._stream.pending_work == 0 and rt._stream.switch_frame is not None
        return np.array(out)

    paced, primed = run("paced"), run("prime")
    lazy_rt = Runtime(burst, rate=1000.0, behaviour="CALM", filter="NERVOUS")
    lazy_rt._coarse.work = lambda n, busy=False: None  # every slice at the switch
    lazy = []
    for i in range(2500):
        lazy.append(lazy_rt.step())
        if i == 1200:
            lazy_rt.command_at(C.Select("ALERT"), lazy_rt.time)
    np.testing.assert_array_equal(paced, primed)
    np.testing.assert_array_equal(paced, np.array(lazy))
