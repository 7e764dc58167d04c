"""Atomic writes: a writer that fails half way leaves the previous file as it was."""
import pytest

from animotion.diagnostics import OutputError
from animotion.files import atomic_open, atomic_path, check_output, write_atomic


def test_failure_half_way_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "trace.csv"
    out.write_text("old\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(out) as tmp:
            with open(tmp, "w") as f:
                f.write("half a")
            raise KeyboardInterrupt
    assert out.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["trace.csv"]


def test_success_replaces_and_keeps_the_suffix_for_format_sniffing(tmp_path):
    out = tmp_path / "plot.png"
    with atomic_path(out) as tmp:
        assert tmp.endswith(".png") and tmp != str(out)
        open(tmp, "wb").write(b"new")
    assert out.read_bytes() == b"new"


def test_streaming_writer_replaces_on_success_and_vanishes_on_error(tmp_path):
    out = tmp_path / "log.csv"
    out.write_text("old\n")
    with atomic_open(out, "w", newline="") as f:
        f.write("t,a\r\n")
        assert out.read_text() == "old\n"  # nothing shows until the block ends
    assert out.read_bytes() == b"t,a\r\n"
    with pytest.raises(RuntimeError):
        with atomic_open(out, "wb") as f:
            f.write(b"half")
            raise RuntimeError("the writer failed")
    assert out.read_bytes() == b"t,a\r\n" and [p.name for p in tmp_path.iterdir()] == ["log.csv"]


def test_refusals_name_the_path_and_touch_nothing(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "link").symlink_to("dir")
    for name, words in (("dir", "is a folder"), ("link", "symbolic link"), ("nope/x", "there is no folder")):
        with pytest.raises(OutputError, match=words) as e:
            write_atomic(tmp_path / name, "x")
        assert str(tmp_path / name) in str(e.value)
        with pytest.raises(OutputError, match=words):
            check_output(tmp_path / name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "link"] and not list((tmp_path / "dir").iterdir())


def test_a_long_name_still_gets_a_temporary(tmp_path):
    out = tmp_path / ("n" * 250 + ".csv")
    write_atomic(out, "ok\n")
    assert out.read_text() == "ok\n"


def test_sigterm_unwinds_only_while_a_temporary_exists(tmp_path):
    import signal

    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        pytest.skip("something else handles SIGTERM in this test process")
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(tmp_path / "out.csv") as f:
            f.write("half")
            signal.raise_signal(signal.SIGTERM)  # would kill the process and leave the temporary
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL and list(tmp_path.iterdir()) == []
