"""`animotion run` end to end: the real compiler and runtime, the motor process, a driver."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

from emulators.lines import LineBoard

ROOT = Path(__file__).parent.parent


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "animotion", "run", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def test_run_on_sim_prints_stats_and_ends_with_wheels_at_zero(tmp_path):
    log = tmp_path / "cmds.csv"
    r = run("pet.act", "--behaviour", "HAPPY", "--duration", "2.2", "--log", str(log))
    assert r.returncode == 0, r.stderr
    stats = [ln for ln in r.stdout.splitlines() if ln.startswith("t ")]
    assert len(stats) == 2 and all("late p50" in s and "overruns" in s and "nan 0" in s and "watchdog" in s for s in stats)
    rows = list(csv.DictReader(open(log)))
    assert rows[-1]["event"] == "final"
    assert float(rows[-1]["LEFTWHEEL"]) == 0.0 and float(rows[-1]["RIGHTWHEEL"]) == 0.0
    assert len(rows) >= 60


def test_run_drives_a_line_board(tmp_path):
    with LineBoard() as board:
        r = run("pet.act", "--behaviour", "HAPPY", "--rig", "examples/rigs/pet-line.toml", "--port", board.path,
                "--duration", "1.2", "--rate", "50")
        lines = list(board.lines)
        bad = board.bad
    assert r.returncode == 0, r.stderr
    assert bad == 0 and lines[0] == ("H", ["1"])
    frames = [f for c, f in lines if c == "F"]
    assert len(frames) >= 50 and frames[0][1] == "20"  # 20 ms frames at 50 Hz
    last = dict(x.split(":") for x in frames[-1][2:])
    assert last["8"] == "0" and last["9"] == "0"  # wheels (PWM -255..255) stopped


def test_usage_errors():
    assert run("pet.act", "--behaviour", "HAPPY", "--scene", "demo").returncode == 2  # both (neither idles: tests/test_idle.py)
    assert run("pet.act", "--behaviour", "HAPPY", "--driver", "maestro").returncode == 2  # hardware needs a rig


def test_missing_port_is_an_error_not_a_traceback():
    r = run("pet.act", "--behaviour", "HAPPY", "--rig", "examples/rigs/pet-maestro.toml", "--port", "/dev/animotion-none")
    assert r.returncode == 1
    assert "cannot open port /dev/animotion-none" in r.stderr and "Traceback" not in r.stderr


def test_bad_rig_is_reported_with_position(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "examples/rigs/pet-ssc32.toml").read_text().replace("[dof.BACK]", "[dof.TAIL]"))
    r = run("pet.act", "--behaviour", "HAPPY", "--rig", str(bad))
    assert r.returncode == 1
    assert "error[E504]" in r.stderr and "TAIL" in r.stderr and "error[E505]" in r.stderr
