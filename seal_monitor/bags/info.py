"""What a reader reports: a bag's messages, topics and the bags themselves, as plain records.

:class:`BagMessage` (one decoded message), :class:`TopicInfo` (a topic of one or several bags),
:class:`BagInfo` (one bag as opened), :class:`BagDescription` (what
:meth:`~.read.BagSource.describe` found, ``format()`` prints it as ``ros2 bag info`` would).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

from .errors import LostData
from .qos import QosProfile, connection_qos
from .scenario import Scenario
from .types import WAVEFORM

__all__ = ["BagDescription", "BagInfo", "BagMessage", "TopicInfo", "read_recorded_qos"]


class BagMessage(NamedTuple):
    """One message from :meth:`BagSource.messages`.

    ``log_time_ns``: receive timestamp recorded in the bag. ``msg``: the decoded message
    (``None`` with ``decode=False``), a rosbags message object with attribute access; numeric
    arrays are numpy arrays (``Waveform.samples``: float64, read-only view). ``raw``: serialized
    bytes (CDR, or ROS 1 serialization when ``serialization == 'ros1'``). ``bag``: the bag path as
    given.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    msg: Any
    raw: Any
    bag: str
    serialization: str = "cdr"


@dataclass(frozen=True)
class TopicInfo:
    """A topic of one or several bags."""

    name: str
    msgtype: str
    count: int | None
    qos: tuple[QosProfile, ...] = ()
    serialization: str = "cdr"
    bags: tuple[str, ...] = ()
    has_definition: bool = False
    msgtypes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``describe --json``)."""
        return {
            "name": self.name,
            "type": self.msgtype,
            "count": self.count,
            "serialization": self.serialization,
            "definition_stored": self.has_definition,
            "qos": [vars(q) for q in self.qos],
            "bags": list(self.bags),
        }


@dataclass(frozen=True)
class BagInfo:
    """One bag as opened."""

    path: str
    format: str  # 'rosbag2', 'mcap file', 'sqlite3 file', 'ros1'
    storage: str  # 'mcap', 'sqlite3', 'ros1'
    files: tuple[str, ...]
    metadata_version: int | None
    compression: str
    ros_distro: str | None
    start_ns: int | None
    end_ns: int | None
    message_count: int | None
    custom_data: Mapping[str, str]
    readers: tuple[str, ...]
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON form (times in ns)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["files"] = list(self.files)
        out["readers"] = list(self.readers)
        out["notes"] = list(self.notes)
        out["custom_data"] = dict(self.custom_data)
        return out


@dataclass(frozen=True)
class BagDescription:
    """What :meth:`BagSource.describe` found: bags, topics, known problems."""

    bags: tuple[BagInfo, ...]
    topics: tuple[TopicInfo, ...]
    start_ns: int | None
    end_ns: int | None
    message_count: int | None
    lost: tuple[LostData, ...] = ()
    scenario: Scenario | None = None

    def waveform_topics(self) -> list[str]:
        """Names of the topics carrying ``seal_monitor_msgs/msg/Waveform``."""
        return [t.name for t in self.topics if WAVEFORM in (t.msgtypes or (t.msgtype,))]

    def to_dict(self) -> dict[str, Any]:
        """JSON form (times in ns)."""
        return {
            "bags": [b.to_dict() for b in self.bags],
            "topics": [t.to_dict() for t in self.topics],
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "message_count": self.message_count,
            "lost": [vars(x) | {"topics": list(x.topics)} for x in self.lost],
            "scenario": None if self.scenario is None else self.scenario.to_dict(),
            "waveform_topics": self.waveform_topics(),
        }

    def format(self) -> str:
        """Multi-line text for people (as ``ros2 bag info`` prints)."""
        lines = []
        for bag in self.bags:
            files = f"{len(bag.files)} file(s)" if len(bag.files) != 1 else bag.files[0]
            version = f", metadata v{bag.metadata_version}" if bag.metadata_version else ""
            comp = f", {bag.compression}" if bag.compression else ""
            lines.append(
                f"bag {bag.path}: {bag.format} ({bag.storage}{version}{comp}), {files}, "
                f"read with {'/'.join(sorted(set(bag.readers))) or '-'}"
            )
            lines.extend(f"  note: {n}" for n in bag.notes)
        if self.start_ns is not None and self.end_ns is not None:
            lines.append(
                f"duration: {(self.end_ns - self.start_ns) / 1e9:.3f} s, "
                f"from {self.start_ns / 1e9:.6f} (epoch s)"
            )
        lines.append(f"messages: {'?' if self.message_count is None else self.message_count}")
        lines.append("topics:")
        width = max((len(t.name) for t in self.topics), default=0)
        for t in self.topics:
            count = "?" if t.count is None else str(t.count)
            extra = (
                "" if t.has_definition or t.serialization != "cdr" else " (no stored definition)"
            )
            lines.append(f"  {t.name:<{width}}  {t.msgtype}  {count} msgs{extra}")
        if not self.topics:
            lines.append("  (none)")
        wave = self.waveform_topics()
        if wave:
            lines.append(f"Waveform topics (analysable): {', '.join(wave)}")
        else:
            lines.append(f"no {WAVEFORM} topics: nothing the seal twin can analyse")
        if self.scenario is not None:
            lines.append(f"scenario: {self.scenario.summary()}")
        for x in self.lost:
            lines.append(f"LOST: {x.describe(self.start_ns)}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()


def read_recorded_qos(connection: Any) -> list[QosProfile]:
    """The offered QoS profiles recorded for a topic (empty when the bag recorded none).

    ``connection`` is a :class:`TopicInfo` (from :class:`~.read.BagSource`), or a rosbags
    ``Connection`` (rosbag2: its ``ext.offered_qos_profiles``; ROS 1: a latched connection gives
    one reliable transient-local profile).
    """
    if isinstance(connection, TopicInfo):
        return list(connection.qos)
    return connection_qos(connection)
