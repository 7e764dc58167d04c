"""`animotion puppet` end to end: a controller on a real pty, the runtime, the motor process."""
import csv
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).parent.parent


def puppet_on_a_pty(tmp_path, *args: str, lines: bytes, then: bytes = b"P quit\n"):
    """Run `puppet` with its controller on a pty: once motor frames flow, send `lines`,
    wait 1.5 s, send `then`. Returns (exit code, stdout, stderr, the command log's rows)."""
    master, slave = os.openpty()
    log = tmp_path / "cmds.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "animotion", "puppet", "pet.act", "--input", f"serial:{os.ttyname(slave)}",
         *args, "--log", str(log), "--duration", "20"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 20
        while not log.exists() or log.stat().st_size < 2000:  # motor frames flowing
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.1)
        os.write(master, lines)
        time.sleep(1.5)
        os.write(master, then)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
        os.close(slave)
    return proc.returncode, out, err, list(csv.DictReader(open(log)))


def test_puppet_over_a_serial_controller_turns_the_head_and_quits_with_wheels_stopped(tmp_path):
    # a face, gaze far left, drive forward
    code, out, err, rows = puppet_on_a_pty(tmp_path, lines=b"P face1\nL -1 0\nR 0 0.5\n", then=b"U face1\nP quit\n")
    assert code == 0, err
    assert "face1:" in out and "done:" in out and "Traceback" not in err
    yaw = [float(r["HEADYAW"]) for r in rows if r["event"] != "final"]
    wheels = [float(r["LEFTWHEEL"]) for r in rows if r["event"] != "final"]
    # the head turned toward gaze.x = 0 (device units fall with it on the sim rig) and the wheels drove
    assert min(yaw[-20:]) < yaw[0] - 0.2 * abs(yaw[0] or 1)
    assert max(wheels) > 0
    assert rows[-1]["event"] == "final" and float(rows[-1]["LEFTWHEEL"]) == 0.0 and float(rows[-1]["RIGHTWHEEL"]) == 0.0


def test_puppet_with_a_bad_input_is_a_usage_error():
    r = subprocess.run([sys.executable, "-m", "animotion", "puppet", "pet.act", "--input", "joystick"],
                       cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--input must be keyboard" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "animotion", "puppet", "pet.act", "--input", "keyboard"],
                       cwd=ROOT, capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and "needs a terminal" in r.stderr


def test_puppet_refuses_a_controller_line_over_256_bytes_and_reports_it(tmp_path):
    # gaze far left, but 306 bytes long: refused; the drive on the next line applies
    code, out, err, rows = puppet_on_a_pty(tmp_path, "--behaviour", "ALIVE",
                                           lines=b"L -1." + b"0" * 300 + b" 0\nR 0 0.5\n")
    assert code == 0, err
    assert "controller: 1 line over 256 bytes refused" in err and "Traceback" not in err
    rows = [r for r in rows if r["event"] != "final"]
    yaw = [float(r["HEADYAW"]) for r in rows]
    assert max(float(r["LEFTWHEEL"]) for r in rows) > 0  # the line after it was read
    assert min(yaw) > yaw[0] - 0.1 * abs(yaw[0] or 1)  # the head never turned to the refused gaze
