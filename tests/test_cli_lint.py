"""`animotion lint`: the concise text form with carets, JSON, exit codes, never a traceback."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from animotion.cli import main

from conftest import ROBOT


def lint(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(["lint", *map(str, args)])
    out, err = capsys.readouterr()
    return info.value.code, out, err


@pytest.fixture
def files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "good.act").write_text(ROBOT + "action A { (NECK, 0, 1, rsin) }\nbehaviour B { [A, 1] }\n")
    (tmp_path / "warn.act").write_text(ROBOT + "action A { }\n")
    (tmp_path / "bad.act").write_text(ROBOT + "action A {\n  (NECK, 0.1 0.2, rsin)\n}\nbehaviour B { [A, 1], [C, 2] }\n"
                                      "behaviour D rise 0 { }\n")
    return tmp_path


def test_clean_file_exits_0_silently(capsys, files):
    assert lint(capsys, "good.act") == (0, "", "")


def test_text_format_with_caret_and_every_error(capsys, files):
    code, out, _ = lint(capsys, "bad.act")
    assert code == 1
    assert out == (
        "bad.act:6:14: error[E102]: expected an operator or `,` in the tuple opened at 6:3, found `0.2`\n"
        "   6 |   (NECK, 0.1 0.2, rsin)\n"
        "                    ^^^\n"
        "bad.act:8:24: error[E206]: unknown action `C`\n"  # not `A`: its statement is broken, reported above
        "   8 | behaviour B { [A, 1], [C, 2] }\n"
        "                              ^\n"
        "bad.act:9:18: error[E104]: a duration needs a unit, e.g. `0 s` or `0 ms`\n"
        "   9 | behaviour D rise 0 { }\n"
        "                        ^\n"
    )


def test_semantic_errors_after_syntax_ok(capsys, files):
    (files / "sem.act").write_text(ROBOT + "behaviour B { [A, 1], [C, 2] }\n")
    code, out, _ = lint(capsys, "sem.act")
    assert code == 1
    assert out.splitlines()[0] == "sem.act:5:16: error[E206]: unknown action `A`"
    assert out.splitlines()[3] == "sem.act:5:24: error[E206]: unknown action `C`"


def test_warnings_pass_unless_strict(capsys, files):
    code, out, _ = lint(capsys, "warn.act")
    assert code == 0 and "warn.act:5:8: warning[W401]: action `A` is not used by any behaviour" in out
    assert lint(capsys, "--strict", "warn.act")[0] == 1


def test_json_shape(capsys, files):
    code, out, _ = lint(capsys, "--format", "json", "good.act", "bad.act", "warn.act")
    assert code == 1
    items = json.loads(out)
    assert [tuple(sorted(i)) for i in items] == [
        ("code", "col", "end_col", "end_line", "line", "message", "path", "severity")] * len(items)
    assert items[0] == {"path": "bad.act", "line": 6, "col": 14, "end_line": 6, "end_col": 17, "severity": "error",
                        "code": "E102", "message": "expected an operator or `,` in the tuple opened at 6:3, found `0.2`"}
    assert [(i["path"], i["code"]) for i in items] == [("bad.act", "E102"), ("bad.act", "E206"), ("bad.act", "E104"),
                                                ("warn.act", "W401")]


def test_missing_file_and_directory_are_diagnostics(capsys, files):
    code, out, err = lint(capsys, "nothere.act", ".")
    assert code == 1 and "Traceback" not in out + err
    assert "nothere.act:1:1: error[E200]: cannot read file `nothere.act`: No such file or directory" in out
    assert ".:1:1: error[E200]: file `.` is a directory, not an .act file" in out


def test_usage_errors_exit_2(capsys, files):
    assert lint(capsys)[0] == 2
    assert lint(capsys, "--format", "xml", "good.act")[0] == 2


def test_console_command_end_to_end_on_garbage(files):
    (files / "garbage.act").write_bytes(bytes(range(256)) * 10)
    proc = subprocess.run([sys.executable, "-m", "animotion", "lint", "garbage.act", "good.act"],
                          capture_output=True, text=True, cwd=files)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stdout.startswith("garbage.act:2:118: error[E100]: invalid UTF-8 (byte 0x80)")  # byte 128, after the \n at 10


EXIT_HANDLER = """
import atexit, sys
atexit.register(lambda: print("exit handler ran", file=sys.stderr))
sys.argv = ["animotion", *sys.argv[1:]]
from animotion.cli import main
main()
"""


@pytest.mark.parametrize("name, code", [("good.act", 0), ("warn.act", 0), ("bad.act", 1)])
def test_a_lint_process_ends_without_teardown_yet_says_everything(capsys, files, name, code):
    # a lint process skips the interpreter's teardown (cli.common.finish): its output is the
    # in-process lint's, byte for byte, its exit code too, and exit handlers still run
    rc, out, err = lint(capsys, name)
    proc = subprocess.run([sys.executable, "-c", EXIT_HANDLER, "lint", name], capture_output=True, text=True,
                          cwd=files, timeout=120)
    assert (proc.returncode, proc.stdout) == (rc, out) == (code, out)
    assert proc.stderr == err + "exit handler ran\n"
    assert out or name == "good.act"


def test_a_compile_process_writes_a_whole_plan_before_it_ends(files):
    from animotion.runtime.plan import Plan

    proc = subprocess.run([sys.executable, "-m", "animotion", "compile", "good.act", "-o", "good.plan"],
                          capture_output=True, text=True, cwd=files, timeout=120)
    assert proc.returncode == 0, proc.stderr
    plan = Plan.load(files / "good.plan")  # a truncated file would not load
    assert list(plan.dof_names) == ["NECK", "WHEEL"]


def test_a_lint_into_a_closed_pipe_ends_quietly(files):
    proc = subprocess.run(f"{sys.executable} -m animotion lint bad.act | head -c 10", shell=True,
                          capture_output=True, text=True, cwd=files, timeout=120)
    assert len(proc.stdout) == 10 and "Traceback" not in proc.stderr


FAST = """robot r {
    dof NECK absolute rest 0.5
    dof WHEEL relative
}
action SHAKE tempo 4 { (NECK, 0.1, 0.9, rsin) }
behaviour B { [SHAKE, 1.0] }
"""
RIG = """driver = "sim"
[dof.NECK]
channel = 0
min = 0
max = 1
max_speed = 2.0
[dof.WHEEL]
channel = 1
min = -1
max = 1
"""


def test_lint_with_a_rig_checks_speed_and_the_rig_file(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "fast.act").write_text(FAST)
    (tmp_path / "r.toml").write_text(RIG)
    code, out, _ = lint(capsys, "fast.act", "--rig", "r.toml")
    # |HIGH − LOW| 0.8 × max |rsin'| π × tempo 4 = 10.05 /s > max_speed 2 /s
    assert code == 0
    assert out.startswith("fast.act:5:24: warning[W410]: NECK moves at up to 10.1 /s")
    code, out, _ = lint(capsys, "fast.act")  # without --rig the rule has nothing to check against
    assert (code, out) == (0, "")
    (tmp_path / "r.toml").write_text(RIG + "max_sped = 1\n")
    code, out, _ = lint(capsys, "fast.act", "--rig", "r.toml")
    assert code == 1
    assert "r.toml:11:1: error[E502]: unknown key `max_sped` in [dof.WHEEL]" in out


def test_a_missing_file_suggests_the_library(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = lint(capsys, "pets.act")
    assert code == 1
    assert out.startswith("pets.act:1:1: error[E200]: cannot read file `pets.act`: No such file or directory;"
                          " did you mean the library's `pet.act`?")
