"""`render`'s files: NPZ uncompressed by default, --compress and --dtype on request, CSV streamed."""
from __future__ import annotations

import io
import os
import pty
import select
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from animotion.compiler import compile_source
from animotion.runtime import export
from animotion.runtime.engine import render

SOURCE = """
robot r {
    dof A absolute rest 0.5
    dof B absolute rest 0.5
    dof C absolute rest 0.5
    dof D relative
}
action SWAY { (A, 0.2, 0.8, rsin) (B, 0.3, 0.7, rcos) (C, 0.4, 0.6, rsin(t / 2)) (D, -0.1, 0.1, rsin) }
behaviour GO { [SWAY, 1.0] }
"""


@pytest.fixture(scope="module")
def act_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("files") / "sway.act"
    p.write_text(SOURCE)
    return p


@pytest.fixture(scope="module")
def reference():
    """The same motion rendered in this process, float64."""
    return render(compile_source(SOURCE, "sway.act").plan, behaviour="GO", duration=2.0, rate=50.0)


def _render(act_file, out, *extra):
    return subprocess.run([sys.executable, "-m", "animotion", "render", str(act_file), "--behaviour", "GO",
                           "--duration", "2", "--rate", "50", "-o", str(out), *extra],
                          capture_output=True, text=True, timeout=120)


def _compression(path) -> set[int]:
    with zipfile.ZipFile(path) as z:
        return {info.compress_type for info in z.infolist()}


def test_npz_is_uncompressed_float64_by_default(act_file, tmp_path, reference):
    out = tmp_path / "r.npz"
    r = _render(act_file, out)
    assert r.returncode == 0, r.stderr
    assert _compression(out) == {zipfile.ZIP_STORED}
    z = np.load(out)
    assert z["values"].dtype == np.float64 and z["t"].dtype == np.float64
    np.testing.assert_array_equal(z["values"], reference.values)
    np.testing.assert_array_equal(z["t"], np.arange(100) / 50.0)
    assert list(z["dof_names"]) == ["A", "B", "C", "D"] and z["activations"].shape == (100, 1)


def test_compress_opts_in_to_deflate_with_the_same_arrays(act_file, tmp_path, reference):
    out = tmp_path / "r.npz"
    assert _render(act_file, out, "--compress").returncode == 0
    assert _compression(out) == {zipfile.ZIP_DEFLATED}
    np.testing.assert_array_equal(np.load(out)["values"], reference.values)


def test_float32_halves_values_and_keeps_times_exact(act_file, tmp_path, reference):
    out = tmp_path / "r.npz"
    r = _render(act_file, out, "--dtype", "float32")
    assert r.returncode == 0, r.stderr
    z = np.load(out)
    assert z["values"].dtype == np.float32 and z["activations"].dtype == np.float32
    assert z["t"].dtype == np.float64
    np.testing.assert_allclose(z["values"], reference.values, rtol=0, atol=1e-7)


@pytest.mark.parametrize("extra", [["--compress"], ["--dtype", "float32"]])
def test_npz_options_on_csv_are_a_usage_error(act_file, tmp_path, extra):
    r = _render(act_file, tmp_path / "r.csv", *extra)
    assert r.returncode == 2 and "apply to NPZ output" in r.stderr
    assert not (tmp_path / "r.csv").exists()


def test_bad_dtype_is_a_usage_error(act_file, tmp_path):
    r = _render(act_file, tmp_path / "r.npz", "--dtype", "float16")
    assert r.returncode == 2 and "float16" in r.stderr and "Traceback" not in r.stderr


def test_csv_streams_in_chunks_with_the_same_bytes(reference, monkeypatch):
    whole = io.StringIO()
    export.write_csv(reference, whole)
    monkeypatch.setattr(export, "ROWS_PER_WRITE", 7)
    chunked, seen = io.StringIO(), []
    export.write_csv(reference, chunked, progress=lambda k, n: seen.append((k, n)))
    assert chunked.getvalue() == whole.getvalue()
    assert seen == [(min(k, 100), 100) for k in range(7, 107, 7)]
    # checked by hand: t printed %.9g, values %.9f, rest pose A = 0.5 at t = 0, D a wheel at 0
    lines = whole.getvalue().splitlines()
    assert lines[0] == "t,A,B,C,D" and len(lines) == 101
    assert lines[1] == "0,0.500000000,0.500000000,0.500000000,0.000000000"
    assert lines[2].startswith("0.02,")


def test_csv_writing_shows_a_progress_bar_on_a_terminal(act_file, tmp_path):
    """A real pty as stderr: a long CSV gets a `writing` bar, and the file is complete."""
    out = tmp_path / "long.csv"
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "animotion", "render", str(act_file), "--behaviour", "GO",
                             "--duration", "130", "--rate", "4000", "-o", str(out)], stderr=slave, stdout=subprocess.DEVNULL)
    os.close(slave)
    seen = b""
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 120)
            if not ready:
                break
            try:
                data = os.read(master, 4096)
            except OSError:  # the child closed its side
                break
            if not data:
                break
            seen += data
    finally:
        os.close(master)
        assert proc.wait(timeout=120) == 0, seen
    assert b"writing" in seen
    with open(out, "rb") as f:
        f.seek(-200, os.SEEK_END)
        last = f.read().splitlines()[-1].decode()
    assert last.startswith("129.99975,")  # frame 519999 of 520000, t = i / rate
