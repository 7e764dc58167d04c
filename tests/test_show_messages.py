"""A robot's often-written samples (JointState, clock pings) are packed into bytes cyclonedds
serialized once (messages.Prepacked): the bytes must be exactly those cyclonedds writes itself."""
from dataclasses import dataclass

import numpy as np
import pytest

pytest.importorskip("cyclonedds")

from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import uint32  # noqa: E402

from animotion.show.messages import ClockPing, Header, JointState, Prepacked, Time, ros_time  # noqa: E402

NAMES = ["neck.pan", "neck.tilt", "left.wheel", "right.wheel", "ear"]


def joint_states() -> Prepacked:
    return Prepacked(lambda sec, ns, pos: JointState(Header(Time(sec, ns), "r1"), NAMES, list(pos), [], []),
                     ["i", "I", f"{len(NAMES)}d"])


@pytest.mark.parametrize("version", [None, False, True])  # the writer's default, XCDR1, XCDR2
def test_prepacked_joint_states_are_the_bytes_cyclonedds_writes(version):
    packed, rng = joint_states(), np.random.default_rng(7)
    for _ in range(200):
        stamp = ros_time(float(rng.uniform(0, 2e9)))
        pos = rng.uniform(-1, 1, len(NAMES)).tolist()
        pos[int(rng.integers(len(NAMES)))] = float(rng.choice([0.0, -0.0, 1.0, 1e-300, np.nan]))
        packed._args = (stamp.sec, stamp.nanosec, pos)
        ref = JointState(Header(Time(stamp.sec, stamp.nanosec), "r1"), NAMES, pos, [], []).serialize(use_version_2=version)
        assert packed.sample.serialize(use_version_2=version) == ref


def test_prepacked_pings_are_the_bytes_cyclonedds_writes():
    packed = Prepacked(lambda seq, t1: ClockPing("robot_7", seq, t1), ["I", "d"])
    for seq, t1 in [(0, 0.0), (1, 12345.678901), (2**32 - 1, -1e9), (77, 4.9e-324)]:
        packed._args = (seq, t1)
        assert packed.sample.serialize() == ClockPing("robot_7", seq, t1).serialize()


class Recorder:
    """A DataWriter's write as far as a sample is concerned: it serializes it."""

    def __init__(self):
        self.written: list[bytes] = []

    def write(self, sample) -> None:
        self.written.append(sample.serialize())


def test_a_field_that_is_not_where_expected_falls_back_to_cyclonedds():
    # the two changing fields hold the same sentinel-shaped bytes twice: no unique place, so every
    # sample is serialized whole, as cyclonedds would
    packed = Prepacked(lambda a, b: ClockPing("r", a, float(a)), ["I", "I"])
    out = Recorder()
    packed.write(out, 5, 5)
    assert out.written == [ClockPing("r", 5, 5.0).serialize()]
    assert packed._layouts[None] is None


def test_the_type_data_table_is_what_cyclonedds_computes():
    # the XTypes bytes kept for the show's types (typedata.py) are handed to cyclonedds in place of its
    # own computation: they must be exactly that, for the cyclonedds installed and the types as defined
    # (a type changed, or cyclonedds upgraded: `python -m animotion.show.typedata` writes the table again)
    from animotion.show import messages, typedata
    from animotion.show.typedata_table import CYCLONEDDS, TYPES

    assert typedata.cyclonedds_version() == CYCLONEDDS, "cyclonedds changed: regenerate the table"
    for kind in messages.TYPES:
        shape, info, mapping = TYPES[kind.__idl_typename__]
        assert shape == typedata.shape(kind), f"{kind.__name__} changed: regenerate the table"
        assert (bytes.fromhex(info), bytes.fromhex(mapping)) == typedata.compute(kind)
        assert kind.__idl__._xt_bytedata == (bytes.fromhex(info), bytes.fromhex(mapping))  # in use


@dataclass
class Other(IdlStruct, typename="animotion::test::Other_"):
    n: uint32


def test_a_type_not_in_the_table_is_left_to_cyclonedds():
    from animotion.show import typedata

    assert typedata.preset([Other]) == 0 and Other.__idl__._xt_data[0] is None
    Other.__idl__.fill_type_data()  # cyclonedds' own way
    assert Other.__idl__._xt_bytedata == typedata.compute(Other)


def test_the_deferred_type_objects_are_cyclonedds_own_when_asked_for():
    from animotion.show import messages, typedata

    info = messages.JointState.__idl__.get_type_info()  # a stand-in until something reads it
    assert info.complete.typeid_with_size.type_id is not None
    assert messages.JointState.__idl__._xt_data[0].serialize(use_version_2=True)[4:] == typedata.compute(messages.JointState)[0]


@pytest.mark.parametrize("version", [None, False, True])
def test_pongs_read_by_hand_are_what_cyclonedds_reads(version):
    # every robot reads every robot's pongs: ClockPong.deserialize by hand for the encodings cyclonedds
    # writes, its own machinery for anything else
    from cyclonedds.idl import IdlStruct

    from animotion.show.messages import ClockPong

    rng = np.random.default_rng(4)
    for name in ["r1", "r", "abc", "abcd", "robot_12", "é", "日本語のロボット", "x" * 37]:
        for _ in range(30):
            pong = ClockPong(name, int(rng.integers(0, 2**32)), *rng.normal(0, 1e4, 3).tolist())
            data = pong.serialize(use_version_2=version)
            assert ClockPong.deserialize(data) == IdlStruct.deserialize.__func__(ClockPong, data) == pong
            assert ClockPong.deserialize(data[4:], has_header=False, use_version_2=version is True) == pong


def test_conductor_pongs_prepacked_from_two_threads_carry_their_own_values():
    import threading

    from animotion.show.messages import ClockPong

    packed = Prepacked(lambda seq, t1, t2, t3: ClockPong("r1", seq, t1, t2, t3), ["I", "d", "d", "d"])
    out = Recorder()

    def answer(base: int) -> None:
        for i in range(2000):
            packed.write(out, base + i, float(base + i), 1.0, 2.0)

    threads = [threading.Thread(target=answer, args=(b,)) for b in (0, 100000)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    got = [ClockPong.deserialize(b) for b in out.written]
    assert len(got) == 4000 and all(p.t1 == float(p.seq) for p in got)


def test_the_conductors_liveliness_is_asked_when_it_changed_or_every_recheck():
    from types import SimpleNamespace

    from animotion.show.robot import LIVELINESS_RECHECK, ShowRobot

    asked = []
    alive = [1]

    def status():
        asked.append(1)
        return SimpleNamespace(alive_count=alive[0])

    robot = ShowRobot.__new__(ShowRobot)  # only the liveliness part: no DDS
    robot.clock_r = SimpleNamespace(get_liveliness_changed_status=status)
    robot._liveliness_changed, robot._liveliness_at, robot._alive_writers = True, float("-inf"), 0
    assert robot.writers_alive(10.0) == 1 and len(asked) == 1
    assert robot.writers_alive(10.0 + LIVELINESS_RECHECK / 2) == 1 and len(asked) == 1  # unchanged: not asked
    alive[0] = 0
    robot._liveliness()  # the listener, on a DDS thread: the conductor's writer went
    assert robot.writers_alive(10.0 + LIVELINESS_RECHECK / 2) == 0 and len(asked) == 2
    alive[0] = 1  # and back, unseen by the listener: asked again within LIVELINESS_RECHECK
    assert robot.writers_alive(10.0 + LIVELINESS_RECHECK * 1.6) == 1 and len(asked) == 3
