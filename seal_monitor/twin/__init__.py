"""The twin: the streaming seal twin, the monitor around it (inputs, alignment, faults,
alarms) and the outputs it produces, in measurement time. Layer: twin -> physics; nothing
here imports rclpy or the bag tools.

The public face is re-exported lazily (PEP 562): ``from seal_monitor.twin import
SealMonitor`` imports the monitor on first use, so importing a light module of the package
(``seal_monitor.twin.names``) does not load the twin and its engine.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "AlarmManager", "ChannelConfig", "MonitorConfig", "MonitorFeed", "MonitorOutput",
    "NullSink", "SealMonitor", "Sink", "StreamingTwin", "TickClock", "TwinError", "iso_utc",
    "load_spec", "setpoints_for",
]

_WHERE = {
    "AlarmManager": ".alarms",
    "ChannelConfig": ".config",
    "MonitorConfig": ".config",
    "MonitorFeed": ".feed",
    "MonitorOutput": ".results",
    "NullSink": ".feed",
    "Sink": ".feed",
    "TickClock": ".feed",
    "iso_utc": ".timefmt",
    "SealMonitor": ".monitor",
    "StreamingTwin": ".stream",
    "TwinError": ".errors",
    "load_spec": ".specs",
    "setpoints_for": ".specs",
}


def __getattr__(name: str) -> Any:
    """The public names of the package, imported from their modules on first use."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(where, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
