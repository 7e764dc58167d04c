"""The DDS types: the show's own, and the ROS 2 ones (exact ROS 2 DDS type names,
so `ros2 topic echo` decodes them; see docs/ros2.md)."""
# no `from __future__ import annotations`: cyclonedds resolves the field types at class creation

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32, uint64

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


def ros_time(seconds: float) -> Time:
    sec = int(seconds // 1)
    return Time(sec, min(999_999_999, int(round((seconds - sec) * 1e9))))
