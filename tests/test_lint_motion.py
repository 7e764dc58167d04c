"""Lint that sees the motion: W411 (reachable range), W404 and time shifts, W412 levels,
undotted inputs. W411's numbers are checked by hand and against a real render."""
from __future__ import annotations

import csv
import os
import subprocess
import sys
import tempfile
import textwrap

import numpy as np

from animotion.compiler import compile_file, compile_source
from animotion.compiler.reach import Meter
from animotion.library import path_of


def diags(text: str, path: str = "<test>"):
    return compile_source(textwrap.dedent(text), path).diagnostics


ARM = """\
robot r {
    dof ARM absolute rest 0.5 range 0.1 0.9
}
action WAVE { (ARM, 0.1, 0.9, FN) }
behaviour B { [WAVE, 1.0] }
"""


def test_w411_sin_on_a_limited_dof_reports_how_far_it_leaves():
    (d,) = [d for d in diags(ARM.replace("FN", "sin")) if d.code == "W411"]
    # by hand: 0.1 + (0.9 - 0.1) * sin(t) reaches 0.1 - 0.8 = -0.7 when sin = -1, 0.8 below 0.1
    assert "down to -0.7, 0.8 below the range [0.1, 0.9] of ARM" in d.message
    assert "up to" not in d.message  # sin's top, 1, gives exactly 0.9
    assert (d.span.line, d.span.col) == (4, 15)


def test_w411_quiet_for_functions_that_stay_in_0_1():
    for fn in ("rsin", "rcos", "0.5 + 0.5 * sin(t * 3)", "clamp(2 * rsin, 0, 1)"):
        assert not [d for d in diags(ARM.replace("FN", fn)) if d.code == "W411"], fn


def test_w411_sweeps_inputs_and_names_the_values():
    src = """\
        robot r { dof W relative }
        action GO { (W, 0, drive.forward + drive.turn, rsin) }
        behaviour B { [GO, 1.0] }
        """
    (d,) = [d for d in diags(src) if d.code == "W411"]
    # by hand: HIGH = 1 + 1 = 2 at a full diagonal stick, and rsin reaches 1
    assert "up to 2 with drive.forward = 1, drive.turn = 1, 1 above the range [-1, 1] of W" in d.message
    assert "clamp" in d.message
    clamped = src.replace("drive.forward + drive.turn", "clamp(drive.forward + drive.turn, -1, 1)")
    assert not [d for d in diags(clamped) if d.code == "W411"]


def test_library_mapping_render_stays_inside_what_lint_measured():
    """What lint believes a mapping reaches (Meter) against what `animotion render` produces."""
    pet = str(path_of("pet.act"))
    result = compile_file(pet)
    plan = result.plan
    a, d = plan.action_names.index("FLUTTER"), plan.dof_names.index("BACK")
    reach = Meter(plan).mapping(a, d)
    # FLUTTER maps BACK 0.1..0.3 with RUFFLE = 0.7 rsin(t / 4) + 0.3 NOISE6(3t): inside [0.1, 0.3]
    assert 0.1 - 1e-9 <= reach.low < reach.high <= 0.3 + 1e-9
    src = f'import "{pet}"\nbehaviour ONLY FLUTTER {{ [FLUTTER, 1.0] }}\n'
    with tempfile.TemporaryDirectory() as tmp:
        act = os.path.join(tmp, "flutter.act")
        out = os.path.join(tmp, "flutter.csv")
        with open(act, "w", encoding="utf-8") as f:
            f.write(src)
        subprocess.run([sys.executable, "-m", "animotion", "render", act, "--behaviour", "ONLY FLUTTER",
                        "--duration", "120", "--rate", "50", "-o", out], check=True, capture_output=True, timeout=300)
        with open(out, newline="") as f:
            rows = list(csv.reader(f))
    col = rows[0].index("BACK")
    t = np.array([float(r[0]) for r in rows[1:]])
    back = np.array([float(r[col]) for r in rows[1:]])[t > 3.0]  # after the 0.5 s rise and the filter's ease-in
    assert reach.low - 1e-3 <= back.min() and back.max() <= reach.high + 1e-3
    # and the render covers most of the measured span (120 s of a 256 s table)
    assert back.max() - back.min() > 0.8 * (reach.high - reach.low)


def test_w404_time_shift_is_not_in_step():
    src = """\
        robot r {
            dof NECK absolute
            dof BACK absolute
            dof TAIL absolute
        }
        noise NOISE1 seed 1
        function BREATH = 0.8 * rsin(t / 3) + 0.2 * NOISE1
        action A {
            (NECK, 0.5, 0.7, BREATH)
            (BACK, 0.1, 0.3, BREATH(t + 0.2))
            (TAIL, 0.1, 0.3, BREATH(t))
        }
        behaviour B { [A, 1.0] }
        """
    found = [(d.span.line, d.span.col) for d in diags(src) if d.code == "W404"]
    assert found == [(11, 22)]  # TAIL reads NOISE1 at the same time as NECK; BACK 0.2 s later is fine


def test_w412_level_above_one_says_what_it_means():
    src = ARM.replace("FN", "rsin") + "scene s {\n    at 0 s B 2\n    at 1 s B 1\n}\n"
    (d,) = [d for d in diags(src) if d.code == "W412"]
    assert (d.span.line, d.span.col) == (7, 14)
    assert "x2" in d.message and "does not move" in d.message


def test_undotted_input_says_inputs_are_dotted_without_a_cascade():
    src = """\
        robot r { dof ARM absolute }
        input mood follow 1 s
        action WAVE { (ARM, mood, 0.9, mood * rsin) }
        behaviour B { [WAVE, 1.0] }
        """
    got = diags(src)
    assert [(d.code, d.span.line, d.span.col) for d in got] == [("E102", 2, 7)]
    assert "inputs are dotted" in got[0].message and "`mood.energy`" in got[0].message


def test_undotted_input_from_the_cli_exits_1_with_the_location(tmp_path):
    bad = tmp_path / "bad.act"
    bad.write_text("robot r { dof ARM absolute }\ninput mood\n", encoding="utf-8")
    p = subprocess.run([sys.executable, "-m", "animotion", "lint", str(bad)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    assert "bad.act:2:7: error[E102]: `mood` is not an input name: inputs are dotted" in p.stdout
    assert "Traceback" not in p.stderr
