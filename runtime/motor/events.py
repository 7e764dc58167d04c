"""Events from the motor loop to its parent, without ever waiting for the parent.

The loop must block on nothing but its own deadline, and the parent may be
slow (it drains once a second), stopped (SIGSTOP, a debugger) or gone. So
events travel as records on a plain pipe whose write end is non-blocking:

* a record is one JSON line ``["kind", "message"]\\n`` of at most
  ``MAX_RECORD`` bytes (messages are cut to fit), and ``MAX_RECORD`` is no more
  than ``PIPE_BUF``;
* POSIX makes a write of at most ``PIPE_BUF`` bytes to a pipe atomic: with
  ``O_NONBLOCK`` it either writes the whole record or fails with ``EAGAIN``
  when the pipe cannot take all of it -- never half a record;
* so a full pipe (the kernel's buffer, 64 KiB on Linux, is the queue's bound)
  costs one failed system call: the record is dropped and counted, and the
  count is published in the loop's statistics (``events_dropped``).

The reader (parent side) reads whatever is there, also without blocking, and
keeps a partial line for the next call. A closed write end (EOF) means the
loop has exited.
"""
from __future__ import annotations

import json
import os
import select

MAX_RECORD = min(512, select.PIPE_BUF)  # 512: the smallest PIPE_BUF POSIX allows


def encode_record(kind: str, msg: str) -> bytes:
    """One record, cut so that it fits MAX_RECORD bytes (a whole line)."""
    rec = json.dumps([kind, msg]).encode("utf-8") + b"\n"
    while len(rec) > MAX_RECORD:
        msg = msg[: max(0, len(msg) - (len(rec) - MAX_RECORD) - 3)] + "…"
        rec = json.dumps([kind, msg]).encode("utf-8") + b"\n"
    return rec


class EventWriter:
    """Child side: `put` never blocks; what the pipe cannot hold is dropped and counted."""

    def __init__(self, fd: int):
        self.fd = fd
        os.set_blocking(fd, False)
        self.dropped = 0
        self.closed = False

    def put(self, kind: str, msg: str = "") -> bool:
        if self.closed:
            self.dropped += 1
            return False
        try:
            os.write(self.fd, encode_record(kind, msg))  # atomic: all of it, or EAGAIN
            return True
        except BlockingIOError:
            self.dropped += 1
            return False
        except OSError:  # the reader is gone (EPIPE): nobody to tell
            self.closed = True
            self.dropped += 1
            return False


class EventReader:
    """Parent side: `read` returns the complete records that have arrived, never waits."""

    def __init__(self, fd: int):
        self.fd = fd
        os.set_blocking(fd, False)
        self.buf = b""
        self.eof = False

    def wait(self, timeout: float) -> bool:
        """True when something (a record or EOF) can be read within `timeout` seconds."""
        if self.eof:
            return True
        try:
            r, _, _ = select.select([self.fd], [], [], timeout)
        except (OSError, ValueError):
            return True
        return bool(r)

    def read(self) -> list[tuple[str, str]]:
        while not self.eof:
            try:
                chunk = os.read(self.fd, 65536)
            except BlockingIOError:
                break
            except OSError:
                self.eof = True
                break
            if not chunk:
                self.eof = True
                break
            self.buf += chunk
        out = []
        *lines, self.buf = self.buf.split(b"\n")
        for ln in lines:
            try:
                kind, msg = json.loads(ln.decode("utf-8"))
            except (ValueError, TypeError):
                continue  # cannot happen with atomic records; never crash the parent on it
            out.append((str(kind), str(msg)))
        return out
