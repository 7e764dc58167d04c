"""A device on the far side of a pseudo-terminal.

The driver under test opens the slave path with pyserial, exactly as it would
open /dev/ttyUSB0; the emulator reads the master end and answers like the
device. Runs as a thread (``start()``) or as its own process (``python -m
emulators.<device>``, printing the slave path on its first line).
"""
from __future__ import annotations

import os
import select
import sys
import threading
import time
import tty


class PtyDevice(threading.Thread):
    def __init__(self):
        super().__init__(daemon=True)
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo, no line editing, before anyone opens it
        self.path = os.ttyname(self.slave)
        self.received = bytearray()
        self.silent = False  # a device that stops answering
        self._halt = threading.Event()
        self._lock = threading.Lock()

    def handle(self, data: bytes) -> bytes:
        """Consume bytes from the host; return the bytes to answer."""
        return b""

    def run(self) -> None:
        while not self._halt.is_set():
            try:
                r, _, _ = select.select([self.master], [], [], 0.05)
            except (OSError, ValueError):
                return
            if not r:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                continue  # EIO while no one holds the slave open
            if not data:
                continue
            with self._lock:
                self.received += data
                reply = self.handle(data)
            if reply and not self.silent:
                os.write(self.master, reply)

    def settle(self, quiet: float = 0.1, timeout: float = 5.0) -> None:
        """Return once every byte the host wrote has been handled and none has come
        for `quiet` seconds (at most `timeout`): the host process may exit before this
        thread has read its last bytes from the pty, so a test reads what the device
        got only after this."""
        end = time.monotonic() + timeout
        seen, since = -1, time.monotonic()
        while time.monotonic() < end:
            with self._lock:
                n = len(self.received)
                pending = bool(select.select([self.master], [], [], 0)[0])
            if n != seen or pending:
                seen, since = n, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return
            time.sleep(0.01)

    def stop(self) -> None:
        self._halt.set()
        self.join(1)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()


def serve_main(device: PtyDevice) -> None:
    """Process mode: print the pty path, then serve until killed."""
    print(device.path, flush=True)
    device.start()
    try:
        while device.is_alive():
            device.join(0.5)
    except KeyboardInterrupt:
        pass
    sys.exit(0)
