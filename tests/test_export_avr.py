"""The exported C on a real microcontroller instruction set: built with avr-gcc
for an ATmega328P (an Arduino Uno's chip) and run in simavr at 16 MHz."""
from __future__ import annotations

import pytest

from animotion.compiler import build
from avrbuild import F_CPU, build_and_run, session, tools_missing
from cbuild import build_host, compare, compiler, worst

pytestmark = pytest.mark.skipif(tools_missing() is not None, reason=tools_missing() or "")

FRAMES = 150  # 5 s at 30 Hz: two behaviour switches, three gaze moves


@pytest.mark.parametrize("name", ["pet", "lamp"])
def test_the_plan_runs_on_an_atmega328p_in_real_time_with_the_python_numbers(name, tmp_path, record_property, capsys):
    plan = build(f"{name}.act").plan
    # the pet fits the 328P's 2 KB of RAM without tempo matching (28 bytes per action)
    r = build_and_run(plan, tmp_path, "atmega328p", frames=FRAMES, tempo=(name != "pet"), print_frames=True)
    for key in ("flash", "ram", "cycles_mean", "cycles_worst"):
        record_property(key, getattr(r, key))
    with capsys.disabled():
        print(f"\n{name} on atmega328p: flash {r.flash} B, RAM {r.ram_static} B static + {r.stack} B stack of {r.ram_size}, "
              f"{r.cycles_mean} cycles per frame (worst {r.cycles_worst}) = {r.cpu_at_30hz:.0%} of the CPU at 30 Hz")
    assert r.flash <= 32 * 1024 - 512  # leaves the bootloader its 512 bytes
    assert r.ram < r.ram_size
    assert r.cycles_worst < F_CPU / 30  # every frame is ready before the next one is due
    # the same numbers as the Python runtime (and as the host build) on an 8-bit CPU's float library
    assert r.values.shape == (FRAMES, plan.n_dofs)
    if compiler() is not None:
        from animotion.codegen.c_export import export_c  # noqa: F401  (host build uses the same export)

        exe = build_host(plan, tmp_path / "host")
        _, py = compare(plan, exe, session(plan, FRAMES), FRAMES)
        err, k, d = worst(plan, r.values, py)
        with capsys.disabled():
            print(f"{name} on atmega328p: worst |AVR - Python| = {err:.2e} of range (frame {k}, {plan.dof_names[d]})")
        assert err <= 1e-4
