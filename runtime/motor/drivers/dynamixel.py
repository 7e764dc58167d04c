"""ROBOTIS Dynamixel, Protocol 2.0 (e-Manual "DYNAMIXEL Protocol 2.0"), X-series control table.

Packet: ``FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAMS... | CRC_L CRC_H``.
LEN counts INST + (stuffed) PARAMS + CRC. CRC-16 polynomial 0x8005 (init 0, not
reflected) over everything from the header to the last parameter, computed on
the packet as sent, i.e. after byte stuffing.

Byte stuffing: wherever ``FF FF FD`` occurs in INST+PARAMS, an extra ``FD`` is
sent after it (``FF FF FD FD``), so a header can never appear inside a packet;
the receiver removes it. (The official Python SDK 4.1.0 skips this for some
payloads and sends packets a servo will misparse; this codec stuffs every one.)

Control table (X-series): Operating Mode 11 (1 = velocity, 3 = position; EEPROM,
writable only while torque is off), Torque Enable 64, Goal Velocity 104 (4 bytes,
signed), Goal Position 116 (4 bytes), Present Position 132 (4 bytes).

Start-up per servo: Ping; Read Operating Mode; Torque Enable 0; Operating Mode
(3 for absolute DOFs, 1 for relative ones); Torque Enable 1. A servo found in
velocity mode -- a wheel, as a previous run left it -- that the program now
calls absolute is refused unless the rig itself declares `kind = "absolute"`:
a plan re-marking a wheel must not make the watchdog hold it at speed. Each frame: one Sync Write (0x83) of Goal
Position for the absolute DOFs and one of Goal Velocity for the relative DOFs.
Kill: Goal Velocity 0 to the wheels, then Torque Enable 0 to every servo.
Every so often one servo's Present Position is read; its status packet is
collected on a later frame, never waited for.
"""
from __future__ import annotations

import struct
import time
from dataclasses import dataclass

import numpy as np

from animotion.diagnostics import DriverError

from .base import Driver, ReplyWait

HEADER = b"\xff\xff\xfd\x00"
BROADCAST = 0xFE
PING, READ, WRITE, REG_WRITE, ACTION, REBOOT, STATUS, SYNC_READ, SYNC_WRITE = 0x01, 0x02, 0x03, 0x04, 0x05, 0x08, 0x55, 0x82, 0x83

ADDR_OPERATING_MODE, ADDR_TORQUE_ENABLE = 11, 64
ADDR_GOAL_VELOCITY, ADDR_GOAL_POSITION, ADDR_PRESENT_POSITION = 104, 116, 132
MODE_VELOCITY, MODE_POSITION = 1, 3

ERRORS = {1: "result fail", 2: "instruction error", 3: "CRC error", 4: "data range error",
          5: "data length error", 6: "data limit error", 7: "access error"}


def _crc_table() -> list[int]:
    table = []
    for i in range(256):
        c = i << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x8005) if c & 0x8000 else (c << 1)
        table.append(c & 0xFFFF)
    return table


_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    crc = 0
    for b in data:
        crc = ((crc << 8) ^ _TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Insert FD after every FF FF FD (occurrences counted in the unstuffed data)."""
    out = bytearray()
    for i, b in enumerate(body):
        out.append(b)
        if b == 0xFD and i >= 2 and body[i - 1] == 0xFF and body[i - 2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if body[i] == 0xFD and i >= 2 and body[i - 1] == 0xFF and body[i - 2] == 0xFF and i + 1 < len(body) and body[i + 1] == 0xFD:
            i += 1  # drop the stuffed FD
        i += 1
    return bytes(out)


def packet(dxl_id: int, inst: int, params: bytes = b"") -> bytes:
    body = stuff(bytes((inst,)) + bytes(params))
    head = HEADER + bytes((dxl_id,)) + struct.pack("<H", len(body) + 2) + body
    return head + struct.pack("<H", crc16(head))


def ping(dxl_id: int) -> bytes:
    return packet(dxl_id, PING)


def read(dxl_id: int, addr: int, size: int) -> bytes:
    return packet(dxl_id, READ, struct.pack("<HH", addr, size))


def write(dxl_id: int, addr: int, data: bytes) -> bytes:
    return packet(dxl_id, WRITE, struct.pack("<H", addr) + data)


def sync_write(addr: int, size: int, items) -> bytes:
    """items: (id, data bytes of `size`) pairs."""
    params = bytearray(struct.pack("<HH", addr, size))
    for dxl_id, data in items:
        if len(data) != size:
            raise ValueError("every Sync Write item must have the same size")
        params.append(dxl_id)
        params += data
    return packet(BROADCAST, SYNC_WRITE, bytes(params))


def i32(v: int) -> bytes:
    return struct.pack("<i", int(v))


def u32(v: int) -> bytes:
    return struct.pack("<I", int(v) & 0xFFFFFFFF)


@dataclass(frozen=True)
class Status:
    id: int
    error: int
    params: bytes


class StatusParser:
    """Streaming parser: feed bytes, get complete, CRC-checked, unstuffed status packets."""

    def __init__(self):
        self.buf = bytearray()
        self.crc_errors = 0

    def feed(self, data: bytes) -> list[Status]:
        self.buf += data
        out = []
        while True:
            i = self.buf.find(HEADER)
            if i < 0:
                del self.buf[: max(0, len(self.buf) - 3)]  # keep a possible partial header
                return out
            del self.buf[:i]
            if len(self.buf) < 7:
                return out
            length = self.buf[5] | self.buf[6] << 8
            total = 7 + length
            if length < 3 or length > 1024:
                del self.buf[:1]
                continue
            if len(self.buf) < total:
                return out
            pkt = bytes(self.buf[:total])
            if crc16(pkt[:-2]) != (pkt[-2] | pkt[-1] << 8):
                self.crc_errors += 1
                del self.buf[:1]
                continue
            del self.buf[:total]
            body = unstuff(pkt[7:-2])
            if body and body[0] == STATUS and len(body) >= 2:
                out.append(Status(pkt[4], body[1], body[2:]))


def parse_status(data: bytes) -> Status:
    got = StatusParser().feed(data)
    if not got:
        raise ValueError("no valid status packet")
    return got[0]


class DynamixelDriver(Driver):
    name = "dynamixel"

    def __init__(self, rig, rate, **kw):
        super().__init__(rig, rate, **kw)
        self.ids = [int(c) for c in self.channels]
        self.parser = StatusParser()
        self.replies = ReplyWait(rig.reply_timeout)
        self.models: dict[int, int] = {}
        self.present: dict[int, int] = {}
        self.silent_ids: set[int] = set()
        self._feedback_every = max(1, round(self.rate / 10))  # ~10 reads a second, round-robin
        self._frame = 0
        self._next = 0

    # ------------------------------------------------------------ start-up
    def _transact(self, dxl_id: int, pkt: bytes) -> Status | None:
        """Write an instruction and wait up to reply_timeout for its status (start-up only).
        A servo that was silent once is not waited for again."""
        if not self.write(pkt):
            return None
        if dxl_id in self.silent_ids:
            return None
        deadline = time.monotonic() + self.rig.reply_timeout
        while time.monotonic() < deadline:
            for st in self.parser.feed(self.port.read_available()):
                if st.id == dxl_id:
                    if st.error & 0x7F:
                        self.device_errors += 1
                        self.on_event(f"dynamixel: ID {dxl_id}: {ERRORS.get(st.error & 0x7F, hex(st.error))}")
                    return st
            time.sleep(0.0005)
        self.silent_ids.add(dxl_id)
        self.on_event(f"dynamixel: ID {dxl_id} did not answer within {self.rig.reply_timeout * 1e3:.0f} ms")
        return None

    def start_up(self) -> None:
        self.port.flush_input()
        self.parser = StatusParser()
        self.silent_ids.clear()
        self.replies.pending.clear()
        for d, dxl_id in enumerate(self.ids):
            st = self._transact(dxl_id, ping(dxl_id))
            if st is not None and len(st.params) >= 2:
                self.models[dxl_id] = st.params[0] | st.params[1] << 8
            self._check_mode(d, dxl_id)
            mode = MODE_VELOCITY if self.relative[d] else MODE_POSITION
            self._transact(dxl_id, write(dxl_id, ADDR_TORQUE_ENABLE, b"\x00"))
            self._transact(dxl_id, write(dxl_id, ADDR_OPERATING_MODE, bytes((mode,))))
            self._transact(dxl_id, write(dxl_id, ADDR_TORQUE_ENABLE, b"\x01"))
        self.silent = len(self.silent_ids) == len(self.ids) and bool(self.ids)

    def _check_mode(self, d: int, dxl_id: int) -> None:
        """The servo's own operating mode is the hardware's word on what it is."""
        st = self._transact(dxl_id, read(dxl_id, ADDR_OPERATING_MODE, 1))
        dof = self.rig.dofs[d]
        if st is not None and st.params[:1] == bytes((MODE_VELOCITY,)) and self.absolute[d] and not dof.kind_declared:
            raise DriverError(f"dynamixel: ID {dxl_id} ({dof.name}) is in velocity mode, a wheel, but the program says"
                              f" {dof.name} is absolute; refusing to drive it (a stale or edited plan?). If the servo"
                              f" really is a joint now, say kind = \"absolute\" in [dof.{dof.name}] of {self.rig.path}")

    # ------------------------------------------------------------ frames
    def encode_frame(self, dev: np.ndarray, rate: np.ndarray) -> bytes:
        out = b""
        ab, rel = np.flatnonzero(self.absolute), np.flatnonzero(self.relative)
        if len(ab):
            out += sync_write(ADDR_GOAL_POSITION, 4, [(self.ids[d], i32(dev[d])) for d in ab])
        if len(rel):
            out += sync_write(ADDR_GOAL_VELOCITY, 4, [(self.ids[d], i32(dev[d])) for d in rel])
        self._frame += 1
        if self.ids and self._frame % self._feedback_every == 0 and not self.replies.pending:
            dxl_id = self.ids[self._next % len(self.ids)]
            self._next += 1
            out += read(dxl_id, ADDR_PRESENT_POSITION, 4)
            self.replies.expect(dxl_id)
        return out

    def poll(self) -> None:
        if self.port is None:
            return
        for st in self.parser.feed(self.port.read_available()):
            if self.replies.pending and st.id == self.replies.pending[0][1]:
                self.replies.answered()
                if len(st.params) >= 4:
                    self.present[st.id] = struct.unpack("<i", st.params[:4])[0]
                if self.silent:
                    self.silent = False
                    self.on_event("dynamixel: servos answering again")
            if st.error & 0x7F:
                self.device_errors += 1
            if st.error & 0x80:
                self.on_event(f"dynamixel: ID {st.id} raises a hardware alert")
        if self.replies.overdue() and not self.silent:
            self.silent = True
            self.on_event(f"dynamixel: no status packet within {self.rig.reply_timeout * 1e3:.0f} ms; servos silent")

    def kill(self) -> None:
        super().kill()  # Goal Velocity 0 (neutral) to the wheels
        self.write(sync_write(ADDR_TORQUE_ENABLE, 1, [(i, b"\x00") for i in self.ids]))
