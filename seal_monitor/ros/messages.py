"""Plain values <-> ROS messages: the twin layer describes every output as a dict keyed by
the message's field names (:mod:`seal_monitor.twin.outputs`); these helpers fill messages
from them and read sample arrays out of ``Waveform`` without copies."""

from __future__ import annotations

import array
from typing import Any

import numpy as np

__all__ = ["fill", "samples", "stamp_s"]


def fill(msg: Any, values: dict[str, Any]) -> Any:
    """Set a ROS message's fields from a dict of plain values (nested dicts for messages)."""
    for k, v in values.items():
        if isinstance(v, dict):
            fill(getattr(msg, k), v)
        elif isinstance(v, np.ndarray):
            setattr(msg, k, array.array("d", np.ascontiguousarray(v, np.float64).tobytes()))
        else:
            setattr(msg, k, v)
    return msg


def samples(msg: Any) -> np.ndarray:
    """A ``Waveform``'s samples as a float64 array (a view when rclpy gave an array)."""
    s = msg.samples
    if isinstance(s, array.array) and s.typecode == "d":
        return np.frombuffer(s, dtype=np.float64)
    return np.asarray(s, dtype=np.float64)


def stamp_s(stamp: Any) -> float:
    """``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9
