"""Calibration, limits, slew and derivatives, checked against hand-computed values;
and a property test: no frame, however broken, on any rig, gets a command outside
the rig's limits (or a NaN) onto the wire of any driver."""
from __future__ import annotations

import re
import struct

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from animotion.runtime.motor.calibration import Calibration
from animotion.runtime.motor.derivatives import TargetCache
from animotion.runtime.motor.drivers import make_driver
from animotion.runtime.motor.drivers.line import parse_line
from animotion.runtime.motor.layer import KILLED, STOPPING, MotorLayer
from animotion.runtime.motor.limits import Limiter
from animotion.runtime.motor.reconnect import Port
from animotion.runtime.motor.rig import DofRig, Rig, parse_rig

from emulators import dynamixel as emu_dxl
from emulators.plans import dof_plan


def rig2(neck="min = 4000\nmax = 8000", wheel="min = -200\nmax = 200", extra=""):
    return parse_rig(f'driver = "line"\nport = "loop://"\n[dof.NECK]\nchannel = 0\n{neck}\n{extra}'
                     f'[dof.WHEEL]\nchannel = 1\n{wheel}\n', dof_plan(["NECK", "WHEEL"], [0, 1]))


def test_calibration_by_hand():
    cal = Calibration(rig2())
    # NECK 0.25 -> 4000 + 0.25 * 4000 = 5000; WHEEL 0.5 -> -200 + 0.75 * 400 = 100
    assert cal.to_device(np.array([0.25, 0.5])).tolist() == [5000.0, 100.0]
    assert cal.to_device(np.array([0.0, 0.0])).tolist() == [4000.0, 0.0]  # wheel still = midpoint
    inv = Calibration(rig2(neck="min = 4000\nmax = 8000\ninvert = true", wheel="min = -200\nmax = 200\ninvert = true"))
    # inverted: 0.25 -> 8000 - 1000 = 7000; wheel +0.5 -> -100
    assert inv.to_device(np.array([0.25, 0.5])).tolist() == [7000.0, -100.0]
    assert inv.to_device_int(np.array([0.33333, -0.123])).tolist() == [6667, 25]  # 6666.68 -> 6667, 24.6 -> 25
    assert np.allclose(inv.to_normalized(np.array([7000, -100])), [0.25, 0.5])


def test_nan_guard_and_clamp():
    lim = Limiter(rig2())
    x = lim.sanitize(np.array([np.nan, np.inf]))
    assert x.tolist() == [0.5, 0.0]  # never a good value yet: the rest pose
    x = lim.sanitize(np.array([0.7, -0.25]))
    x = lim.sanitize(np.array([np.nan, -np.inf]))
    assert x.tolist() == [0.7, -0.25] and lim.nan_count == 4
    assert lim.sanitize(np.array([1e308, -5.0])).tolist() == [1.0, -1.0]


def test_relative_ramp_respects_accel():
    lim = Limiter(rig2())  # wheel: max_accel 4 /s^2 (default)
    v = [lim.step(np.array([0.5, 1.0]), 0.01)[1] for _ in range(30)]
    assert np.allclose(v[:25], np.arange(1, 26) * 0.04)  # 0.04 per 10 ms frame
    assert v[25:] == [1.0] * 5


def test_absolute_slew_speed_accel_no_overshoot():
    lim = Limiter(rig2(neck="min = 4000\nmax = 8000\nmax_speed = 1.0\nmax_accel = 10.0"))
    dt, xs = 0.01, [0.5]
    for _ in range(200):
        xs.append(lim.step(np.array([0.0, 0.0]), dt)[0])
    v = np.diff(xs) / dt
    assert np.all(np.abs(v) <= 1.0 + 1e-9)  # top speed
    assert np.all(np.abs(np.diff(v)) <= 10.0 * dt + 1e-9)  # acceleration ...
    assert min(xs) >= 0.0 and xs[-1] == 0.0  # ... arriving without overshoot
    # 0.5 at 1 /s with 0.1 s ramps each end: about 0.6 s
    assert 0.55 <= next(i for i, x in enumerate(xs) if x == 0.0) * dt <= 0.7


def test_derivative_cache_by_hand():
    c = TargetCache(1)
    for t in (0.0, 0.1, 0.2):
        c.push(t, np.array([t * t]))  # x = t^2: v = 2t, a = 2
    assert np.allclose(c.velocity(), [(0.04 - 0.01) / 0.1])  # 0.3
    assert np.allclose(c.acceleration(), [2.0])


# ------------------------------------------------------------ the property test

def decode(driver: str, data: bytes, channels) -> list[dict[int, int]]:
    """Device side: every value each channel was commanded, per command (independent decoders)."""
    out = []
    if driver == "maestro":
        i = 0
        while i < len(data):
            c = data[i]
            if c == 0x84:
                out.append({data[i + 1]: data[i + 2] | data[i + 3] << 7}); i += 4
            elif c == 0x9F:
                n, first = data[i + 1], data[i + 2]
                out.append({first + k: data[i + 3 + 2 * k] | data[i + 4 + 2 * k] << 7 for k in range(n)}); i += 3 + 2 * n
            elif c in (0x87, 0x89):
                i += 4
            elif c == 0x90:
                i += 2
            elif c == 0xA1:
                i += 1
            else:
                raise AssertionError(f"unknown Maestro byte {c:#x}")
    elif driver == "dynamixel":
        while data:
            assert data[:4] == b"\xff\xff\xfd\x00"
            n = struct.unpack_from("<H", data, 5)[0]
            pkt, data = data[:7 + n], data[7 + n:]
            assert emu_dxl.crc16_bitwise(pkt[:-2]) == struct.unpack("<H", pkt[-2:])[0]
            body = emu_dxl.remove_stuffing(pkt[7:-2])
            if body[0] == 0x83:
                addr, size = struct.unpack_from("<HH", body, 1)
                if addr in (104, 116):
                    items = body[5:]
                    out.append({items[k]: struct.unpack("<i", items[k + 1:k + 5])[0] for k in range(0, len(items), 5)})
    elif driver == "ssc32":
        for ln in data.split(b"\r"):
            if ln:
                out.append({int(c): int(p) for c, p in re.findall(rb"#(\d+) P(\d+)", ln)})
    elif driver == "line":
        for ln in data.split(b"\n"):
            if ln:
                cmd, f = parse_line(ln)
                if cmd == "F":
                    out.append({int(a): int(b) for a, b in (x.split(":") for x in f[2:])})
    return out


class RecordingPort(Port):
    """A real loop:// port that also keeps every byte it took (the port closes at the end).
    Nobody answers on loop://: the echo is dropped, so its buffer never fills."""

    def __init__(self):
        super().__init__("loop://", 115200)
        self.sent = bytearray()

    def write(self, data: bytes) -> bool:
        ok = super().write(data)
        if ok:
            self.sent += data
        self.flush_input()
        return ok


UNITS = {"maestro": (1, 16383), "dynamixel": (-(2**20), 2**20), "ssc32": (500, 2500), "line": (-(10**6), 10**6)}
finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0, 1.0, -1.0]))


@st.composite
def rigs(draw, min_accel: float = 0.01):
    driver = draw(st.sampled_from(sorted(UNITS)))
    n = draw(st.integers(1, 6))
    kinds = draw(st.lists(st.integers(0, 1), min_size=n, max_size=n))
    lo_u, hi_u = UNITS[driver]
    dofs = []
    for d, k in enumerate(kinds):
        a = draw(st.integers(lo_u, hi_u))
        b = draw(st.integers(lo_u, hi_u).filter(lambda v: v != a))
        rng = (0.0, 1.0) if k == 0 else (-1.0, 1.0)
        l1 = draw(st.floats(*rng))
        l2 = draw(st.floats(*rng))
        lo, hi = min(l1, l2), max(l1, l2)
        if k == 1:  # a wheel's limits always contain 0 (a rig that excludes it is refused)
            lo, hi = min(lo, 0.0), max(hi, 0.0)
        rest = draw(st.floats(lo, hi)) if k == 0 else 0.0
        dofs.append(DofRig(f"D{d}", k, rest, d, float(a), float(b), draw(st.booleans()),
                           draw(st.floats(0.01, 100.0)), draw(st.floats(min_accel, 1000.0)), lo, hi))
    model = "mini12" if driver == "maestro" else None
    return Rig(driver=driver, port="loop://", baud=115200, dofs=tuple(dofs), model=model, reply_timeout=0.001)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_no_command_outside_the_rig(data):
    rig = data.draw(rigs())
    n = len(rig.dofs)
    frames = data.draw(st.lists(st.lists(finite_or_not, min_size=n, max_size=n), min_size=1, max_size=25))
    port = RecordingPort()
    port.open()
    driver = make_driver(rig, data.draw(st.sampled_from([30.0, 100.0, 1000.0])), port=port)
    layer = MotorLayer(rig, driver.rate, driver)
    for i, f in enumerate(frames):
        layer.step(i / driver.rate, np.array(f))
    if data.draw(st.booleans()):
        layer.set_mode(STOPPING)
        for i in range(3):
            layer.step((len(frames) + i) / driver.rate, None)
    if data.draw(st.booleans()):
        layer.set_mode(KILLED)
    else:
        driver.close(layer.dev)
    port.close()
    commands = decode(rig.driver, bytes(port.sent), driver.channels)
    assert commands, "every frame must reach the wire"
    bounds = {d.channel: (d.dev_lo, d.dev_hi) for d in rig.dofs}
    # kill's sanctioned "pulses off" values: Maestro target 0 on servos, SSC-32 P0 everywhere
    kill_zero = {"maestro": {d.channel for d in rig.dofs if d.kind == 0}, "ssc32": {d.channel for d in rig.dofs}}.get(rig.driver, set())
    for cmd in commands:
        for ch, v in cmd.items():
            lo, hi = bounds[ch]
            if v == 0 and ch in kill_zero and layer.mode == KILLED:
                continue  # kill: pulses off, the one sanctioned value outside
            assert lo <= v <= hi, (rig.driver, ch, v, lo, hi)
    # the normalized output always honours the DOF limits (plan AND rig) too
    lim = layer.limiter
    for d, x, lo, hi in zip(rig.dofs, layer.out, lim.lo, lim.hi):
        assert np.isfinite(x) and (lo - 1e-12 <= x <= hi + 1e-12 or (d.kind == 1 and x == 0.0))
        if d.kind == 0 or (abs(d.lo) <= d.max_speed and abs(d.hi) <= d.max_speed):
            assert d.lo <= lo <= hi <= d.hi


def test_quantize_from_device_units_is_quantize():
    # the layer calibrates once and quantizes those device units (Driver.quantize_device): the same
    # values as quantizing the normalized frame, for integer protocols and the simulator alike
    rng = np.random.default_rng(3)
    for name in ("line", "sim"):
        rig = rig2(neck="min = 4000\nmax = 8000\ninvert = true")
        drv = make_driver(rig.with_overrides(driver=name) if name == "sim" else rig, 100.0)
        for _ in range(300):
            x = rng.uniform(-1.5, 1.5, 2)
            a, b = drv.quantize(x), drv.quantize_device(drv.cal.to_device(x))
            assert a.dtype == b.dtype and a.tolist() == b.tolist()


def test_the_drivers_last_check_names_what_is_wrong():
    drv = make_driver(rig2(), 100.0)
    lo, hi = drv.dev_lo.tolist(), drv.dev_hi.tolist()
    assert drv.check(np.array(lo)).tolist() == lo and drv.check(np.array(hi)).tolist() == hi
    for bad, says in [(np.array([lo[0], hi[1] + 1]), "out-of-range"), (np.array([lo[0] - 1, lo[1]]), "out-of-range"),
                      (np.array(lo + [lo[0]]), "out-of-range"), (np.array([5000.0, 0.0]), "must be integers")]:
        try:
            drv.check(bad)
        except Exception as e:
            assert says in str(e), (bad, e)
        else:
            raise AssertionError(f"{bad} passed the check")
    sim = make_driver(rig2().with_overrides(driver="sim"), 100.0)
    for bad in ([np.nan, 0.0], [5000.0, np.inf], [-np.inf, 0.0]):
        try:
            sim.check(np.array(bad))
        except Exception as e:
            assert "non-finite" in str(e), (bad, e)
        else:
            raise AssertionError(f"{bad} passed the check")
