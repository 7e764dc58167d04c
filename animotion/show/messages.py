"""The DDS types: the show's own, and the ROS 2 ones (exact ROS 2 DDS type names,
so `ros2 topic echo` decodes them; see docs/ros2.md)."""
# no `from __future__ import annotations`: cyclonedds resolves the field types at class creation

import struct
import threading
from dataclasses import dataclass, field
from typing import Callable, Sequence

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32, uint64

from .typedata import preset

PLAYING, ENDED = 0, 1


@dataclass
class ShowClock(IdlStruct, typename="animotion::msg::dds_::ShowClock_"):
    """Published 10 times a second: the conductor's clock and the show's state."""

    session: uint64  # random per conductor run: a restarted conductor is a new show
    epoch: float64  # conductor clock at show time 0
    now: float64  # conductor clock when this sample was sent
    state: uint8  # PLAYING or ENDED
    commands: uint64  # commands published so far (seq 0 .. commands-1): a joiner knows its log is whole


@dataclass
class ShowCommand(IdlStruct, typename="animotion::msg::dds_::ShowCommand_"):
    """One entry of the command log: a JSON command (the preview page's format) and its show time."""

    session: uint64
    seq: uint64
    time: float64  # show time at which it takes effect
    command: str


@dataclass
class ClockPing(IdlStruct, typename="animotion::msg::dds_::ClockPing_"):
    robot: str
    seq: uint32
    t1: float64  # robot clock at send


@dataclass
class ClockPong(IdlStruct, typename="animotion::msg::dds_::ClockPong_"):
    robot: str
    seq: uint32
    t1: float64  # echoed from the ping
    t2: float64  # conductor clock at receipt
    t3: float64  # conductor clock at reply

    @classmethod
    def deserialize(cls, data: bytes, has_header: bool = True, use_version_2: bool | None = None) -> "ClockPong":
        """cyclonedds' deserialize, by hand for the little-endian encodings it writes (~2 us, not
        ~13 us of its machinery): every robot receives every robot's pongs (one topic), 100 a
        second at 10 robots. Anything else goes to cyclonedds (tests/test_show_messages.py)."""
        align = _PONG_ALIGN.get(bytes(data[:4])) if has_header and use_version_2 is None else None
        if align is not None and len(data) >= 8:
            n = _U32.unpack_from(data, 4)[0]
            at = 8 + n  # the name's bytes and its NUL
            at += -(at - 4) % 4
            end = at + 4 + (-(at + 4 - 4) % align) + 24
            if 0 < n and end <= len(data) and data[7 + n] == 0:
                seq = _U32.unpack_from(data, at)[0]
                t1, t2, t3 = _3F64.unpack_from(data, end - 24)
                return cls(bytes(data[8:7 + n]).decode("utf-8"), seq, t1, t2, t3)
        return super().deserialize(data, has_header=has_header, use_version_2=use_version_2)


_U32, _3F64 = struct.Struct("<I"), struct.Struct("<3d")
_PONG_ALIGN = {b"\x00\x01\x00\x00": 8, b"\x00\x07\x00\x00": 4}  # encapsulation (XCDR1 / XCDR2, LE) -> doubles' alignment


# ---------------------------------------------------------------- ROS 2


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


TYPES = (ShowClock, ShowCommand, ClockPing, ClockPong, Time, Header, JointState, String)


def ros_time(seconds: float) -> Time:
    sec = int(seconds // 1)
    return Time(sec, min(999_999_999, int(round((seconds - sec) * 1e9))))


class Prepacked:
    """Samples of one type written often whose changing fields are all numbers (a robot's
    JointState: its stamp and positions; its clock pings): cyclonedds serializes the sample
    once per CDR version (~75 us of Python for a JointState, per write), and each write then
    only packs the numbers into a copy of those bytes. Exactly the bytes cyclonedds would have
    written (tests/test_show_messages.py). `build(*sentinels)` makes the sample; `formats` are
    the struct codes of its changing fields, in `build`'s argument order ("i", "I", "d", or
    "10d" for a sequence of 10 doubles, passed as one sequence)."""

    def __init__(self, build: Callable[..., object], formats: Sequence[str]):
        self._build = build
        self._structs = [struct.Struct("=" + f) for f in formats]
        self._args: tuple = ()
        self._lock = threading.Lock()  # the sample is shared: its values are the writing thread's until sent
        self._layouts: dict[object, tuple[bytes, list[int]] | None] = {}  # version -> (template, offsets)
        self.sample = build(*self._sentinels())  # the instance handed to DataWriter.write
        self.sample.serialize = self._serialize  # an instance attribute wins over the class's method

    def _sentinels(self) -> list:
        """A value no sample has, per field: found in the template, it tells where that field's bytes are."""
        out, n = [], 0
        for st in self._structs:
            count, code = len(st.unpack(bytes(st.size))), st.format[-1]
            vals = [0x5A17C0DE + (n := n + 1) if code in "iI" else (n := n + 1) * 1.0e-301 for _ in range(count)]
            out.append(vals[0] if st.format[1:] == code else vals)
        return out

    def _layout(self, version: object) -> tuple[bytes, list[int]] | None:
        template = type(self.sample).serialize(self.sample, use_version_2=version)
        offsets = []
        for st, value in zip(self._structs, self._sentinels()):
            packed = st.pack(*value) if isinstance(value, list) else st.pack(value)
            at = template.find(packed)
            if at < 0 or template.find(packed, at + 1) >= 0:
                return None  # not where (or not only where) it is expected: serialize as cyclonedds does
            offsets.append(at)
        return template, offsets

    def write(self, writer, *values) -> None:
        """One sample with these values for the changing fields (from any thread: one at a time)."""
        with self._lock:
            self._args = values
            writer.write(self.sample)

    def _serialize(self, buffer=None, endianness=None, use_version_2=None) -> bytes:
        if use_version_2 not in self._layouts:
            self._layouts[use_version_2] = self._layout(use_version_2)
        layout = self._layouts[use_version_2]
        if buffer is not None or endianness is not None or layout is None:
            return type(self.sample).serialize(self._build(*self._args), buffer, endianness, use_version_2)
        template, offsets = layout
        out = bytearray(template)
        for st, at, value in zip(self._structs, offsets, self._args):
            if isinstance(value, (int, float)):
                st.pack_into(out, at, value)
            else:
                st.pack_into(out, at, *value)
        return bytes(out)


preset(TYPES)  # their XTypes data from the table where it matches (typedata.py): not rebuilt at each start
