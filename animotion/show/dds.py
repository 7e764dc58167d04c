"""Topics, QoS and the participant: the one place that knows how a show sits on DDS.

QoS (docs/ros2.md lists them):
* the command log is RELIABLE, TRANSIENT_LOCAL with KEEP_ALL history (and the
  durability service's history KEEP_ALL: Cyclone keeps that many samples for
  late joiners), so a late or restarted robot reads the whole log;
* the show clock is RELIABLE, VOLATILE, KEEP_LAST 1 with LIVELINESS AUTOMATIC
  (lease `LEASE` s): a robot sees the conductor's writer go not-alive when the
  conductor dies, and also treats a clock sample older than `LEASE` as lost;
* ROS 2 topics use the ROS 2 defaults (reliable, volatile, keep last 10).
"""
from __future__ import annotations

import os
from typing import Callable

from cyclonedds.core import Listener
from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from animotion.diagnostics import AnimotionError
from animotion.show import check_name  # noqa: F401  (here too: robot.py and conductor.py use dds.check_name)

LEASE = 0.5  # seconds: conductor liveliness lease, and the longest a clock sample may be missing

LOG_QOS = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepAll,
    Policy.DurabilityService(0, Policy.History.KeepAll, -1, -1, -1),
)
CLOCK_QOS = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(1),
    Policy.Liveliness.Automatic(duration(seconds=LEASE)),
)
SYNC_QOS = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(16))
ROS_QOS = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile,
              Policy.History.KeepLast(10))


def show_topic(show: str, leaf: str) -> str:
    """`rt/animotion/<show>/<leaf>`: ROS 2 sees it as /animotion/<show>/<leaf>."""
    return f"rt/animotion/{show}/{leaf}"


def robot_topic(robot: str, leaf: str) -> str:
    """`rt/<robot>/<leaf>`: ROS 2 sees it as /<robot>/<leaf>."""
    return f"rt/{robot}/{leaf}"


def domain_id() -> int:
    """ROS 2's convention: $ROS_DOMAIN_ID, else 0."""
    raw = os.environ.get("ROS_DOMAIN_ID", "0")
    try:
        d = int(raw)
    except ValueError:
        raise AnimotionError(f"ROS_DOMAIN_ID must be an integer in 0..232, not {raw!r}") from None
    if not 0 <= d <= 232:
        raise AnimotionError(f"ROS_DOMAIN_ID must be in 0..232, not {d}")
    return d


class Bus:
    """One DDS participant and the readers and writers made on it."""

    def __init__(self, domain: int | None = None):
        self.participant = DomainParticipant(domain_id() if domain is None else domain)
        self._topics: dict[str, Topic] = {}
        self._listening: list[DataReader] = []  # readers whose listener calls into Python from a DDS thread

    def topic(self, name: str, kind: type) -> Topic:
        if name not in self._topics:
            self._topics[name] = Topic(self.participant, name, kind)
        return self._topics[name]

    def writer(self, name: str, kind: type, qos: Qos) -> DataWriter:
        return DataWriter(self.participant, self.topic(name, kind), qos=qos)

    def reader(self, name: str, kind: type, qos: Qos, on_data: Callable[[DataReader], None] | None = None,
               on_liveliness: Callable[[], None] | None = None) -> DataReader:
        """`on_data(reader)` runs on a DDS thread as samples arrive (for time stamps taken on arrival);
        `on_liveliness()` there when the liveliness of a writer it matches changes."""
        callbacks = {}
        if on_data is not None:
            def arrived(reader: DataReader | None) -> None:
                # Cyclone may call the listener before (or after) the Python reader exists,
                # handing None: those samples wait for the next call, or are gone with it
                if reader is not None:
                    on_data(reader)

            callbacks["on_data_available"] = arrived
        if on_liveliness is not None:
            callbacks["on_liveliness_changed"] = lambda reader, status: on_liveliness()
        listener = Listener(**callbacks) if callbacks else None
        reader = DataReader(self.participant, self.topic(name, kind), qos=qos, listener=listener)
        if listener is not None:
            self._listening.append(reader)
        return reader

    def close(self) -> None:
        """Stop the DDS threads calling into Python before the interpreter winds down: a
        listener that fires while its Python objects are being torn down crashes the
        process (seen as a SIGSEGV at Ctrl-C). Idempotent."""
        for reader in self._listening:
            try:
                reader.set_listener(None)
            except Exception:  # already gone with its participant: nothing calls back any more
                pass
        self._listening.clear()


def valid(samples: list) -> list:
    """Drop the invalid samples DDS hands a reader (a writer disposed or gone)."""
    return [s for s in samples if not isinstance(s, InvalidSample)]


def loopback_config(max_participants: int = 40) -> str:
    """A CYCLONEDDS_URI value that keeps DDS on this machine: the loopback
    interface, no multicast, unicast discovery of 127.0.0.1 (tests and benchmarks).
    Without multicast a participant that starts while another is starting may
    only be found at the next spontaneous announcement: every 1 s, not Cyclone's 30 s."""
    return (
        "<CycloneDDS><Domain id=\"any\"><General>"
        "<Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        f"<MaxAutoParticipantIndex>{max_participants}</MaxAutoParticipantIndex>"
        "<SPDPInterval>1s</SPDPInterval>"
        "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
        "</Domain></CycloneDDS>"
    )
