"""Offered QoS profiles as a bag records them, free of rosbags and rclpy types.

The text forms (metadata.yaml, an mcap channel's ``offered_qos_profiles``, the sqlite3 ``topics``
table) are parsed by rosbags' own :func:`rosbags.rosbag2.metadata.parse_qos`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.metadata import parse_qos

from .types import ALARM_STATE

__all__ = ["QosProfile", "connection_qos", "default_qos", "parse_recorded_qos"]


@dataclass(frozen=True)
class QosProfile:
    """An offered QoS profile as recorded in a bag.

    Policy values are lower-case names (``reliable``/``best_effort``, ``volatile``/
    ``transient_local``, ``keep_last``/``keep_all``, ``automatic``, ``system_default``,
    ``unknown``). Durations are in ns as recorded; 0 means the default, and rosbag2 records
    "infinite" as a huge value (e.g. 2147483647 s + 4294967295 ns).
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    @classmethod
    def from_rosbags(cls, qos: Qos) -> QosProfile:
        """From a ``rosbags.interfaces.Qos``."""

        def dur(t: QosTime) -> int:
            return int(t.sec) * 1_000_000_000 + int(t.nsec)

        return cls(
            history=qos.history.name.lower(),
            depth=int(qos.depth),
            reliability=qos.reliability.name.lower(),
            durability=qos.durability.name.lower(),
            deadline_ns=dur(qos.deadline),
            lifespan_ns=dur(qos.lifespan),
            liveliness=qos.liveliness.name.lower(),
            liveliness_lease_duration_ns=dur(qos.liveliness_lease_duration),
            avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
        )

    def to_rosbags(self) -> Qos:
        """As a ``rosbags.interfaces.Qos`` (for ``Writer.add_connection``)."""

        def dur(ns: int) -> QosTime:
            sec, nsec = divmod(int(ns), 1_000_000_000)
            return QosTime(sec, nsec)

        return Qos(
            QosHistory[self.history.upper()],
            int(self.depth),
            QosReliability[self.reliability.upper()],
            QosDurability[self.durability.upper()],
            dur(self.deadline_ns),
            dur(self.lifespan_ns),
            QosLiveliness[self.liveliness.upper()],
            dur(self.liveliness_lease_duration_ns),
            bool(self.avoid_ros_namespace_conventions),
        )


def parse_recorded_qos(recorded: Any) -> tuple[QosProfile, ...]:
    """The profiles of a recorded ``offered_qos_profiles`` (YAML text or a list of mappings);
    ``()`` when it cannot be parsed (QoS is informative: a bad entry never refuses a bag)."""
    try:
        return tuple(QosProfile.from_rosbags(q) for q in parse_qos(recorded))
    except Exception:  # any malformed entry: no profiles
        return ()


def connection_qos(connection: Any) -> list[QosProfile]:
    """The offered QoS profiles of a rosbags ``Connection`` (empty when none were recorded).

    rosbag2: its ``ext.offered_qos_profiles``; ROS 1: a latched connection gives one reliable
    transient-local profile.
    """
    ext = getattr(connection, "ext", None)
    profiles = getattr(ext, "offered_qos_profiles", None)
    if profiles is not None:
        return [QosProfile.from_rosbags(q) for q in profiles]
    latching = getattr(ext, "latching", None)
    if latching is not None:
        return [
            QosProfile(
                durability="transient_local" if latching else "volatile",
                depth=1 if latching else 10,
            )
        ]
    return []


def default_qos(msgtype: str, depth: int = 100) -> QosProfile:
    """The profile seal_monitor offers for ``msgtype``: reliable, volatile, keep-last ``depth``;
    ``AlarmState`` transient-local depth 1 (latched, as the node publishes it)."""
    if msgtype == ALARM_STATE:
        return QosProfile(depth=1, durability="transient_local")
    return QosProfile(depth=depth)
