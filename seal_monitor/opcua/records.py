"""Plain records handed from the ROS side to the OPC UA server (no rclpy, no asyncua).

The ROS bridge turns each message into one of these in the executor's thread and hands it to
the asyncio loop (``loop.call_soon_threadsafe``); the server applies it there. Times are
seconds since the epoch (the node's measurement time or clock), lengths metres.
"""

from __future__ import annotations

import concurrent.futures
import math
from dataclasses import dataclass, field
from typing import Protocol

__all__ = ["AlarmRecord", "GapUpdate", "StateUpdate", "DiagUpdate", "AlarmEventNote",
           "ServiceAnswer", "AlarmBackend"]

@dataclass(frozen=True)
class AlarmRecord:
    """One standing alarm as the node's seal/alarm_state lists it (its last SealAlarm)."""

    alarm_id: str
    kind: str
    level: str
    active: bool
    acknowledged: bool
    latched: bool
    shelved: bool
    shelved_until_s: float
    text: str
    value: float
    setpoint: float
    unit: str
    stamp_s: float
    onset_s: float
    extreme_value: float
    first_out: bool


@dataclass(frozen=True)
class GapUpdate:
    """The gap over one update period of seal ``ns`` (from seal/gap): the smallest minimum
    gap [m] and largest lift-off [m] of its blocks; ``t_s`` the newest block's stamp [s]."""

    ns: str
    t_s: float
    gap_min_m: float
    liftoff_max_m: float
    gap_equilibrium_m: float
    contact_gap_m: float
    seal_id: str
    model: str
    blocks: int
    samples_rejected: int

    @property
    def margin_m(self) -> float:
        """Minimum gap minus the contact line [m] (NaN when either is unknown)."""
        if not (math.isfinite(self.gap_min_m) and math.isfinite(self.contact_gap_m)):
            return math.nan
        return self.gap_min_m - self.contact_gap_m


@dataclass(frozen=True)
class StateUpdate:
    """The standing alarms of seal ``ns`` (seal/alarm_state), in order of annunciation."""

    ns: str
    t_s: float
    seal_id: str
    alarms: tuple[AlarmRecord, ...]
    first_out_alarm_id: str


@dataclass(frozen=True)
class DiagUpdate:
    """The twin's /diagnostics status of seal ``ns``: level 0 OK, 1 WARN, 2 ERROR, 3 STALE."""

    ns: str
    t_s: float
    level: int
    message: str


@dataclass(frozen=True)
class AlarmEventNote:
    """One event on seal/alarms (counted; its text is the seal's LastAlarmText)."""

    ns: str
    t_s: float
    alarm_id: str
    text: str


@dataclass
class ServiceAnswer:
    """What the node answered to an alarm service call (``error``: no answer at all)."""

    success: bool
    message: str
    alarm_ids: list[str] = field(default_factory=list)
    error: str = ""


class AlarmBackend(Protocol):
    """The ROS side as the OPC UA methods see it: thread-safe calls that return at once."""

    def acknowledge(self, ns: str, alarm_id: str, operator: str
                    ) -> concurrent.futures.Future[ServiceAnswer]:
        """Call seal/alarm/acknowledge of seal ``ns``."""
        ...

    def shelve(self, ns: str, alarm_id: str, duration_s: float, operator: str
               ) -> concurrent.futures.Future[ServiceAnswer]:
        """Call seal/alarm/shelve of seal ``ns`` (``duration_s`` [s]; 0 unshelves)."""
        ...
