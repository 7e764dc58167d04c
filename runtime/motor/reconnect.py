"""A serial port that survives its device vanishing.

Opened through ``serial.serial_for_url`` so a device path, a pty, ``loop://``
and ``socket://host:port`` all work. The first open fails loudly (a missing port
is a clear error); a port that fails mid-run is closed and reopened with
exponential backoff, one attempt per due time, from the motor loop itself --
nothing here blocks, so the watchdog keeps running while the device is gone.
Writes while the port is down are dropped and counted.

Writes never wait either. A device that stops reading (a pty nobody reads, a
board stuck in its bootloader) fills the kernel's buffer, and pyserial's own
``write`` would then wait up to its write timeout on every frame (or, with a
timeout of 0, spin on EAGAIN). So where the port has a file descriptor, bytes
go straight to it with one non-blocking ``os.write``: what the kernel does not
take is kept as the *pending* tail of that frame and finished first on the next
write, and a new frame that arrives while a tail is still pending is dropped
(counted) -- frames stay whole on the wire and the loop never waits. `close`
gives the last frame a bounded time to drain, then discards what is left.
"""
from __future__ import annotations

import os
import queue
import time
from typing import Callable

import serial

from animotion.diagnostics import DriverCommunicationError

WRITE_TIMEOUT = 0.02  # ports without a file descriptor (loop://, rfc2217://): the longest a write may take
CLOSE_DRAIN = 0.25  # seconds the final frame may take to leave before the port closes regardless


def open_serial(url: str, baud: int) -> serial.SerialBase:
    """Open `url` non-blocking (reads return what is there); raise a clear error."""
    try:
        s = serial.serial_for_url(url, baudrate=baud or 115200, timeout=0, write_timeout=WRITE_TIMEOUT, do_not_open=True)
        s.open()
        return s
    except (serial.SerialException, OSError, ValueError) as e:
        msg = str(e)
        if isinstance(e, FileNotFoundError) or "No such file" in msg or "could not open port" in msg:
            raise DriverCommunicationError(f"cannot open port {url}: {_reason(e)}") from None
        raise DriverCommunicationError(f"cannot open port {url}: {msg}") from None


def _reason(e: Exception) -> str:
    s = str(e)
    if "No such file" in s:
        return "no such device (is it plugged in? check --port or the rig's `port`)"
    if "Permission denied" in s:
        return "permission denied (add yourself to the `dialout` group)"
    return s


class Port:
    def __init__(self, url: str, baud: int, *, backoff: tuple[float, float] = (0.05, 2.0),
                 opener: Callable[[str, int], serial.SerialBase] = open_serial, clock=time.monotonic,
                 on_event: Callable[[str], None] | None = None):
        self.url, self.baud = url, baud
        self.backoff_min, self.backoff_max = backoff
        self.opener, self.clock = opener, clock
        self.on_event = on_event or (lambda msg: None)
        self.s: serial.SerialBase | None = None
        self.up = False
        self.reconnects = 0
        self.dropped_writes = 0
        self.failures = 0
        self.last_error = ""
        self._delay = self.backoff_min
        self._next_try = 0.0
        self.pending = b""  # the unwritten tail of the last frame
        self.discarded = 0  # bytes `close` had to throw away (the last frame did not get out)
        self._fd: int | None = None

    def _attach(self, s: serial.SerialBase) -> None:
        self.s = s
        self.pending = b""
        try:
            self._fd = s.fileno()
            os.set_blocking(self._fd, False)
        except (AttributeError, NotImplementedError, OSError, ValueError, TypeError):
            self._fd = None  # loop:// and friends: pyserial's write with a tiny timeout
        self.up = True

    def open(self) -> None:
        self._attach(self.opener(self.url, self.baud))

    def _lost(self, e: Exception) -> None:
        self.last_error = str(e) or type(e).__name__
        self.failures += 1
        if self.up:
            self.on_event(f"port {self.url} lost ({self.last_error}); reconnecting")
        self.up = False
        try:
            if self.s is not None:
                self.s.close()
        except Exception:
            pass
        self.s = None
        self._fd = None
        self.pending = b""
        self._delay = self.backoff_min
        self._next_try = self.clock() + self._delay

    def _write_some(self, data: bytes) -> int:
        """Write what the port takes right now; never waits. Raises on a lost port."""
        if self._fd is not None:
            try:
                return os.write(self._fd, data)
            except (BlockingIOError, InterruptedError):
                return 0
        try:
            n = self.s.write(data)
            return len(data) if n is None else int(n)
        except (serial.SerialTimeoutException, queue.Full):  # loop:// raises queue.Full when its buffer is full
            return 0

    def flush_pending(self) -> bool:
        """Push the pending tail on; True when nothing is left of it."""
        if self.pending and self.up:
            try:
                n = self._write_some(self.pending)
            except (serial.SerialException, OSError) as e:
                self._lost(e)
                return False
            self.pending = self.pending[n:]
        return not self.pending

    def write(self, data: bytes) -> bool:
        """Hand a whole frame to the port without waiting; False when it was dropped."""
        if not self.up or not self.flush_pending():
            self.dropped_writes += 1  # down, or the device stopped reading: drop, don't wait
            return False
        try:
            n = self._write_some(data)
        except (serial.SerialException, OSError) as e:
            self._lost(e)
            self.dropped_writes += 1
            return False
        if n <= 0:
            self.dropped_writes += 1
            return False
        self.pending = bytes(data[n:])
        return True

    def read_available(self) -> bytes:
        if not self.up:
            return b""
        try:
            n = self.s.in_waiting
            return self.s.read(n) if n else b""
        except (serial.SerialException, OSError) as e:
            self._lost(e)
            return b""

    def flush_input(self) -> None:
        if self.up:
            try:
                self.s.reset_input_buffer()
            except (serial.SerialException, OSError) as e:
                self._lost(e)

    def maybe_reopen(self) -> bool:
        """One reopen attempt if due; True when the port just came back."""
        if self.up:
            return False
        now = self.clock()
        if now < self._next_try:
            return False
        try:
            s = self.opener(self.url, self.baud)
        except Exception as e:
            self.last_error = str(e)
            self._delay = min(self._delay * 2.0, self.backoff_max)
            self._next_try = now + self._delay
            return False
        self._attach(s)
        self.reconnects += 1
        self.on_event(f"port {self.url} back (reconnect #{self.reconnects})")
        return True

    def _unsent(self) -> int:
        try:
            return len(self.pending) + (self.s.out_waiting if self._fd is not None else 0)
        except Exception:
            return len(self.pending)

    def close(self, drain: float = CLOSE_DRAIN) -> None:
        """Let the last frame leave for at most `drain` seconds, then close. (pyserial's
        flush() would wait on tcdrain forever for a device that stopped reading.)"""
        if self.s is not None:
            end = self.clock() + drain
            while self.up and self._unsent() and self.clock() < end:
                self.flush_pending()
                time.sleep(0.001)
            self.discarded = self._unsent() if self.up else len(self.pending)
            if self.up and self.discarded:
                try:
                    self.s.reset_output_buffer()  # or close() would wait for it (a tty's closing_wait)
                except Exception:
                    pass
            try:
                self.s.close()
            except Exception:
                pass
        self.s = None
        self._fd = None
        self.up = False
