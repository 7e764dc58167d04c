"""Issue 4's 'done when', on the pet library itself: NERVOUS is measurably more
jittery, LUGUBRIOUS measurably more sluggish, neither delays the motion, and
30 Hz and 1 kHz agree."""
import numpy as np
import pytest

from animotion.compiler import build
from animotion.runtime.engine import render

DURATION = 60.0


@pytest.fixture(scope="module")
def pet():
    return build("pet.act").plan


def _energy_above(x, rate, above=2.0):
    """Spectral energy above `above` Hz, per column."""
    x = x - x.mean(axis=0)
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x))[:, None], axis=0)) ** 2
    f = np.fft.rfftfreq(len(x), 1.0 / rate)
    return spec[f > above].sum(axis=0)


def _demo(pet, filt, rate=30.0):
    """The demo scene's filtered DOFs, away from the ends."""
    r = render(pet, scene="demo", duration=DURATION, rate=rate, filter=filt)
    keep = (r.times > 2.0) & (r.times < DURATION - 2.0)
    return r.values[keep][:, pet.dof_filtered.astype(bool)]


def test_nervous_is_jittery_and_lugubrious_sluggish(pet):
    plain, nerv, lug = (_demo(pet, f) for f in (None, "NERVOUS", "LUGUBRIOUS"))
    e0, e_n, e_l = (_energy_above(x, 30.0).sum() for x in (plain, nerv, lug))
    # NERVOUS gains 2.0 2.0 1.6 1.3 …: well above 2 Hz bands 0–1 double, band 2 (~2 Hz) ×1.6
    assert e_n > 1.5 * e0
    # LUGUBRIOUS gains 0.4 0.5 0.7 …: the fast bands are cut
    assert e_l < 0.6 * e0
    # NERVOUS also moves faster frame to frame. (LUGUBRIOUS need not move slower on
    # average: it boosts the slow bands ×1.3–1.4, so large slow moves grow while the
    # jitter goes — sluggish, not smaller.)
    speed = lambda x: np.mean(np.abs(np.diff(x, axis=0)))  # noqa: E731
    assert speed(nerv) > 1.1 * speed(plain)


@pytest.mark.parametrize("filt", ["NERVOUS", "LUGUBRIOUS"])
def test_no_delay_against_the_unfiltered_motion(pet, filt):
    plain, filtered = _demo(pet, None), _demo(pet, filt)
    lags = np.arange(-len(plain) + 1, len(plain))
    for j in range(plain.shape[1]):
        a, b = plain[:, j] - plain[:, j].mean(), filtered[:, j] - filtered[:, j].mean()
        xc = np.correlate(b, a, mode="full")  # peaks where b best matches a shifted
        # The bank itself is zero-phase (test_filtered_motion_has_zero_lag: lag 0 exactly).
        # The look-ahead is causal, so the scene's events enter the low bands only when they
        # happen (blended over 0.5 s): around them the correlation peak is flat to 0.2 % and
        # may sit one 30 Hz frame off, never more.
        assert abs(lags[int(np.argmax(xc))]) <= 1, (filt, j)


def test_filtered_motion_is_the_same_at_30_hz_and_1_khz(pet):
    lo = render(pet, behaviour="NERVOUS", duration=20.0, rate=30.0).values
    hi = render(pet, behaviour="NERVOUS", duration=20.0, rate=1000.0).values
    # common instants every 0.1 s; the bank works in hertz at both rates (docs/filterbank.md)
    np.testing.assert_allclose(lo[::3], hi[::100], atol=2e-3)
