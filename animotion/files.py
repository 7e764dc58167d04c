"""The one writer of output files: plans, renders, plots, golden files.

Every output goes through it, so that writing never destroys what it replaces
(a live log, which others follow as it grows, is the one exception to
atomicity: `open_live`):

- it is atomic: the data goes to a temporary file beside the output, renamed
  over it only once complete (and flushed to disk); an error, Ctrl-C or
  SIGTERM half way leaves the previous file as it was and no temporary behind;
- it replaces only a regular file (or writes where nothing is): never a
  device, a FIFO, a socket, a folder, nor a symbolic link (writing through a
  link would replace whatever it points at, a source file say);
- a replaced file keeps its permission bits (and its owner where allowed); a
  new file gets the umask's, as `open()` would give it;
- a missing or read-only folder is an `OutputError` naming the path, raised
  before anything is computed when the caller checks first (`check_output`).

Standard library only: the runtime uses it too.
"""
from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path
from typing import IO, Iterator

from animotion.diagnostics import OutputError

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
_READ_ONLY = (errno.EACCES, errno.EPERM, errno.EROFS)
_NAME_KEEP = 80  # characters of the output's name kept in the temporary's (NAME_MAX is 255)


def check_output(output: str | os.PathLike) -> Path:
    """`output` as a Path when it may be written; OutputError otherwise.

    Its folder must exist and take new files (tried for real: as root a
    read-only folder passes `os.access`), and it must be absent or a regular file.
    """
    out = Path(output)
    _existing(out)
    fd, tmp = _create_temporary(out)
    try:
        os.close(fd)
    finally:
        os.unlink(tmp)
    return out


@contextlib.contextmanager
def atomic_open(output: str | os.PathLike, mode: str = "w", *, encoding: str | None = None,
                newline: str | None = None) -> Iterator[IO]:
    """A file object to stream an output into; it replaces `output` when the block ends
    without an exception, and disappears otherwise. `mode` is "w" or "wb"."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes a new file: mode 'w' or 'wb', not {mode!r}")
    if mode == "w" and encoding is None:
        encoding = "utf-8"
    with _temporary(Path(output)) as (fd, _):
        with os.fdopen(fd, mode, encoding=encoding, newline=newline) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())


@contextlib.contextmanager
def atomic_path(output: str | os.PathLike) -> Iterator[str]:
    """A temporary path (same folder, same suffix, so writers can sniff the format)
    for writers that open files by name; it replaces `output` on success.
    Prefer `atomic_open` where the writer takes a file object."""
    with _temporary(Path(output)) as (fd, tmp):
        os.close(fd)
        yield tmp
        with open(tmp, "rb") as f:  # what the writer closed may still sit in the page cache
            os.fsync(f.fileno())


def write_atomic(output: str | os.PathLike, data: str | bytes, *, encoding: str = "utf-8") -> None:
    """Write all of `data` to `output` atomically (text is written as given: no newline translation)."""
    if isinstance(data, bytes):
        with atomic_open(output, "wb") as f:
            f.write(data)
    else:
        with atomic_open(output, "w", encoding=encoding, newline="") as f:
            f.write(data)


def open_live(output: str | os.PathLike, *, encoding: str = "utf-8") -> IO[str]:
    """A line-buffered text file for a record that others follow while it grows (the
    simulated robot's command log), so it is written in place rather than atomically.
    It is checked like every output (a regular file or nothing, never a link, a FIFO
    or a device, in a folder that exists and takes files); a replaced log keeps its mode."""
    out = Path(output)
    _existing(out)
    flags = os.O_WRONLY | os.O_CREAT | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOFOLLOW", 0) | os.O_NONBLOCK
    try:
        fd = os.open(out, flags, 0o666)  # non-blocking: a FIFO that appeared meanwhile must not hang us
    except OSError as e:
        raise _folder_error(out, e) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OutputError(f"{out} is not a regular file: an output only ever replaces a regular file")
        os.set_blocking(fd, True)
        os.ftruncate(fd, 0)
        return os.fdopen(fd, "w", buffering=1, encoding=encoding, newline="")
    except BaseException:
        os.close(fd)
        raise


# ---------------------------------------------------------------- internals


def _existing(out: Path) -> os.stat_result | None:
    """The output's own status (a link is not followed), None when absent; OutputError
    when it is anything but a regular file."""
    try:
        st = os.lstat(out)
    except FileNotFoundError:
        return None  # a missing folder is reported when the temporary cannot be created
    except NotADirectoryError:
        raise OutputError(f"cannot write {out}: {_first_non_folder(out)} is not a folder") from None
    except OSError as e:
        raise OutputError(f"cannot write {out}: {e.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        raise OutputError(f"{out} is a symbolic link (to {os.readlink(out)}): an output never writes through"
                          " a link; name the file itself, or remove the link")
    if not stat.S_ISREG(st.st_mode):
        kind = next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")
        raise OutputError(f"{out} is {kind}: an output only ever replaces a regular file")
    if not os.access(out, os.W_OK):  # what `>` would refuse, the rename must not get around
        raise OutputError(f"cannot write {out}: the file is read-only")
    return st


@contextlib.contextmanager
def _temporary(out: Path) -> Iterator[tuple[int, str]]:
    """(fd, path) of a new file beside `out`, renamed over it when the block succeeds
    and removed when it fails."""
    old = _existing(out)
    with _sigterm_unwinds():
        fd, tmp = _create_temporary(out)
        try:
            yield fd, tmp
            _replace(tmp, out, old)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise


@contextlib.contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    """While a temporary exists, SIGTERM (`kill`, a CI job's timeout) unwinds like Ctrl-C,
    so the temporary is removed rather than left behind by a killed process. Only the
    default action is replaced: a handler someone installed, or SIG_IGN, stays."""
    import signal  # here: every start that may write imports this module, few write

    ours = False
    with contextlib.suppress(ValueError):  # not the main thread: signals are the main thread's
        if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
            signal.signal(signal.SIGTERM, _interrupt)
            ours = True
    try:
        yield
    finally:
        if ours:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _create_temporary(out: Path) -> tuple[int, str]:
    """(fd, path) of a new, empty file beside `out`; mode 0666 less the umask, as `open()` gives."""
    folder = out.parent
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(100):
        # os.urandom(4).hex() is secrets.token_hex(4), without importing secrets (~9 ms: hashlib, random)
        tmp = str(folder / f".{out.name[:_NAME_KEEP]}.{os.urandom(4).hex()}{out.suffix or '.tmp'}")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
        except OSError as e:
            raise _folder_error(out, e) from None
    raise OutputError(f"cannot write {out}: no free temporary name in {folder}")


def _folder_error(out: Path, e: OSError) -> OutputError:
    folder = out.parent
    if not folder.is_dir():
        culprit = _first_non_folder(out)
        if culprit.exists():
            return OutputError(f"cannot write {out}: {culprit} is not a folder")
        return OutputError(f"cannot write {out}: there is no folder {folder}")
    if e.errno in _READ_ONLY:
        return OutputError(f"cannot write {out}: the folder {folder} is read-only ({e.strerror})")
    return OutputError(f"cannot write {out}: {e.strerror}")


def _first_non_folder(out: Path) -> Path:
    for p in reversed(out.parents):
        if p.exists() and not p.is_dir():
            return p
    return out.parent


def _replace(tmp: str, out: Path, old: os.stat_result | None) -> None:
    """Give `tmp` the mode (and owner) of the file it replaces, then rename it into place."""
    try:
        if old is not None:
            os.chmod(tmp, stat.S_IMODE(old.st_mode) & 0o777)
            st = os.lstat(tmp)
            if (st.st_uid, st.st_gid) != (old.st_uid, old.st_gid):
                with contextlib.suppress(OSError):  # only root may give a file away
                    os.chown(tmp, old.st_uid, old.st_gid)
        _existing(out)  # still nothing but a regular file there?
        os.replace(tmp, out)
    except OSError as e:
        raise OutputError(f"cannot write {out}: {e.strerror}") from None
    with contextlib.suppress(OSError):  # make the rename itself durable
        dir_fd = os.open(out.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
