"""Outputs never destroy what they replace — driven through the real command line.

Every command that writes (`compile -o`, `render -o`, `plot -o`, `demo`'s
picture, `test --update`) goes through `animotion.files`: it refuses anything
but a regular file or nothing, keeps a replaced file's mode, never writes
through a symbolic link, reports a missing or read-only folder as a plain
error (exit 2), and leaves no temporary behind on any failure, Ctrl-C included.

Tests run as root, where a 0555 folder is still writable; the read-only folders
here are ones root cannot write either: an immutable folder (`chattr +i`, when
the file system allows it) and /sys (sysfs refuses new files even to root).
"""
from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

TINY = "robot r { dof A absolute }\naction X { (A, 0.4, 0.6, rsin) }\nbehaviour Q { [X, 1.0] }\n"

# one output of each command that writes, as (argv before the output, output suffix)
WRITERS = {
    "compile": (["compile", "pet.act", "-o"], ".plan"),
    "render": (["render", "pet.act", "--behaviour", "HAPPY", "--duration", "1", "--rate", "10", "-o"], ".csv"),
    "render-npz": (["render", "pet.act", "--behaviour", "HAPPY", "--duration", "1", "--rate", "10", "-o"], ".npz"),
    "plot": (["plot", "pet.act", "--behaviour", "HAPPY", "--duration", "1", "--rate", "10", "-o"], ".png"),
    "demo": (["demo", "--duration", "0.5", "--no-realtime", "-o"], ".png"),
}


def cli(*args: str, cwd: Path, umask: int | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    def preexec() -> None:
        if umask is not None:
            os.umask(umask)

    return subprocess.run([sys.executable, "-m", "animotion", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, preexec_fn=preexec)


def write_with(name: str, out: Path, *, umask: int | None = None) -> subprocess.CompletedProcess:
    argv, _ = WRITERS[name]
    return cli(*argv, str(out), cwd=out.parent if out.parent.is_dir() else Path.cwd(), umask=umask)


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def assert_plain_error(r: subprocess.CompletedProcess, *words: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
    for w in words:
        assert w in r.stderr, r.stderr


@pytest.mark.parametrize("name", WRITERS)
def test_an_output_onto_a_fifo_is_refused_and_the_fifo_stays(tmp_path, name):
    fifo = tmp_path / f"pipe{WRITERS[name][1]}"
    os.mkfifo(fifo)  # a FIFO stands for any special file (it happened to /dev/full)
    r = write_with(name, fifo)
    assert_plain_error(r, str(fifo), "FIFO")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert leftovers(tmp_path) == []


def test_an_output_onto_a_device_is_refused_and_the_device_stays(tmp_path):
    full = tmp_path / "full.csv"
    try:
        os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))  # what /dev/full is, in a folder of our own
    except PermissionError:
        pytest.skip("creating a device node needs CAP_MKNOD")
    r = write_with("render", full)
    assert_plain_error(r, str(full), "character device")
    assert stat.S_ISCHR(os.lstat(full).st_mode) and os.lstat(full).st_rdev == os.makedev(1, 7)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("name", ["compile", "render", "render-npz", "plot"])
def test_a_replaced_output_keeps_its_mode_and_a_new_one_gets_the_umasks(tmp_path, name):
    old = tmp_path / f"old{WRITERS[name][1]}"
    old.write_bytes(b"previous")
    old.chmod(0o644)
    r = write_with(name, old, umask=0o077)  # the umask must not matter for a file that exists
    assert r.returncode == 0, r.stderr
    assert old.read_bytes() != b"previous" and stat.S_IMODE(old.stat().st_mode) == 0o644
    new = tmp_path / f"new{WRITERS[name][1]}"
    assert write_with(name, new, umask=0o027).returncode == 0
    assert stat.S_IMODE(new.stat().st_mode) == 0o640
    assert leftovers(tmp_path) == []


def test_an_npz_render_under_another_name_is_one_file(tmp_path):
    # numpy appends ".npz" to a file *name*; the writer hands it a file object instead
    out = tmp_path / "trace.data"
    r = cli("render", "pet.act", "--behaviour", "HAPPY", "--duration", "1", "--rate", "10", "--format", "npz",
            "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with np.load(out) as z:
        assert z["values"].shape == (10, 10)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.data"]


@pytest.mark.parametrize("name", WRITERS)
def test_an_output_that_is_a_symlink_is_refused_and_its_target_kept(tmp_path, name):
    victim = tmp_path / "victim.act"
    victim.write_text("# my program\n")
    link = tmp_path / f"out{WRITERS[name][1]}"
    link.symlink_to(victim.name)
    r = write_with(name, link)
    assert_plain_error(r, str(link), "symbolic link")
    assert victim.read_text() == "# my program\n" and os.readlink(link) == victim.name
    assert leftovers(tmp_path) == []


@pytest.fixture
def golden(tmp_path):
    """Two lint cases in a golden folder: `a` with a fresh expected file, `b` whose expected file is missing."""
    lint = tmp_path / "golden" / "lint"
    lint.mkdir(parents=True)
    for n in "ab":
        (lint / f"{n}.act").write_text(TINY)
    return lint


def test_update_never_writes_through_a_symlink_onto_a_source(golden):
    victim = golden.parent.parent / "victim.act"
    victim.write_text("# the animator's work\n")
    (golden / "a.lint.txt").symlink_to(os.path.relpath(victim, golden))
    r = cli("test", "--update", str(golden.parent), cwd=golden.parent.parent)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "ERROR lint/a" in r.stdout and "symbolic link" in r.stdout and "Traceback" not in r.stderr
    assert victim.read_text() == "# the animator's work\n" and (golden / "a.lint.txt").is_symlink()
    assert "updated lint/b" in r.stdout and (golden / "b.lint.txt").is_file()  # the other case still ran
    assert leftovers(golden) == []


def test_update_keeps_the_expected_files_mode(golden):
    expected = golden / "a.lint.txt"
    expected.write_text("stale\n")
    expected.chmod(0o664)
    r = cli("test", "--update", str(golden.parent), cwd=golden.parent.parent)
    assert r.returncode == 0, r.stdout + r.stderr
    assert expected.read_text() != "stale\n" and stat.S_IMODE(expected.stat().st_mode) == 0o664


@pytest.mark.parametrize("name", WRITERS)
def test_a_missing_folder_is_a_plain_error(tmp_path, name):
    out = tmp_path / "no" / "such" / f"out{WRITERS[name][1]}"
    r = cli(*WRITERS[name][0], str(out), cwd=tmp_path)
    assert_plain_error(r, f"there is no folder {out.parent}")
    assert list(tmp_path.iterdir()) == []


def test_a_file_in_the_path_is_a_plain_error(tmp_path):
    (tmp_path / "notes").write_text("not a folder\n")
    r = write_with("render", tmp_path / "notes" / "out.csv")
    assert_plain_error(r, f"{tmp_path / 'notes'} is not a folder")
    assert (tmp_path / "notes").read_text() == "not a folder\n"


@pytest.fixture
def immutable(tmp_path):
    """A folder root cannot write into: `chattr +i` (ext4, xfs, btrfs...); skipped where unsupported."""
    folder = tmp_path / "frozen"
    folder.mkdir()
    (folder / "keep.csv").write_text("kept\n")
    r = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"chattr +i is not available here: {r.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["chattr", "-i", str(folder)], check=True)


@pytest.mark.parametrize("name", WRITERS)
def test_a_read_only_folder_is_a_plain_error(immutable, name):
    out = immutable / f"out{WRITERS[name][1]}"
    r = cli(*WRITERS[name][0], str(out), cwd=immutable.parent)
    assert_plain_error(r, str(out), "read-only")
    assert sorted(p.name for p in immutable.iterdir()) == ["keep.csv"]


def test_update_in_a_read_only_folder_is_a_plain_error(golden):
    if subprocess.run(["chattr", "+i", str(golden)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available here")
    try:
        r = cli("test", "--update", str(golden.parent), cwd=golden.parent.parent)
        files = sorted(p.name for p in golden.iterdir())
    finally:
        subprocess.run(["chattr", "-i", str(golden)], check=True)
    assert r.returncode == 2 and "read-only" in r.stdout and "Traceback" not in r.stderr, (r.stdout, r.stderr)
    assert files == ["a.act", "b.act"]


def test_a_sysfs_folder_is_read_only_even_to_root():
    if not os.path.isdir("/sys/kernel"):
        pytest.skip("no sysfs")
    r = cli("render", "pet.act", "--behaviour", "HAPPY", "--duration", "1", "--rate", "10",
            "-o", "/sys/kernel/animotion-trace.csv", cwd=Path("/tmp"))
    assert_plain_error(r, "/sys/kernel/animotion-trace.csv", "read-only")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 130)])
def test_ctrl_c_or_kill_while_writing_keeps_the_old_file_and_no_temporary(tmp_path, sig, code):
    out = tmp_path / "trace.csv"
    out.write_text("the previous render\n")
    proc = subprocess.Popen([sys.executable, "-m", "animotion", "render", "pet.act", "--scene", "demo",
                             "--duration", "120", "--rate", "1000", "-o", str(out)],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        caught = False
        while proc.poll() is None and time.monotonic() < deadline and not caught:
            # the CSV being written: a temporary beside the output that has started to grow
            caught = any(p.name.startswith(".trace.csv.") and _size(p) > 0 for p in tmp_path.iterdir())
            if not caught:
                time.sleep(0.002)
        if caught:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if not caught:
        pytest.skip("the render finished before the test saw it writing")
    assert proc.returncode == code and "interrupted" in err and "Traceback" not in err, err
    assert out.read_text() == "the previous render\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.csv"]


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except FileNotFoundError:  # the guard's probe comes and goes
        return 0


def test_run_log_is_checked_like_every_output(tmp_path):
    run = ["run", "pet.act", "--behaviour", "HAPPY", "--duration", "0.3", "--log"]
    victim = tmp_path / "victim.act"
    victim.write_text("# mine\n")
    (tmp_path / "cmds.csv").symlink_to(victim.name)
    assert_plain_error(cli(*run, "cmds.csv", cwd=tmp_path), "cmds.csv", "symbolic link")
    assert victim.read_text() == "# mine\n"
    assert_plain_error(cli(*run, "no/cmds.csv", cwd=tmp_path), "there is no folder no")
    log = tmp_path / "old.csv"
    log.write_text("an old log\n")
    log.chmod(0o640)
    r = cli(*run, str(log), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert log.read_text().startswith("t,event,") and stat.S_IMODE(log.stat().st_mode) == 0o640


def test_a_read_only_output_is_refused_and_kept(tmp_path):
    out = tmp_path / "keep.csv"
    out.write_text("kept\n")
    if subprocess.run(["chattr", "+i", str(out)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available here")  # as root, chmod 0444 would not stop a write
    try:
        r = write_with("render", out)
        content = out.read_text()
    finally:
        subprocess.run(["chattr", "-i", str(out)], check=True)
    assert_plain_error(r, f"cannot write {out}: the file is read-only")
    assert content == "kept\n" and leftovers(tmp_path) == []
