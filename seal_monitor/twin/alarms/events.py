"""Alarm events and records: what the alarm manager hands out (SealAlarm.msg, AlarmState.msg,
the service responses), and their JSON form (non-finite floats as None / "inf")."""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .setpoints import AlarmKind, AlarmLevel, EventType

__all__ = ["AlarmEvent", "AlarmRecord", "ManagementResult", "StandingAlarms", "to_sec_nanosec"]

_NAN = math.nan


def to_sec_nanosec(t_s: float) -> tuple[int, int]:
    """A time in seconds as (sec, nanosec) for ``builtin_interfaces/Time``; NaN -> (0, 0)."""
    t = float(t_s)
    if not math.isfinite(t):
        return 0, 0
    sec = math.floor(t)
    ns = int(round((t - sec) * 1e9))
    if ns >= 1_000_000_000:
        sec, ns = sec + 1, ns - 1_000_000_000
    return int(sec), ns


@dataclass(frozen=True)
class AlarmEvent:
    """One alarm event (SealAlarm.msg) or, from :meth:`AlarmManager.standing`, a record.

    Times are measurement times [s]; NaN means "none" (``to_sec_nanosec`` gives 0). ``value``
    is the monitored value at the alarm's last transition (1/0 for state alarms), ``setpoint``
    the one it was compared with, ``onset_s`` the time the condition first crossed in this
    episode, ``raised_s`` the time the episode was first annunciated, ``extreme_value`` the
    extreme of the monitored value over the episode so far. ``operator`` names who made a
    management change ("" for process events).
    """

    seal_id: str
    alarm_id: str
    kind: AlarmKind
    level: AlarmLevel
    channel: str
    event: EventType
    t_s: float
    active: bool
    value: float
    setpoint: float
    unit: str
    text: str
    acknowledged: bool
    latched: bool
    shelved: bool
    shelved_until_s: float
    onset_s: float
    raised_s: float
    extreme_value: float
    first_out: bool
    operator: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable (enums by name, non-finite floats as None / "inf")."""
        d: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, enum.Enum):
                v = v.name
            elif isinstance(v, float):
                v = _jf(v)
            d[f.name] = v
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> AlarmEvent:
        """Inverse of :meth:`to_dict`; ValueError if malformed."""
        if not isinstance(d, Mapping):
            raise ValueError("event must be a mapping")
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in d:
                if f.name == "operator":
                    kw[f.name] = ""
                    continue
                raise ValueError(f"event lacks {f.name!r}")
            v = d[f.name]
            if f.name == "kind":
                v = _enum_from(AlarmKind, v)
            elif f.name == "level":
                v = _enum_from(AlarmLevel, v)
            elif f.name == "event":
                if v not in EventType.__members__:
                    raise ValueError(f"unknown event type {v!r}")
                v = EventType[v]
            elif f.type in ("float", float):
                v = _pf(v, f.name)
            elif f.type in ("bool", bool):
                if not isinstance(v, bool):
                    raise ValueError(f"{f.name} must be a boolean")
            elif not isinstance(v, str):
                raise ValueError(f"{f.name} must be a string")
            kw[f.name] = v
        return cls(**kw)


AlarmRecord = AlarmEvent
"""A standing alarm: its last event, with ``first_out`` evaluated when the list was taken."""


@dataclass(frozen=True)
class StandingAlarms:
    """The standing alarms of one seal (AlarmState.msg).

    t_s: measurement time of the last change (header stamp); version: increases on every
    change, so a caller republishes the latched state only when it differs.
    """

    seal_id: str
    t_s: float
    alarms: tuple[AlarmRecord, ...]
    first_out_id: str
    version: int


@dataclass(frozen=True)
class ManagementResult:
    """Outcome of an operator request (the service response) and the events it produced."""

    success: bool
    message: str
    alarm_ids: tuple[str, ...] = ()
    events: tuple[AlarmEvent, ...] = ()


def _jf(x: float) -> float | str | None:
    x = float(x)
    if math.isfinite(x):
        return x
    if math.isnan(x):
        return None
    return "inf" if x > 0 else "-inf"


def _pf(x: Any, name: str) -> float:
    if x is None:
        return _NAN
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"{name} must be a number, got {x!r}")
    return float(x)


def _enum_from(enum_cls: type[enum.IntEnum], v: Any) -> Any:
    if isinstance(v, str) and v in enum_cls.__members__:
        return enum_cls[v]
    if isinstance(v, int) and not isinstance(v, bool):
        try:
            return enum_cls(v)
        except ValueError:
            pass
    raise ValueError(f"unknown {enum_cls.__name__} {v!r}")
