"""Above 120 Hz the filter's bands run on a 120 Hz grid and are interpolated to the frames
(runtime/multirate.py): measured through the whole runtime, the response is the bank's,
30 Hz and 1 kHz agree exactly at shared instants, and a command costs a fraction."""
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
    orig = rt.compute_at

    def counting(t, out=None, before=None):
        counted.append(len(t))
        return orig(t, out, before)

    rt.compute_at = counting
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
