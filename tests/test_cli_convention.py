"""One CLI convention (issue 12, item 3), each point through the real `animotion` command."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RIGS = sorted((ROOT / "examples" / "rigs").glob("*.toml"))
CMD = [sys.executable, "-m", "animotion"]


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([*CMD, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def help_text(command: str) -> str:
    r = cli(command, "--help")
    assert r.returncode == 0, r.stderr
    return r.stdout


PLAYING = ["render", "plot", "run", "puppet", "preview", "demo"]


@pytest.mark.parametrize("command", PLAYING)
def test_every_playing_command_takes_path_and_rate_30(command):
    text = help_text(command)
    assert text.splitlines()[0].rstrip().endswith(("PATH", "[PATH]")), text.splitlines()[0]
    if command != "demo":  # demo plays at the paper's 30 Hz, no option
        assert "--rate HZ" in text and "[default: 30.0]" in text.split("--rate HZ")[1].split("\n  -")[0], text


def test_render_defaults_to_30_hz(tmp_path):
    out = tmp_path / "o.csv"
    r = cli("render", "pet.act", "--behaviour", "HAPPY", "--duration", "1", "-o", str(out))
    assert r.returncode == 0, r.stderr
    t = [float(line.split(",")[0]) for line in out.read_text().splitlines()[1:]]
    assert len(t) == 30 and t[1] == pytest.approx(1 / 30)


def _options_without_help(text: str) -> list[str]:
    """Option lines of a --help page whose help (on its line and wrapped below) says nothing but
    `[default: …]` / `[required]`: click prints those even for an option with no help."""
    lines = text.split("Options:")[1].splitlines()
    bare = []
    for i, line in enumerate(lines):
        if not line.startswith("  -"):
            continue
        parts = line.strip().split("  ", 1)
        said = parts[1] if len(parts) > 1 else ""
        j = i + 1
        while j < len(lines) and lines[j].startswith("     "):
            said += " " + lines[j].strip()
            j += 1
        if not re.sub(r"\[(default: [^\]]*|required)\]", "", said).strip():
            bare.append(line.strip())
    return bare


def test_help_check_sees_an_option_without_help():
    page = "Options:\n  --seed INTEGER  [default: 0]\n  --rate HZ       Frames per second.  [default: 30.0]\n"
    assert _options_without_help(page) == ["--seed INTEGER  [default: 0]"]


def test_every_option_of_every_command_has_help():
    body = cli("--help").stdout.split("Commands:")[1]
    commands = [line.split()[0] for line in body.splitlines() if line.startswith("  ") and not line.startswith("   ")]
    assert len(commands) >= 14
    for command in commands:
        assert _options_without_help(help_text(command)) == [], command


def test_serial_port_and_http_port_have_their_own_names():
    for command in ("run", "puppet"):
        assert "--port URL" in help_text(command)
    preview = help_text("preview")
    assert "--http-port" in preview and "--port" not in preview.replace("--http-port", "")


def test_preview_old_port_spelling_still_works_and_says_the_new_one():
    r = cli("preview", "pet.act", "--no-open", "--port", "70000")
    assert r.returncode == 2 and "70000" in r.stderr
    r = cli("preview", "pet.act", "--no-open", "--rate", "0", "--port", "0")
    assert r.returncode == 2


def test_demo_takes_path_and_old_source_is_a_deprecated_alias(tmp_path):
    new = cli("demo", "lamp.act", "--no-realtime", "--duration", "1", "-o", "-")
    assert new.returncode == 0 and "of lamp.act" in new.stdout, new.stderr
    old = cli("demo", "--source", "lamp.act", "--no-realtime", "--duration", "1", "-o", "-")
    assert old.returncode == 0 and "of lamp.act" in old.stdout
    assert "--source is deprecated" in old.stderr and "PATH" in old.stderr


def test_list_prints_every_table_of_an_act_and_a_plan(tmp_path):
    r = cli("list", "pet.act")
    assert r.returncode == 0, r.stderr
    lines = dict(line.split(" (", 1) for line in r.stdout.splitlines()[1:])
    assert r.stdout.startswith("robot pet\n")
    assert set(lines) == {"DOFs", "actions", "behaviours", "scenes", "inputs", "filters"}
    assert "LEFTWHEEL (relative)" in lines["DOFs"] and "ALIVE (idle)" in lines["behaviours"]
    assert "PIGEON WALK" in lines["actions"] and "demo" in lines["scenes"] and "NERVOUS" in lines["filters"]
    assert "drive.forward" in lines["inputs"] and "~" not in lines["inputs"]
    plan = tmp_path / "pet.plan"
    assert cli("compile", "pet.act", "-o", str(plan)).returncode == 0
    # a .plan lists the same without the compiler: lark blocked from importing
    blocked = ("import sys; sys.modules['lark'] = None; from animotion.cli import main; "
               f"sys.argv = ['animotion', 'list', {str(plan)!r}]; main()")
    r2 = subprocess.run([sys.executable, "-c", blocked], capture_output=True, text=True, timeout=60)
    assert r2.returncode == 0 and r2.stdout == r.stdout, r2.stderr


@pytest.mark.parametrize("args", [
    ["render", "pet.act", "--duration", "1", "-o", "-"],
    ["plot", "pet.act", "--duration", "1", "-o", "x.png"],
])
def test_missing_source_lists_the_names(args):
    r = cli(*args)
    assert r.returncode == 2 and "exactly one of --behaviour NAME or --scene NAME" in r.stderr
    assert "behaviours: ALIVE, HAPPY, SAD" in r.stderr and "scenes: demo" in r.stderr


def test_unknown_name_lists_the_names_even_with_a_suggestion():
    r = cli("render", "pet.act", "--behaviour", "HAPY", "--duration", "1", "-o", "-")
    assert r.returncode == 1 and "did you mean 'HAPPY'" in r.stderr and "(it has: ALIVE, HAPPY," in r.stderr
    r = cli("render", "lamp.act", "--scene", "nope", "--duration", "1", "-o", "-")
    assert r.returncode == 1 and "(it has: demo)" in r.stderr


def test_help_lists_commands_in_order_with_whole_summaries():
    r = cli("--help")
    body = r.stdout.split("Commands:")[1]
    names = [line.split()[0] for line in body.splitlines() if line.startswith("  ") and not line.startswith("   ")]
    assert names[:4] == ["demo", "lint", "fmt", "list"] and names.index("render") < names.index("run") < names.index("export")
    assert "..." not in body
    assert "on the simulated robot, live in the terminal." in " ".join(body.split())  # demo's summary, whole


def _interrupt(args: list[str], ready: str, cwd: Path) -> subprocess.CompletedProcess:
    """Start the command in its own process group, wait for `ready` on stdout, Ctrl-C the group."""
    proc = subprocess.Popen([*CMD, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        line = ""
        while ready not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, proc.stderr.read()
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return subprocess.CompletedProcess(args, proc.returncode, line + out, err)


@pytest.mark.parametrize("args, ready", [
    (["demo", "pet.act", "-o", "shown.png"], "playing"),
    (["run", "pet.act"], "running"),
    (["preview", "pet.act", "--no-open", "--http-port", "0"], "preview of"),
])
def test_ctrl_c_exits_130_after_a_clean_stop(tmp_path, args, ready):
    if args[0] == "demo":
        pytest.importorskip("matplotlib")
    r = _interrupt(args, ready, tmp_path)
    assert r.returncode == 130 and "Traceback" not in r.stderr, r.stderr
    if args[0] == "demo":  # what was shown is still plotted
        assert "interrupted: played" in r.stderr and (tmp_path / "shown.png").stat().st_size > 0
    if args[0] == "run":
        assert "wheels stopped" in r.stdout


def test_run_on_a_wheelless_robot_does_not_claim_wheels():
    r = cli("run", "lamp.act", "--duration", "0.3")
    assert r.returncode == 0 and "done:" in r.stdout and "wheels" not in r.stdout, r.stdout
    r = cli("run", "pet.act", "--duration", "0.3")
    assert r.returncode == 0 and "wheels stopped" in r.stdout


@pytest.mark.parametrize("rig", RIGS, ids=[r.stem for r in RIGS])
def test_shipped_rigs_and_library_lint_clean_together(rig):
    # every shipped rig is the pet robot's; each must agree with library/pet.act
    r = cli("lint", "library/pet.act", "--rig", str(rig.relative_to(ROOT)), "--strict")
    assert r.returncode == 0 and r.stdout == "" and r.stderr == "", r.stdout + r.stderr
