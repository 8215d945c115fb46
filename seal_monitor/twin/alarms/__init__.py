"""Alarm management for the seal twin (ISA-18.2 alarm management, API 670 practice).

Pure Python + numpy (no rclpy): the live ROS node and the offline bag analyser drive the very
same :class:`AlarmManager`, so identical input gives identical alarms. The plant-engineer view
(what each alarm means, default setpoints and why) is in ``docs/alarms.md``.

Contract
--------
* **Time** is measurement time [s] (float64), the stamps of the samples, never wall-clock time of
  processing. Every event is stamped with the measurement time of its transition.
* **Analog alarms** (FACE_CONTACT, LOW_GAP, ROTOR_RING_SEPARATION, STATOR_RING_SEPARATION,
  GAP_OPENING) are fed per-sample values with :meth:`AlarmManager.update`. Each alarm is one
  (kind, level) with an :class:`AlarmSetpoint`:

  - the *condition* is a Schmitt trigger: it sets when the value reaches the setpoint
    (``>=`` for "high", ``<=`` for "low") and resets only when the value is back past the
    setpoint by the deadband (``< setpoint - deadband`` / ``> setpoint + deadband``);
  - the alarm is *raised* at the first sample where the condition has stood for
    ``on_delay_s`` (0: the crossing sample itself); ``onset_s`` is the crossing time;
  - the alarm *returns* at the first sample where the condition has been normal for
    ``off_delay_s``. A return that does not last that long never happens: a chattering
    condition stays one standing alarm;
  - NaN samples carry no information: they neither set nor reset the condition, and no
    transition is ever stamped on a NaN sample (a delay that expires inside a NaN stretch
    completes on the next valid sample, if the condition still holds). A value stream that
    stops or turns to NaN is the SENSOR_FAULT alarm's business, not a silent all-clear.
  - the result does not depend on how the samples are split into blocks.
* **State alarms** (SENSOR_FAULT, MODEL_FAULT, optionally per channel) are set and cleared by the
  caller with :meth:`AlarmManager.set_state`; the same delays apply, in continuous time (a raise
  after an on-delay is stamped exactly ``onset + on_delay_s``, whichever call notices it).
* **Management** (ISA-18.2): acknowledge, reset (latched alarms whose condition has returned),
  shelve for a duration (it returns by itself: expiry is processed at the exact expiry time by
  :meth:`~AlarmManager.update`, :meth:`~AlarmManager.tick` or :meth:`~AlarmManager.set_state`),
  unshelve. These take operator input and never raise for it: they return a
  :class:`ManagementResult` (success, message, affected ids, events).
* **Standing alarms**: active, or returned but unacknowledged, or latched, or shelved.
  :meth:`AlarmManager.standing` lists them in the order they were annunciated, with the ISA
  first-out (the first one annunciated among those standing and not shelved; ties on one sample
  are broken by the earlier condition onset, then ALERT before DANGER, then kind number, then
  channel). Each entry is the alarm's last event, with ``first_out`` evaluated now.
* **Persistence**: :meth:`AlarmManager.to_dict` / :meth:`AlarmManager.from_dict`, and
  :meth:`AlarmManager.save_state` (atomic: temp file, fsync, ``os.replace``) /
  :meth:`AlarmManager.load_state` (refuses a corrupt file with :class:`StateFileError`).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import itertools
import json
import math
import os
import re
import tempfile
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "ANALOG_KINDS",
    "MAX_DELAY_S",
    "MAX_SHELVE_S",
    "STATE_FORMAT",
    "STATE_KINDS",
    "AlarmEvent",
    "AlarmKind",
    "AlarmLevel",
    "AlarmManager",
    "AlarmRecord",
    "AlarmSetpoint",
    "EventType",
    "ManagementResult",
    "StandingAlarms",
    "StateFileError",
    "default_setpoints",
    "make_alarm_id",
    "monitored_values",
    "parse_alarm_id",
    "to_sec_nanosec",
]


class AlarmKind(enum.IntEnum):
    """Alarm kinds; the values are the ``SealAlarm.msg`` constants."""

    FACE_CONTACT = 1
    LOW_GAP = 2
    ROTOR_RING_SEPARATION = 3
    STATOR_RING_SEPARATION = 4
    GAP_OPENING = 5
    SENSOR_FAULT = 6
    MODEL_FAULT = 7


class AlarmLevel(enum.IntEnum):
    """Alarm levels (API 670: ALERT is the first setpoint, DANGER the second)."""

    ALERT = 1
    DANGER = 2


class EventType(enum.StrEnum):
    """What an :class:`AlarmEvent` reports."""

    RAISED = "RAISED"
    CLEARED = "CLEARED"
    ACKNOWLEDGED = "ACKNOWLEDGED"
    RESET = "RESET"
    SHELVED = "SHELVED"
    UNSHELVED = "UNSHELVED"


HIGH = "high"
LOW = "low"
STATE = "state"

STATE_KINDS = frozenset({AlarmKind.SENSOR_FAULT, AlarmKind.MODEL_FAULT})
ANALOG_KINDS = frozenset(k for k in AlarmKind if k not in STATE_KINDS)

MAX_SHELVE_S = 86400.0  # ShelveAlarm.srv: 0 < duration <= one day
MAX_DELAY_S = 3600.0  # a delay longer than an hour is a blind alarm, not a delay
STATE_FORMAT = "seal_monitor.alarm_state"
STATE_FORMAT_VERSION = 1
_MAX_STATE_BYTES = 16 * 1024 * 1024
_CHANNEL_RE = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")
_NAN = math.nan


@dataclass(frozen=True)
class _KindSpec:
    direction: str
    unit: str
    quantity: str  # what the monitored value is, for event texts


_KIND_SPECS: dict[AlarmKind, _KindSpec] = {
    AlarmKind.FACE_CONTACT: _KindSpec(HIGH, "ratio", "contact force / closing force"),
    AlarmKind.LOW_GAP: _KindSpec(LOW, "ratio", "min gap / equilibrium gap"),
    AlarmKind.ROTOR_RING_SEPARATION: _KindSpec(HIGH, "m", "rotor ring lift-off"),
    AlarmKind.STATOR_RING_SEPARATION: _KindSpec(HIGH, "m", "stator ring separation"),
    AlarmKind.GAP_OPENING: _KindSpec(HIGH, "ratio", "max gap / equilibrium gap"),
    AlarmKind.SENSOR_FAULT: _KindSpec(STATE, "", "sensor fault"),
    AlarmKind.MODEL_FAULT: _KindSpec(STATE, "", "model fault"),
}


def _range_problem(kind: AlarmKind, sp: float, db: float) -> str | None:
    """Physical-range check of a setpoint and its deadband (catches unit slips: um for m)."""
    if kind in (AlarmKind.ROTOR_RING_SEPARATION, AlarmKind.STATOR_RING_SEPARATION):
        if not 0.0 < sp <= 1e-3:
            return f"setpoint must be in (0, 1e-3] m (SI metres; 10 um is 1e-05), got {sp!r}"
        if db >= sp:
            return f"deadband {db!r} m must be < setpoint {sp!r} m or the alarm never returns"
    elif kind == AlarmKind.FACE_CONTACT:
        if not 0.0 < sp <= 1.0:
            return f"setpoint must be a fraction of the closing force in (0, 1], got {sp!r}"
        if db >= sp:
            return f"deadband {db!r} must be < setpoint {sp!r} or the alarm never returns"
    elif kind == AlarmKind.LOW_GAP:
        if not 0.0 < sp < 1.0:
            return f"setpoint must be a fraction of the equilibrium gap in (0, 1), got {sp!r}"
        if sp + db >= 1.0:
            return f"setpoint + deadband ({sp!r} + {db!r}) must be < 1 (the equilibrium gap)"
    elif kind == AlarmKind.GAP_OPENING:
        if not 1.0 < sp <= 100.0:
            return f"setpoint must be a multiple of the equilibrium gap in (1, 100], got {sp!r}"
        if sp - db <= 1.0:
            return f"setpoint - deadband ({sp!r} - {db!r}) must be > 1 (the equilibrium gap)"
    elif db != 0.0:
        return "state alarms have no deadband (use 0)"
    return None


def _as_float(name: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {type(x).__name__} {x!r}")
    f = float(x)
    if not math.isfinite(f):
        raise ValueError(f"{name} must be finite, got {f!r}")
    return f


def _as_bool(name: str, x: Any) -> bool:
    # strict: the string "false" from a parameter file must not read as True
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be a boolean, got {type(x).__name__} {x!r}")
    return bool(x)


_ID_CACHE: dict[tuple[int, int, str], str] = {}
_ID_KEY_TYPES = frozenset({int, AlarmKind, AlarmLevel})


def make_alarm_id(kind: int, level: int, channel: str = "") -> str:
    """``"<KIND>.<LEVEL>"`` or ``"<KIND>.<LEVEL>.<channel>"``, e.g. ``"LOW_GAP.DANGER"``."""
    key = (kind, level, channel)
    try:
        return _ID_CACHE[key]
    except (KeyError, TypeError):
        pass
    base = f"{AlarmKind(kind).name}.{AlarmLevel(level).name}"
    out = f"{base}.{channel}" if channel else base
    # memoised for the plain argument types only (equal keys of other types, e.g. a channel
    # 1 and True, would format differently); the id of a kind and level is a pure function
    if (type(kind) in _ID_KEY_TYPES and type(level) in _ID_KEY_TYPES
            and type(channel) is str and len(_ID_CACHE) < 4096):
        _ID_CACHE[key] = out
    return out


def parse_alarm_id(alarm_id: str) -> tuple[AlarmKind, AlarmLevel, str]:
    """Inverse of :func:`make_alarm_id`; ValueError for a malformed id."""
    parts = alarm_id.split(".") if isinstance(alarm_id, str) else []
    if len(parts) not in (2, 3):
        raise ValueError(f"malformed alarm id {alarm_id!r}: expected KIND.LEVEL[.channel]")
    try:
        kind, level = AlarmKind[parts[0]], AlarmLevel[parts[1]]
    except KeyError:
        raise ValueError(f"malformed alarm id {alarm_id!r}: unknown kind or level") from None
    channel = parts[2] if len(parts) == 3 else ""
    if len(parts) == 3 and not _CHANNEL_RE.match(channel):
        raise ValueError(f"malformed alarm id {alarm_id!r}: bad channel name")
    return kind, level, channel


@dataclass(frozen=True)
class AlarmSetpoint:
    """Configuration of one alarm (one kind at one level); validated on construction.

    direction: "high" (value >= setpoint raises), "low" (value <= setpoint raises) or "state"
        (boolean condition set by the caller); fixed by the kind, "" takes the kind's.
    setpoint: in ``unit`` (SI: m, or "ratio"); unused for state alarms.
    deadband: the value must return past ``setpoint -/+ deadband`` to count as normal (>= 0).
    on_delay_s: the condition must stand this long (measurement time) before the alarm is
        raised; 0 = on the crossing sample.
    off_delay_s: the condition must stay normal this long before the alarm returns.
    latching: the alarm stays standing after its return until reset by an operator.
    enabled: False takes the alarm out of service (not evaluated).
    shelvable: False refuses operator shelving (ISA-18.2 "highly managed" alarms).
    unit: fixed by the kind ("m", "ratio", ""); "" takes the kind's.
    """

    kind: AlarmKind
    level: AlarmLevel
    setpoint: float = 1.0
    direction: str = ""
    deadband: float = 0.0
    on_delay_s: float = 0.0
    off_delay_s: float = 0.0
    latching: bool = False
    enabled: bool = True
    shelvable: bool = True
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        try:
            kind = AlarmKind(self.kind)
            level = AlarmLevel(self.level)
        except (ValueError, TypeError):
            raise ValueError(f"unknown alarm kind/level {self.kind!r}/{self.level!r}") from None
        name = f"{kind.name}.{level.name}"
        spec = _KIND_SPECS[kind]
        s = object.__setattr__
        s(self, "kind", kind)
        s(self, "level", level)
        direction = self.direction or spec.direction
        if direction != spec.direction:
            raise ValueError(f"{name}: direction must be {spec.direction!r}, got {direction!r}")
        s(self, "direction", direction)
        unit = self.unit or spec.unit
        if unit != spec.unit:
            raise ValueError(f"{name}: unit must be {spec.unit!r} (SI inside), got {unit!r}")
        s(self, "unit", unit)
        sp = _as_float(f"{name}.setpoint", self.setpoint)
        db = _as_float(f"{name}.deadband", self.deadband)
        if db < 0.0:
            raise ValueError(f"{name}.deadband must be >= 0, got {db!r}")
        for fname in ("on_delay_s", "off_delay_s"):
            d = _as_float(f"{name}.{fname}", getattr(self, fname))
            if not 0.0 <= d <= MAX_DELAY_S:
                raise ValueError(f"{name}.{fname} must be in [0, {MAX_DELAY_S:g}] s, got {d!r}")
            s(self, fname, d)
        problem = _range_problem(kind, sp, db)
        if problem:
            raise ValueError(f"{name}: {problem}")
        s(self, "setpoint", sp)
        s(self, "deadband", db)
        for fname in ("latching", "enabled", "shelvable"):
            s(self, fname, _as_bool(f"{name}.{fname}", getattr(self, fname)))
        if not isinstance(self.description, str):
            raise ValueError(f"{name}.description must be a string")

    @property
    def alarm_id(self) -> str:
        """The setpoint's id ``"<KIND>.<LEVEL>"`` (channels of state alarms share it)."""
        return make_alarm_id(self.kind, self.level)

    @property
    def return_threshold(self) -> float:
        """The value the monitored quantity must pass to count as normal again."""
        if self.direction == HIGH:
            return self.setpoint - self.deadband
        if self.direction == LOW:
            return self.setpoint + self.deadband
        return self.setpoint

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["kind"] = self.kind.name
        d["level"] = self.level.name
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> AlarmSetpoint:
        """Inverse of :meth:`to_dict` (kind/level by name or number); ValueError if invalid."""
        if not isinstance(d, Mapping):
            raise ValueError("setpoint must be a mapping")
        names = {f.name for f in dataclasses.fields(cls)}
        extra = set(d) - names
        if extra:
            raise ValueError(f"unknown setpoint fields {sorted(extra)}")
        kw = dict(d)
        for key, enum_cls in (("kind", AlarmKind), ("level", AlarmLevel)):
            v = kw.get(key)
            if isinstance(v, str):
                try:
                    kw[key] = enum_cls[v]
                except KeyError:
                    raise ValueError(f"unknown {key} {v!r}") from None
        try:
            return cls(**kw)
        except TypeError as exc:
            raise ValueError(str(exc)) from None


def default_setpoints(
    *,
    contact_seal: bool = False,
    rotor_ring: bool = True,
    rotor_ring_separation_m: tuple[float, float] = (1e-6, 10e-6),
    stator_ring_separation_m: tuple[float, float] = (0.5e-6, 2e-6),
) -> dict[str, AlarmSetpoint]:
    """Default setpoints for one seal, keyed by setpoint id (see docs/alarms.md for why).

    contact_seal: the faces run in contact (no gas film): FACE_CONTACT, LOW_GAP and GAP_OPENING
        are out of service and STATOR_RING_SEPARATION is in; for a gas-film seal the reverse.
    rotor_ring: the seal has a rotor ring on a seat (three-mass seals): ROTOR_RING_SEPARATION.
    rotor_ring_separation_m, stator_ring_separation_m: (ALERT, DANGER) setpoints [m].
    """
    film = not contact_seal
    K, L = AlarmKind, AlarmLevel
    ra, rd = rotor_ring_separation_m
    sa, sd = stator_ring_separation_m
    sps = [
        AlarmSetpoint(K.FACE_CONTACT, L.ALERT, 1e-6, deadband=0.0, off_delay_s=1.0,
                      enabled=film,
                      description="Asperity contact of the seal faces predicted (any contact)"),
        AlarmSetpoint(K.FACE_CONTACT, L.DANGER, 0.01, deadband=0.005, off_delay_s=2.0,
                      latching=True, enabled=film,
                      description="Face contact carrying over 1 % of the closing force"),
        AlarmSetpoint(K.LOW_GAP, L.ALERT, 0.5, deadband=0.05, off_delay_s=1.0, enabled=film,
                      description="Predicted minimum gap below half the equilibrium gap"),
        AlarmSetpoint(K.LOW_GAP, L.DANGER, 0.25, deadband=0.05, off_delay_s=2.0,
                      latching=True, enabled=film,
                      description="Predicted minimum gap below a quarter of the equilibrium "
                                  "gap: the faces are close to contact"),
        AlarmSetpoint(K.ROTOR_RING_SEPARATION, L.ALERT, ra, deadband=0.5 * ra,
                      off_delay_s=1.0, enabled=rotor_ring,
                      description="Rotor ring lifts off its seat on the rotor"),
        AlarmSetpoint(K.ROTOR_RING_SEPARATION, L.DANGER, rd, deadband=0.2 * rd,
                      off_delay_s=2.0, latching=True, enabled=rotor_ring,
                      description="Rotor ring separates from its seat: the secondary seal "
                                  "is no longer tight"),
        AlarmSetpoint(K.STATOR_RING_SEPARATION, L.ALERT, sa, deadband=0.5 * sa,
                      off_delay_s=1.0, enabled=contact_seal,
                      description="Stator ring separates from the rotor face"),
        AlarmSetpoint(K.STATOR_RING_SEPARATION, L.DANGER, sd, deadband=0.25 * sd,
                      off_delay_s=2.0, latching=True, enabled=contact_seal,
                      description="Stator ring separated from the rotor face: the contact "
                                  "seal is open and leaking"),
        AlarmSetpoint(K.GAP_OPENING, L.ALERT, 2.0, deadband=0.2, off_delay_s=1.0,
                      enabled=film,
                      description="Predicted maximum gap above twice the equilibrium gap"),
        AlarmSetpoint(K.GAP_OPENING, L.DANGER, 4.0, deadband=0.4, off_delay_s=2.0,
                      latching=True, enabled=film,
                      description="Predicted maximum gap above four times the equilibrium "
                                  "gap: leakage"),
        AlarmSetpoint(K.SENSOR_FAULT, L.ALERT, off_delay_s=1.0,
                      description="Input degraded (some samples rejected)"),
        AlarmSetpoint(K.SENSOR_FAULT, L.DANGER, off_delay_s=1.0,
                      description="Input not OK (stale, NaN, flat-lined or out of range): "
                                  "the seal is not watched on this channel"),
        AlarmSetpoint(K.MODEL_FAULT, L.ALERT, off_delay_s=1.0,
                      description="Twin re-initialised"),
        AlarmSetpoint(K.MODEL_FAULT, L.DANGER, off_delay_s=1.0,
                      description="Twin could not advance: the seal is not watched"),
    ]
    return {sp.alarm_id: sp for sp in sps}


def monitored_values(
    *,
    gap_min_m: np.ndarray,
    gap_equilibrium_m: float,
    gap_max_m: np.ndarray | None = None,
    gap_axial_m: np.ndarray | None = None,
    contact_force_n: np.ndarray | None = None,
    closing_force_n: float | None = None,
    rotor_ring_liftoff_m: np.ndarray | None = None,
    stator_separation_m: np.ndarray | None = None,
) -> dict[AlarmKind, np.ndarray]:
    """The monitored values :meth:`AlarmManager.update` takes, from the twin's outputs.

    One definition for node and analyser. LOW_GAP = gap_min / gap_equilibrium; GAP_OPENING =
    gap_max / gap_equilibrium, with gap_max = 2 gap_axial - gap_min (flat tilted face) when
    only the axial gap is given; FACE_CONTACT = contact force / closing force. The gap ratios
    are left out when the equilibrium gap is not > 0 (contact seals have no film gap).
    """
    out: dict[AlarmKind, np.ndarray] = {}
    gmin = np.asarray(gap_min_m, dtype=np.float64)
    heq = float(gap_equilibrium_m)
    if math.isfinite(heq) and heq > 0.0:
        out[AlarmKind.LOW_GAP] = gmin / heq
        if gap_max_m is not None:
            out[AlarmKind.GAP_OPENING] = np.asarray(gap_max_m, dtype=np.float64) / heq
        elif gap_axial_m is not None:
            gax = np.asarray(gap_axial_m, dtype=np.float64)
            w = 2.0 * gax  # (2 gax - gmin) / heq, in place: the same values
            if w.shape == gmin.shape:
                np.subtract(w, gmin, out=w)
                np.divide(w, heq, out=w)
            else:  # broadcasting: let numpy size it
                w = (w - gmin) / heq
            out[AlarmKind.GAP_OPENING] = w
    if contact_force_n is not None and closing_force_n is not None:
        fc = float(closing_force_n)
        if math.isfinite(fc) and fc > 0.0:
            out[AlarmKind.FACE_CONTACT] = np.asarray(contact_force_n, dtype=np.float64) / fc
    if rotor_ring_liftoff_m is not None:
        out[AlarmKind.ROTOR_RING_SEPARATION] = np.asarray(rotor_ring_liftoff_m, np.float64)
    if stator_separation_m is not None:
        out[AlarmKind.STATOR_RING_SEPARATION] = np.asarray(stator_separation_m, np.float64)
    return out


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


class StateFileError(ValueError):
    """A state file or state dict that cannot be trusted (corrupt, foreign, wrong format)."""


# --------------------------------------------------------------------------------------------
# helpers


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


def _due_tol(thr: float) -> float:
    # a delay "expires" on a sample within float rounding of the nominal time (ns stamps)
    return 1e-9 + abs(thr) * 1e-15


def _first_valid(v: np.ndarray, k: int, hi: int) -> int:
    """First index >= k and < hi whose value is not NaN, or -1."""
    if k >= hi:
        return -1
    if not math.isnan(v[k]):
        return k
    nz = np.flatnonzero(~np.isnan(v[k:hi]))
    return k + int(nz[0]) if nz.size else -1


def _reduce(ufunc: np.ufunc, v: np.ndarray, lo: int, hi: int) -> float:
    if hi <= lo:
        return _NAN
    return float(ufunc.reduce(v[lo:hi]))


def _comb(a: float, b: float, high: bool) -> float:
    if math.isnan(a):
        return b
    if math.isnan(b):
        return a
    return max(a, b) if high else min(a, b)


def _edges(v: np.ndarray, sp: float, db: float, high: bool, init: bool) -> np.ndarray:
    """Indices where the Schmitt-trigger condition toggles, given its state before v[0].

    A sample is decisive when it is beyond the setpoint ("set") or past the deadband on the
    normal side ("normal"); NaN and deadband samples hold the state. The condition toggles at
    each decisive sample whose kind differs from the decisive sample before it.
    """
    if high:
        c = v >= sp
        nrm = v < sp - db
    else:
        c = v <= sp
        nrm = v > sp + db
    d = np.flatnonzero(c | nrm)
    if d.size == 0:
        return d
    sd = c[d]
    change = np.empty(d.size, dtype=bool)
    change[0] = sd[0] != init
    np.not_equal(sd[1:], sd[:-1], out=change[1:])
    return d[change]


def _fmt(x: float, unit: str) -> str:
    if not math.isfinite(x):
        return str(x)
    if unit == "m":
        return f"{x * 1e6:.4g} um"
    return f"{x:.4g}"


_FMAX = np.fmax.reduce
_FMIN = np.fmin.reduce


class _Stats:
    """Block extremes of one monitored value, computed once per kind and only if needed."""

    __slots__ = ("_v", "_max", "_min")

    def __init__(self, v: np.ndarray) -> None:
        self._v = v
        self._max: float | None = None
        self._min: float | None = None

    @property
    def vmax(self) -> float:
        m = self._max
        if m is None:
            m = self._max = float(_FMAX(self._v))
        return m

    @property
    def vmin(self) -> float:
        m = self._min
        if m is None:
            m = self._min = float(_FMIN(self._v))
        return m


class _Alarm:
    """Live state of one alarm instance (internal)."""

    __slots__ = (
        "id", "kind", "level", "channel", "cfg", "rank", "analog",
        "cond", "since", "pend_ext", "active", "last_t", "cond_text",
        "acknowledged", "latched", "onset_s", "raised_s", "extreme", "value", "text",
        "shelved", "shelved_until", "operator", "record",
    )

    def __init__(self, cfg: AlarmSetpoint, channel: str = "") -> None:
        self.id = make_alarm_id(cfg.kind, cfg.level, channel)
        self.kind = cfg.kind
        self.level = cfg.level
        self.channel = channel
        self.cfg = cfg
        self.rank = (int(cfg.level), int(cfg.kind), channel)
        self.analog = cfg.kind in ANALOG_KINDS
        # evaluation: Schmitt condition, time it last changed (None: restart the timer on the
        # next sample), extreme of the pending (not yet raised) condition
        self.cond = False
        self.since: float | None = None
        self.pend_ext = _NAN
        self.active = False
        self.last_t: float | None = None  # state alarms: latest time seen
        self.cond_text = ""
        # episode (ISA-18.2 alarm state)
        self.acknowledged = True
        self.latched = False
        self.onset_s = _NAN
        self.raised_s = _NAN
        self.extreme = _NAN
        self.value = _NAN
        self.text = ""
        # shelving
        self.shelved = False
        self.shelved_until = _NAN
        self.operator = ""
        self.record: AlarmEvent | None = None

    @property
    def standing(self) -> bool:
        """Standing for process reasons: active, latched, or returned unacknowledged."""
        return self.active or self.latched or not self.acknowledged

    @property
    def listed(self) -> bool:
        return self.standing or self.shelved

    @property
    def eligible(self) -> bool:
        """Counts for first-out: standing, annunciated, not shelved."""
        return self.standing and not self.shelved and not math.isnan(self.raised_s)

    def order_key(self) -> tuple:
        return (self.raised_s, self.onset_s) + self.rank

    def end_episode_if_normal(self) -> None:
        if not self.standing:
            self.onset_s = _NAN
            self.raised_s = _NAN
            self.extreme = _NAN

    def restart_timers(self) -> None:
        self.since = None
        self.pend_ext = _NAN
        self.last_t = None


@dataclass
class _Proto:
    t: float
    rank: tuple
    seq: int
    alarm: _Alarm
    event: AlarmEvent
    eligible: bool
    key: tuple


_MGMT_FIELDS = frozenset(
    {"setpoint", "deadband", "on_delay_s", "off_delay_s", "latching", "enabled", "shelvable",
     "description"}
)


class AlarmManager:
    """Alarm evaluation and management for one seal. See the module docstring.

    seal_id: carried in every event.
    setpoints: AlarmSetpoint per setpoint id (a mapping keyed by ``alarm_id`` or an iterable);
        None takes :func:`default_setpoints`.
    channels: per state kind, the channel names declared up front (so an operator can shelve
        ``SENSOR_FAULT.DANGER.axial`` before it ever faulted); without, the state alarm has
        the channel "". ``set_state`` with a new channel creates it (a fault is never lost).

    Thread-safe (one lock); events come out in time order.
    """

    def __init__(
        self,
        seal_id: str,
        setpoints: Mapping[str, AlarmSetpoint] | Iterable[AlarmSetpoint] | None = None,
        *,
        channels: Mapping[int, Iterable[str]] | None = None,
    ) -> None:
        if not isinstance(seal_id, str) or not seal_id:
            raise ValueError("seal_id must be a non-empty string")
        self._seal_id = seal_id
        if setpoints is None:
            setpoints = default_setpoints()
        self._setpoints = self._check_setpoints(setpoints)
        self._lock = threading.RLock()
        self._alarms: dict[str, _Alarm] = {}
        self._by_kind: dict[AlarmKind, list[_Alarm]] = {}
        self._seq = itertools.count()
        self._last_sample_t: float | None = None
        self._now = _NAN
        self._version = 0
        self._changed_t = _NAN
        self._fo_lazy = False  # see _lazy_begin
        self._fo_init: dict[str, tuple] | None = None
        # evaluation plan of update() (see _make_plan), valid while _gen is unchanged: every
        # change of an alarm's configuration, condition, activity or shelving bumps _gen
        self._gen = 0
        self._plan: list[tuple] = []
        self._plan_gen = -1
        declared: dict[AlarmKind, list[str]] = {}
        for k, names in (channels or {}).items():
            kind = AlarmKind(k)
            if kind not in STATE_KINDS:
                raise ValueError(f"channels are for state alarms only, not {kind.name}")
            names = list(names)
            for c in names:
                if not isinstance(c, str) or not _CHANNEL_RE.match(c):
                    raise ValueError(f"bad channel name {c!r} (letters, digits, _ and -)")
            declared[kind] = names
        for sp in sorted(self._setpoints.values(), key=lambda s: (s.kind, s.level)):
            if sp.kind in STATE_KINDS:
                for c in declared.get(sp.kind) or [""]:
                    self._add(_Alarm(sp, c))
            else:
                self._add(_Alarm(sp))

    # ---------------------------------------------------------------- configuration

    @staticmethod
    def _check_setpoints(
        setpoints: Mapping[str, AlarmSetpoint] | Iterable[AlarmSetpoint],
    ) -> dict[str, AlarmSetpoint]:
        out: dict[str, AlarmSetpoint] = {}
        if isinstance(setpoints, Mapping):
            items = list(setpoints.items())
        else:
            items = [(None, sp) for sp in setpoints]
        for key, sp in items:
            if not isinstance(sp, AlarmSetpoint):
                raise ValueError(f"setpoint {key!r} is not an AlarmSetpoint")
            if key is not None and key != sp.alarm_id:
                raise ValueError(f"setpoint keyed {key!r} is for {sp.alarm_id!r}")
            if sp.alarm_id in out:
                raise ValueError(f"duplicate setpoint {sp.alarm_id!r}")
            out[sp.alarm_id] = sp
        for sp in out.values():
            problem = AlarmManager._pair_problem(out, sp)
            if problem:
                raise ValueError(problem)
        return out

    @staticmethod
    def _pair_problem(sps: Mapping[str, AlarmSetpoint], sp: AlarmSetpoint) -> str | None:
        """DANGER must not be less severe than ALERT of the same kind."""
        if sp.kind in STATE_KINDS:
            return None
        alert = sps.get(make_alarm_id(sp.kind, AlarmLevel.ALERT))
        danger = sps.get(make_alarm_id(sp.kind, AlarmLevel.DANGER))
        if alert is None or danger is None:
            return None
        if sp.direction == HIGH and danger.setpoint < alert.setpoint:
            return (f"{danger.alarm_id} setpoint {danger.setpoint!r} is below "
                    f"{alert.alarm_id} setpoint {alert.setpoint!r}")
        if sp.direction == LOW and danger.setpoint > alert.setpoint:
            return (f"{danger.alarm_id} setpoint {danger.setpoint!r} is above "
                    f"{alert.alarm_id} setpoint {alert.setpoint!r}")
        return None

    def _add(self, a: _Alarm) -> None:
        self._gen += 1
        self._alarms[a.id] = a
        self._by_kind.setdefault(a.kind, []).append(a)

    @property
    def seal_id(self) -> str:
        return self._seal_id

    @property
    def setpoints(self) -> dict[str, AlarmSetpoint]:
        """A copy of the setpoints in force, keyed by setpoint id."""
        with self._lock:
            return dict(self._setpoints)

    @property
    def now_s(self) -> float:
        """Latest time seen (samples, state changes, ticks, operator requests); NaN if none."""
        return self._now

    @property
    def version(self) -> int:
        """Increases on every change of the standing alarms."""
        return self._version

    @property
    def generation(self) -> int:
        """Increases whenever an alarm's configuration, condition, activity or shelving may
        have changed (so what :meth:`condition` answers stays valid while it does not)."""
        return self._gen

    def changed_since(self, version: int) -> bool:
        """True when the standing alarms changed after the snapshot with this ``version``
        (``StandingAlarms.version``): republish the latched state message only then."""
        return self._version != version

    def is_active(self, alarm_id: str) -> bool:
        """Live: the alarm is raised now (also while shelved); False for an unknown id.
        Cheaper than :meth:`standing`, whose records of shelved alarms are not live."""
        a = self._alarms.get(alarm_id)
        return a is not None and a.active

    def condition(self, alarm_id: str) -> bool:
        """Live: the alarm's condition stands now, raised or still in its on-delay (for a
        state alarm: what the caller last set); False for an unknown id."""
        a = self._alarms.get(alarm_id)
        return a is not None and a.cond

    def alarm_ids(self) -> list[str]:
        """All alarm ids known (configured, enabled or not)."""
        with self._lock:
            return list(self._alarms)

    def configure(self, alarm_id: str, t_s: float | None = None, **changes: Any
                  ) -> ManagementResult:
        """Change setpoint fields at run time (``setpoint``, ``deadband``, ``on_delay_s``,
        ``off_delay_s``, ``latching``, ``enabled``, ``shelvable``, ``description``).

        Validated as a whole (finite, physical ranges, delays in [0, MAX_DELAY_S], DANGER not
        less severe than ALERT); refused with a reason, never raises. Standing state is kept:
        running timers continue with the new delays; turning latching off does not release a
        latch already set (reset it); disabling an active alarm returns it (CLEARED, stamped
        t_s or :attr:`now_s`), and it stays standing until acknowledged / reset.
        """
        with self._lock:
            self._gen += 1
            if not isinstance(alarm_id, str) or alarm_id not in self._setpoints:
                hint = ""
                if isinstance(alarm_id, str) and alarm_id.count(".") == 2:
                    hint = " (configure the setpoint id KIND.LEVEL: it applies to all channels)"
                return ManagementResult(False, f"unknown setpoint {alarm_id!r}{hint}")
            bad = set(changes) - _MGMT_FIELDS
            if bad:
                return ManagementResult(
                    False, f"{alarm_id}: cannot change {sorted(bad)} at run time "
                           f"(allowed: {sorted(_MGMT_FIELDS)})")
            if not changes:
                return ManagementResult(True, f"{alarm_id}: nothing to change", (alarm_id,))
            if t_s is None:
                t = self._now if math.isfinite(self._now) else 0.0
            else:
                err = self._time_problem(t_s)
                if err:
                    return ManagementResult(False, err)
                t = float(t_s)
            old = self._setpoints[alarm_id]
            try:
                new = dataclasses.replace(old, **changes)
            except (ValueError, TypeError) as exc:
                return ManagementResult(False, f"{alarm_id}: refused: {exc}")
            trial = dict(self._setpoints)
            trial[alarm_id] = new
            problem = self._pair_problem(trial, new)
            if problem:
                return ManagementResult(False, f"{alarm_id}: refused: {problem}")
            self._setpoints[alarm_id] = new
            init = self._fo_set()
            protos: list[_Proto] = []
            ids = []
            for a in self._by_kind.get(new.kind, []):
                if a.level != new.level:
                    continue
                a.cfg = new
                ids.append(a.id)
                if old.enabled and not new.enabled:
                    if a.active:
                        a.active = False
                        a.text = f"{a.id} taken out of service (disabled)"
                        self._emit(a, EventType.CLEARED, t, protos)
                        a.end_episode_if_normal()
                    a.cond = False
                    a.restart_timers()
                elif new.enabled and not old.enabled:
                    a.cond = False
                    a.restart_timers()
            diffs = ", ".join(f"{k} {getattr(old, k)!r} -> {getattr(new, k)!r}"
                              for k in changes if getattr(old, k) != getattr(new, k))
            events = self._finish(protos, init)
            return ManagementResult(True, f"{alarm_id}: {diffs or 'unchanged'}", tuple(ids),
                                    tuple(events))

    # ---------------------------------------------------------------- evaluation

    def update(self, t_s: np.ndarray, values: Mapping[int, np.ndarray]) -> list[AlarmEvent]:
        """Evaluate the analog alarms on a block of samples; returns the events in time order.

        t_s: measurement times [s], finite and strictly increasing, within the block and after
        the previous block (ValueError otherwise, with nothing changed; after a backward jump
        call :meth:`reset_time`). values: per analog kind, one value per sample (NaN = no
        information; a kind left out is no information for its alarms). Shelving that
        expires within the block is processed at its exact expiry time, and the timers of the
        state alarms advance to the last sample time.
        """
        t = np.asarray(t_s, dtype=np.float64)
        if t.ndim != 1:
            raise ValueError(f"t_s must be one-dimensional, got shape {t.shape}")
        n = t.shape[0]
        vals = self._values(t, values)
        if n == 0:
            return []
        if not (math.isfinite(t[0]) and math.isfinite(t[-1])):
            raise ValueError("t_s must be finite")
        if n > 1 and not (t[1:] > t[:-1]).all():
            i = int(np.flatnonzero(~(t[1:] > t[:-1]))[0])
            raise ValueError(f"t_s must be finite and strictly increasing: t[{i}]={t[i]!r}, "
                             f"t[{i + 1}]={t[i + 1]!r}")
        return self._evaluate(t, vals)

    def update_increasing(self, t: np.ndarray, values: Mapping[int, np.ndarray]
                          ) -> list[AlarmEvent]:
        """:meth:`update` for a caller that guarantees its times: t a non-empty
        one-dimensional float64 array, finite and strictly increasing (the values are
        checked as there)."""
        return self._evaluate(t, self._values(t, values))

    @staticmethod
    def _values(t: np.ndarray, values: Mapping[int, np.ndarray]
                ) -> dict[AlarmKind, np.ndarray]:
        shape = t.shape
        vals: dict[AlarmKind, np.ndarray] = {}
        for k, arr in values.items():
            if type(k) is AlarmKind:
                kind = k
            else:
                try:
                    kind = AlarmKind(int(k))
                except (ValueError, TypeError):
                    raise ValueError(f"unknown alarm kind {k!r}") from None
            if kind in STATE_KINDS:
                raise ValueError(f"{kind.name} is a state alarm: use set_state()")
            v = np.asarray(arr, dtype=np.float64)
            if v.shape != shape:
                raise ValueError(f"{kind.name}: {v.shape} values for {t.shape} times")
            vals[kind] = v
        return vals

    def _evaluate(self, t: np.ndarray, vals: dict[AlarmKind, np.ndarray]) -> list[AlarmEvent]:
        """The evaluation of :meth:`update` on checked input."""
        with self._lock:
            last = self._last_sample_t
            if last is not None and not t[0] > last:
                raise ValueError(f"time went backwards or repeated: block starts at {t[0]!r} s, "
                                 f"previous sample {last!r} s (call reset_time() on a jump)")
            protos: list[_Proto] = []
            t_end = float(t[-1])
            self._fo_lazy = True  # see _lazy_begin
            self._fo_init = None
            try:
                plan = self._plan if self._plan_gen == self._gen else self._make_plan()
                for kind, state, alarms, thr, high in plan:
                    if state:
                        for a in alarms:
                            if a.cond == a.active and not a.shelved:
                                # nothing can be due (as _advance_state finds): the time only
                                lt = a.last_t
                                if lt is None or t_end > lt:
                                    a.last_t = t_end
                            else:
                                self._advance_state(a, t_end, protos)
                        continue
                    v = vals.get(kind)
                    stats = None
                    if thr is not None and v is not None:
                        # every alarm of the kind in service and quiet: none can change
                        # unless the block's extreme reaches the nearest setpoint
                        stats = _Stats(v)
                        if high:
                            m = stats._max = float(_FMAX(v))  # as stats.vmax
                            if not m >= thr:
                                continue
                        else:
                            m = stats._min = float(_FMIN(v))
                            if not m <= thr:
                                continue
                    elif v is None and thr is not None:
                        continue  # none shelved: nothing expires
                    for a in alarms:
                        cfg = a.cfg
                        if v is None or not cfg.enabled:
                            if a.shelved and a.shelved_until <= t_end:
                                self._unshelve(a, a.shelved_until, "", True, protos)
                            continue
                        if a.shelved and a.shelved_until <= t_end:
                            k = int(np.searchsorted(t, a.shelved_until, side="left"))
                            self._eval(a, t[:k], v[:k], None, protos)
                            self._unshelve(a, a.shelved_until, "", True, protos)
                            self._eval(a, t[k:], v[k:], None, protos)
                            continue
                        if stats is None:
                            stats = _Stats(v)
                        if not (a.cond or a.active):
                            # _eval's first test, here: healthy, nothing can happen
                            if cfg.direction == HIGH:
                                if not stats.vmax >= cfg.setpoint:
                                    continue
                            elif not stats.vmin <= cfg.setpoint:
                                continue
                        self._eval(a, t, v, stats, protos)
                self._last_sample_t = t_end
                if math.isnan(self._now) or t_end > self._now:  # _advance_now
                    self._now = t_end
            finally:
                init = self._lazy_end()
            return self._finish(protos, init)

    def _make_plan(self) -> list[tuple]:
        """Per alarm kind (in evaluation order): (kind, state kind?, its alarms, nearest
        setpoint, high?). The nearest setpoint (the lowest of "high" alarms, the highest of
        "low" ones) is given when every alarm of the analog kind is in service, in no
        condition, not active and not shelved, else None."""
        plan = []
        for kind, alarms in self._by_kind.items():
            if kind in STATE_KINDS:
                plan.append((kind, True, alarms, None, False))
                continue
            thr = None
            high = bool(alarms) and alarms[0].cfg.direction == HIGH
            if alarms and all(a.cfg.enabled and not (a.cond or a.active or a.shelved)
                              and (a.cfg.direction == HIGH) == high for a in alarms):
                sps = [a.cfg.setpoint for a in alarms]
                thr = min(sps) if high else max(sps)
            plan.append((kind, False, alarms, thr, high))
        self._plan = plan
        self._plan_gen = self._gen
        return plan

    def _eval(self, a: _Alarm, t: np.ndarray, v: np.ndarray, stats: _Stats | None,
              protos: list[_Proto]) -> None:
        """Evaluate one analog alarm over a block (vectorised; Python work per event only).

        The Schmitt condition splits the block into runs of constant condition. A run's timer
        starts at its first sample (run 0 continues the timer carried from the last block), so
        the sample where each run's on- or off-delay would expire is found for all runs at
        once; walking the alarm state through the runs then costs one step per event.
        """
        n = t.shape[0]
        if n == 0:
            return
        cond0 = a.cond
        try:
            self._eval_block(a, t, v, stats, protos)
        finally:
            if a.cond != cond0:
                self._gen += 1

    def _eval_block(self, a: _Alarm, t: np.ndarray, v: np.ndarray, stats: _Stats | None,
                    protos: list[_Proto]) -> None:
        n = t.shape[0]
        cfg = a.cfg
        high = cfg.direction == HIGH
        sp, db = cfg.setpoint, cfg.deadband
        if stats is None:
            stats = _Stats(v)
        if a.cond:
            may = stats.vmin < sp - db if high else stats.vmax > sp + db
        else:
            may = stats.vmax >= sp if high else stats.vmin <= sp
        if not may:
            if not (a.cond or a.active):
                return  # healthy (or returned): nothing can happen in this block
            if a.cond and a.active:  # steadily in alarm: only the extreme moves
                if not math.isnan(a.extreme):
                    a.extreme = _comb(a.extreme, stats.vmax if high else stats.vmin, high)
                return
            edges = np.zeros(0, dtype=np.intp)
        else:
            edges = _edges(v, sp, db, high, a.cond)
        nr = edges.size + 1
        lo = np.empty(nr, dtype=np.intp)
        hi = np.empty(nr, dtype=np.intp)
        lo[0] = 0
        lo[1:] = edges
        hi[:-1] = edges
        hi[-1] = n
        if a.since is None:  # timer restarts on the first valid sample (after reset_time)
            k0 = _first_valid(v, 0, int(hi[0]))
            if k0 >= 0:
                a.since = float(t[k0])
        starts = np.empty(nr)
        starts[0] = a.since if a.since is not None else 0.0
        starts[1:] = t[edges]
        # run j has the condition c0 for even j, not c0 for odd j
        c0 = a.cond
        cond_runs = np.zeros(nr, dtype=bool)
        cond_runs[0::2] = c0
        cond_runs[1::2] = not c0
        thr = starts + np.where(cond_runs, cfg.on_delay_s, cfg.off_delay_s)
        target = thr - (1e-9 + np.abs(thr) * 1e-15)  # as _due_tol: within rounding
        if a.since is None:
            target[0] = math.inf  # run 0 is all NaN: no timer runs
        ks = np.searchsorted(t, target, side="left")
        np.maximum(ks, lo, out=ks)
        fires = ks < hi
        if fires.any():
            idx = np.flatnonzero(fires)
            bad = np.isnan(v[ks[idx]])
            for j in idx[bad].tolist():  # expiry on a NaN sample: the next valid one counts
                k = _first_valid(v, int(ks[j]), int(hi[j]))
                if k < 0:
                    fires[j] = False
                else:
                    ks[j] = k
        fire_on = np.flatnonzero(fires & cond_runs)
        fire_off = np.flatnonzero(fires & ~cond_runs)
        red = np.fmax if high else np.fmin
        pos = 0  # samples before pos are accounted for in the extremes
        jmin = 0
        while True:
            arr = fire_off if a.active else fire_on
            i = int(np.searchsorted(arr, jmin))
            if i >= arr.size:
                break
            j = int(arr[i])
            k = int(ks[j])
            if a.standing and not math.isnan(a.extreme):
                # samples that beat the extreme are beyond the setpoint, so the whole span
                # can be reduced: normal samples never change it
                a.extreme = _comb(a.extreme, _reduce(red, v, pos, k + 1), high)
            a.since = float(starts[j])
            if cond_runs[j]:
                seg = _reduce(red, v, int(lo[j]), k + 1)
                a.pend_ext = _comb(a.pend_ext, seg, high) if j == 0 else seg
                a.cond = True
                self._raise(a, float(t[k]), float(v[k]), protos)
            else:
                a.cond = False
                self._clear(a, float(t[k]), float(v[k]), protos)
            pos = k + 1
            jmin = j + 1
        if pos < n and a.standing and not math.isnan(a.extreme):
            a.extreme = _comb(a.extreme, _reduce(red, v, pos, n), high)
        last = nr - 1
        a.cond = bool(cond_runs[last])
        if last > 0:
            a.since = float(starts[last])
        if a.cond and not a.active:
            if last == 0:
                a.pend_ext = _comb(a.pend_ext, _reduce(red, v, 0, n), high)
            else:
                a.pend_ext = _reduce(red, v, int(lo[last]), n)
        else:
            a.pend_ext = _NAN

    def _raise(self, a: _Alarm, t: float, value: float, protos: list[_Proto]) -> None:
        self._gen += 1
        if self._fo_lazy:
            self._lazy_snapshot()
        if not a.standing:
            a.onset_s = a.since if a.since is not None else t
            a.extreme = a.pend_ext
            a.raised_s = _NAN
        else:
            a.extreme = _comb(a.extreme, a.pend_ext, a.cfg.direction != LOW)
        a.pend_ext = _NAN
        a.active = True
        a.acknowledged = False
        if a.cfg.latching:
            a.latched = True
        a.value = value
        a.text = self._transition_text(a, True, value)
        if not a.shelved:
            if math.isnan(a.raised_s):
                a.raised_s = t
            self._emit(a, EventType.RAISED, t, protos)

    def _clear(self, a: _Alarm, t: float, value: float, protos: list[_Proto]) -> None:
        self._gen += 1
        if self._fo_lazy:
            self._lazy_snapshot()
        a.active = False
        a.value = value
        a.text = self._transition_text(a, False, value)
        if not a.shelved:
            self._emit(a, EventType.CLEARED, t, protos)
        a.end_episode_if_normal()

    def _transition_text(self, a: _Alarm, raised: bool, value: float) -> str:
        cfg = a.cfg
        name = f"{a.kind.name} {a.level.name}"
        if not a.analog:
            label = f"{name} ({a.channel})" if a.channel else name
            if a.cond_text:
                return f"{label}: {a.cond_text}"
            return f"{label}: {'raised' if raised else 'returned to normal'}"
        q = _KIND_SPECS[a.kind].quantity
        if raised:
            op = ">=" if cfg.direction == HIGH else "<="
            return (f"{name}: {q} {_fmt(value, cfg.unit)} {op} setpoint "
                    f"{_fmt(cfg.setpoint, cfg.unit)} (condition since {a.since:.6f} s)")
        op = "<" if cfg.direction == HIGH else ">"
        return (f"{name} returned: {q} {_fmt(value, cfg.unit)} {op} "
                f"{_fmt(cfg.return_threshold, cfg.unit)} for {cfg.off_delay_s:g} s")

    def set_state(self, kind: int, level: int, active: bool, t_s: float, text: str = "",
                  channel: str = "") -> list[AlarmEvent]:
        """Set or clear the condition of a state alarm (SENSOR_FAULT, MODEL_FAULT) at t_s.

        The alarm's delays and latching apply; ``text`` (the reason) goes into the events.
        A t_s earlier than the last time this alarm saw is taken as that time (the fault is
        not lost over a clock mismatch). ValueError for a kind that is not a state alarm, a
        level without a setpoint, a bad channel name or a non-finite time. A disabled alarm
        ignores the call.
        """
        k = AlarmKind(kind)
        lv = AlarmLevel(level)
        if k not in STATE_KINDS:
            raise ValueError(f"{k.name} is an analog alarm: feed it through update()")
        if not isinstance(channel, str) or (channel and not _CHANNEL_RE.match(channel)):
            raise ValueError(f"bad channel name {channel!r} (letters, digits, _ and -)")
        if not isinstance(text, str):
            raise ValueError("text must be a string")
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        with self._lock:
            self._gen += 1
            sp = self._setpoints.get(make_alarm_id(k, lv))
            if sp is None:
                raise ValueError(f"no setpoint configured for {make_alarm_id(k, lv)}")
            aid = make_alarm_id(k, lv, channel)
            a = self._alarms.get(aid)
            if a is None:
                a = _Alarm(sp, channel)
                self._add(a)
            if not a.cfg.enabled:
                return []
            init = self._fo_set()
            protos: list[_Proto] = []
            if a.last_t is not None:
                t = max(t, a.last_t)
            self._advance_state(a, t, protos)
            new = bool(active)
            if new != a.cond or a.since is None:
                if new != a.cond:
                    a.pend_ext = _NAN
                a.cond = new
                a.since = t
            a.cond_text = text
            self._advance_state(a, t, protos)
            self._advance_now(t)
            return self._finish(protos, init)

    def _advance_state(self, a: _Alarm, t: float, protos: list[_Proto]) -> None:
        """Process everything due for a state alarm up to time t (timers, shelve expiry)."""
        while True:
            due = None
            if a.cfg.enabled and a.since is not None:
                if a.cond and not a.active:
                    due = a.since + a.cfg.on_delay_s
                elif not a.cond and a.active:
                    due = a.since + a.cfg.off_delay_s
            if due is not None and not due <= t + _due_tol(due):
                due = None
            shelf = a.shelved_until if a.shelved and a.shelved_until <= t else None
            if shelf is not None and (due is None or shelf <= due):
                self._unshelve(a, shelf, "", True, protos)
            elif due is not None:
                if a.cond:
                    a.pend_ext = 1.0
                    self._raise(a, due, 1.0, protos)
                else:
                    self._clear(a, due, 0.0, protos)
            else:
                break
        if a.last_t is None or t > a.last_t:
            a.last_t = t

    def tick(self, t_s: float) -> list[AlarmEvent]:
        """Advance time to t_s without samples: shelving expiry and state-alarm delays.

        Analog alarms change only on samples (no data is no information). Call it from a
        timer so a shelved alarm returns even when no data flows. ValueError for NaN/inf.
        """
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        with self._lock:
            protos: list[_Proto] = []
            self._lazy_begin()
            try:
                for a in self._alarms.values():
                    if a.analog:
                        if a.shelved and a.shelved_until <= t:
                            self._unshelve(a, a.shelved_until, "", True, protos)
                    else:
                        self._advance_state(a, t, protos)
                self._advance_now(t)
            finally:
                init = self._lazy_end()
            return self._finish(protos, init)

    def reset_time(self, t_s: float | None = None) -> None:
        """Forget the time base after a backward jump (a replay looping) or a restart.

        Standing alarms, conditions and acknowledgement are kept; pending on/off-delay timers
        restart at the next sample (or state change); the next block may start at any time.
        With t_s (the new current time), shelving keeps its remaining duration.
        """
        if t_s is not None and not math.isfinite(float(t_s)):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        with self._lock:
            self._gen += 1
            for a in self._alarms.values():
                a.restart_timers()
                if t_s is not None and a.shelved and math.isfinite(self._now):
                    remaining = max(a.shelved_until - self._now, 0.0)
                    a.shelved_until = float(t_s) + remaining
            self._last_sample_t = None
            self._now = float(t_s) if t_s is not None else _NAN

    def _advance_now(self, t: float) -> None:
        if math.isnan(self._now) or t > self._now:
            self._now = t

    # ---------------------------------------------------------------- events

    def _emit(self, a: _Alarm, etype: EventType, t: float, protos: list[_Proto],
              operator: str = "", note: str = "") -> None:
        text = a.text
        if note:
            text = f"{note}; {text}" if text else note
        ev = AlarmEvent(
            seal_id=self._seal_id, alarm_id=a.id, kind=a.kind, level=a.level,
            channel=a.channel, event=etype, t_s=float(t), active=a.active, value=a.value,
            setpoint=a.cfg.setpoint, unit=a.cfg.unit, text=text, acknowledged=a.acknowledged,
            latched=a.latched, shelved=a.shelved,
            shelved_until_s=a.shelved_until if a.shelved else _NAN, onset_s=a.onset_s,
            raised_s=a.raised_s, extreme_value=a.extreme, first_out=False, operator=operator,
        )
        protos.append(_Proto(float(t), a.rank, next(self._seq), a, ev, a.eligible,
                             a.order_key()))

    def _fo_set(self) -> dict[str, tuple]:
        return {a.id: a.order_key() for a in self._alarms.values() if a.eligible}

    # The first-out set before a batch of evaluation (update, tick) is taken only when the
    # batch changes an alarm: eligibility and order keys change only in _raise, _clear and
    # _unshelve (and every event comes from one of them), so a snapshot taken on entry to the
    # first of those equals one taken at the start of the batch.
    def _lazy_begin(self) -> None:
        self._fo_lazy = True
        self._fo_init = None

    def _lazy_snapshot(self) -> None:
        if self._fo_init is None:
            self._fo_init = self._fo_set()

    def _lazy_end(self) -> dict[str, tuple]:
        self._fo_lazy = False
        init = self._fo_init
        self._fo_init = None
        return {} if init is None else init

    def _finish(self, protos: list[_Proto], init: dict[str, tuple]) -> list[AlarmEvent]:
        """Order the events, fill in first-out as it was at each event, update the records."""
        if not protos:
            return []
        protos.sort(key=lambda p: (p.t, p.rank, p.seq))
        fo = dict(init)
        events = []
        for p in protos:
            if p.eligible:
                fo[p.alarm.id] = p.key
            else:
                fo.pop(p.alarm.id, None)
            first = min(fo, key=fo.__getitem__) if fo else ""
            ev = dataclasses.replace(p.event, first_out=first == p.alarm.id)
            p.alarm.record = ev
            events.append(ev)
        self._version += 1
        self._changed_t = events[-1].t_s
        return events

    def _snapshot(self, a: _Alarm, first: bool) -> AlarmRecord:
        if a.record is not None:
            return dataclasses.replace(a.record, first_out=first)
        protos: list[_Proto] = []
        self._emit(a, EventType.SHELVED if a.shelved else EventType.RAISED,
                   a.raised_s if math.isfinite(a.raised_s) else self._now, protos)
        return dataclasses.replace(protos[0].event, first_out=first)

    def standing(self) -> StandingAlarms:
        """The standing alarms (active, returned unacknowledged, latched, or shelved), in the
        order they were annunciated (alarms never annunciated, e.g. shelved ones, last), with
        the first-out. No side effects: compare ``version`` to see whether it changed."""
        with self._lock:
            listed = [a for a in self._alarms.values() if a.listed]
            elig = [a for a in listed if a.eligible]
            first = min(elig, key=_Alarm.order_key).id if elig else ""

            def key(a: _Alarm) -> tuple:
                r = a.raised_s
                o = a.onset_s
                return (math.isnan(r), 0.0 if math.isnan(r) else r,
                        math.isnan(o), 0.0 if math.isnan(o) else o) + a.rank

            listed.sort(key=key)
            recs = tuple(self._snapshot(a, a.id == first) for a in listed)
            return StandingAlarms(self._seal_id, self._changed_t, recs, first, self._version)

    # ---------------------------------------------------------------- operator requests

    @staticmethod
    def _time_problem(t_s: Any) -> str | None:
        if isinstance(t_s, bool) or not isinstance(t_s, (int, float, np.integer, np.floating)):
            return f"time must be a number, got {t_s!r}"
        if not math.isfinite(float(t_s)):
            return f"time must be finite, got {t_s!r}"
        return None

    def _request(self, alarm_id: Any, t_s: Any, operator: Any, allow_all: bool = True
                 ) -> tuple[str | None, list[_Alarm] | None, str]:
        """Validate an operator request: (error, targets or None for "all", operator)."""
        if not isinstance(operator, str):
            return "operator must be a string", None, ""
        op = operator.strip()[:128]
        err = self._time_problem(t_s)
        if err:
            return err, None, op
        if not isinstance(alarm_id, str):
            return f"alarm id must be a string, got {alarm_id!r}", None, op
        aid = alarm_id.strip()
        if aid.lower() == "all":
            if not allow_all:
                return "shelve one alarm at a time (\"all\" is not allowed)", None, op
            return None, None, op
        a = self._alarms.get(aid)
        if a is None:
            known = ", ".join(self._alarms)
            return f"unknown alarm id {aid!r} (known: {known})", None, op
        return None, [a], op

    def acknowledge(self, alarm_id: str, t_s: float, operator: str = "") -> ManagementResult:
        """Acknowledge one alarm or "all" (all unacknowledged, not shelved). Acknowledging
        an alarm that needs none succeeds and changes nothing (a retried call is harmless)."""
        with self._lock:
            err, targets, op = self._request(alarm_id, t_s, operator)
            if err:
                return ManagementResult(False, err)
            t = float(t_s)
            if targets is None:
                targets = [a for a in self._alarms.values()
                           if not a.acknowledged and not a.shelved]
            todo = [a for a in targets if not a.acknowledged]
            if not todo:
                return ManagementResult(True, "nothing to acknowledge")
            init = self._fo_set()
            protos: list[_Proto] = []
            for a in todo:
                a.acknowledged = True
                a.operator = op
                self._emit(a, EventType.ACKNOWLEDGED, t, protos, op,
                           f"acknowledged by {op}" if op else "acknowledged")
                a.end_episode_if_normal()
            self._advance_now(t)
            events = self._finish(protos, init)
            ids = tuple(a.id for a in todo)
            return ManagementResult(True, f"acknowledged: {', '.join(ids)}", ids, tuple(events))

    def reset(self, alarm_id: str, t_s: float, operator: str = "") -> ManagementResult:
        """Reset latched alarms whose condition has returned (a reset also acknowledges).

        One id: refused if it is not latched or still active. "all": resets every latched,
        returned, not shelved alarm and names those still active (not reset).
        """
        with self._lock:
            err, targets, op = self._request(alarm_id, t_s, operator)
            if err:
                return ManagementResult(False, err)
            t = float(t_s)
            if targets is None:
                latched = [a for a in self._alarms.values() if a.latched and not a.shelved]
                todo = [a for a in latched if not a.active]
                still = [a.id for a in latched if a.active]
                if not latched:
                    return ManagementResult(True, "nothing latched")
            else:
                a = targets[0]
                if not a.latched:
                    return ManagementResult(False, f"{a.id} is not latched: nothing to reset")
                if a.active:
                    return ManagementResult(
                        False, f"{a.id} cannot be reset: its condition still stands (active)")
                todo, still = [a], []
            init = self._fo_set()
            protos: list[_Proto] = []
            for a in todo:
                a.latched = False
                a.acknowledged = True
                a.operator = op
                self._emit(a, EventType.RESET, t, protos, op,
                           f"reset by {op}" if op else "reset")
                a.end_episode_if_normal()
            self._advance_now(t)
            events = self._finish(protos, init)
            ids = tuple(a.id for a in todo)
            msg = f"reset: {', '.join(ids) or 'none'}"
            if still:
                msg += f"; still active, not reset: {', '.join(still)}"
            return ManagementResult(True, msg, ids, tuple(events))

    def shelve(self, alarm_id: str, duration_s: float, t_s: float, operator: str = ""
               ) -> ManagementResult:
        """Shelve one alarm until t_s + duration_s (0 < duration <= MAX_SHELVE_S; 0 unshelves
        at once, as ShelveAlarm.srv says). Shelving again replaces the expiry time. While
        shelved the alarm is evaluated but not annunciated; on return it is re-evaluated."""
        with self._lock:
            err, targets, op = self._request(alarm_id, t_s, operator, allow_all=False)
            if err:
                return ManagementResult(False, err)
            if isinstance(duration_s, bool) or not isinstance(
                    duration_s, (int, float, np.integer, np.floating)):
                return ManagementResult(False, f"duration must be a number, got {duration_s!r}")
            d = float(duration_s)
            if not (math.isfinite(d) and 0.0 <= d <= MAX_SHELVE_S):
                return ManagementResult(
                    False, f"duration must be in (0, {MAX_SHELVE_S:g}] s (0 unshelves), "
                           f"got {duration_s!r}")
            if d == 0.0:
                return self.unshelve(alarm_id, t_s, operator)
            assert targets is not None
            a = targets[0]
            if not a.cfg.shelvable:
                return ManagementResult(False, f"{a.id} may not be shelved (configured)")
            t = float(t_s)
            again = a.shelved
            self._gen += 1
            a.shelved = True
            a.shelved_until = t + d
            a.operator = op
            init = self._fo_set()
            protos: list[_Proto] = []
            note = f"shelved {'again ' if again else ''}for {d:g} s until {t + d:.3f} s"
            self._emit(a, EventType.SHELVED, t, protos, op, note + (f" by {op}" if op else ""))
            self._advance_now(t)
            events = self._finish(protos, init)
            return ManagementResult(True, f"{a.id}: {note}", (a.id,), tuple(events))

    def unshelve(self, alarm_id: str, t_s: float, operator: str = "") -> ManagementResult:
        """Return one shelved alarm or "all"; an active one is re-annunciated (RAISED)."""
        with self._lock:
            err, targets, op = self._request(alarm_id, t_s, operator)
            if err:
                return ManagementResult(False, err)
            if targets is None:
                targets = [a for a in self._alarms.values() if a.shelved]
            todo = [a for a in targets if a.shelved]
            if not todo:
                return ManagementResult(True, "nothing shelved")
            t = float(t_s)
            init = self._fo_set()
            protos: list[_Proto] = []
            for a in todo:
                self._unshelve(a, t, op, False, protos)
            self._advance_now(t)
            events = self._finish(protos, init)
            ids = tuple(a.id for a in todo)
            return ManagementResult(True, f"unshelved: {', '.join(ids)}", ids, tuple(events))

    def _unshelve(self, a: _Alarm, t: float, op: str, expired: bool,
                  protos: list[_Proto]) -> None:
        """End shelving and re-evaluate: active -> re-annunciated; latched -> stays standing
        (unacknowledged if it tripped while shelved); otherwise normal."""
        self._gen += 1
        if self._fo_lazy:
            self._lazy_snapshot()
        a.shelved = False
        a.shelved_until = _NAN
        if not a.active and not a.latched:
            a.acknowledged = True  # it returned while shelved: nothing left to annunciate
        elif a.active:
            a.acknowledged = False
        if a.standing and math.isnan(a.raised_s):
            a.raised_s = t
        a.end_episode_if_normal()
        who = f" by {op}" if op else ""
        note = "shelving expired" if expired else f"unshelved{who}"
        self._emit(a, EventType.UNSHELVED, t, protos, op, note)
        if a.active:
            self._emit(a, EventType.RAISED, t, protos, "", "re-annunciated after shelving")

    # ---------------------------------------------------------------- persistence

    def to_dict(self) -> dict[str, Any]:
        """The management state as JSON-serialisable data: setpoints in force, and every
        standing or shelved alarm with its flags, episode and last record. Delay timers are
        not kept (a restart is a new time base, as :meth:`reset_time`)."""
        with self._lock:
            alarms = []
            for a in self._alarms.values():
                if not a.listed:
                    continue
                alarms.append({
                    "alarm_id": a.id,
                    "active": a.active,
                    "acknowledged": a.acknowledged,
                    "latched": a.latched,
                    "onset_s": _jf(a.onset_s),
                    "raised_s": _jf(a.raised_s),
                    "extreme_value": _jf(a.extreme),
                    "value": _jf(a.value),
                    "text": a.text,
                    "cond_text": a.cond_text,
                    "shelved": a.shelved,
                    "shelved_until_s": _jf(a.shelved_until),
                    "operator": a.operator,
                    "record": a.record.to_dict() if a.record is not None else None,
                })
            return {
                "format": STATE_FORMAT,
                "format_version": STATE_FORMAT_VERSION,
                "seal_id": self._seal_id,
                "now_s": _jf(self._now),
                "changed_s": _jf(self._changed_t),
                "version": self._version,
                "setpoints": {k: sp.to_dict() for k, sp in self._setpoints.items()},
                "alarms": alarms,
            }

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        setpoints: Mapping[str, AlarmSetpoint] | Iterable[AlarmSetpoint] | None = None,
        *,
        channels: Mapping[int, Iterable[str]] | None = None,
    ) -> AlarmManager:
        """A manager from :meth:`to_dict` data: with the saved setpoints, or with the
        given (current) ones. StateFileError if the data cannot be trusted."""
        _check_header(data)
        if setpoints is None:
            setpoints = _saved_setpoints(data)
        mgr = cls(data["seal_id"], setpoints, channels=channels)
        mgr.restore(data)
        return mgr

    def restore(self, data: Mapping[str, Any]) -> StandingAlarms:
        """Apply saved management state to this manager (same seal). All or nothing:
        StateFileError leaves the manager unchanged. An alarm saved but no longer configured
        comes back out of service (disabled, returned) so it can still be acknowledged and
        reset: a standing DANGER is never dropped silently."""
        _check_header(data)
        if data["seal_id"] != self._seal_id:
            raise StateFileError(f"state is for seal {data['seal_id']!r}, "
                                 f"this manager is {self._seal_id!r}")
        entries = data.get("alarms")
        if not isinstance(entries, list):
            raise StateFileError("'alarms' must be a list")
        parsed = []
        saved_sps: dict[str, AlarmSetpoint] | None = None
        for e in entries:
            try:
                parsed.append(_parse_alarm_entry(e))
            except (ValueError, TypeError, KeyError) as exc:
                raise StateFileError(f"bad alarm entry {e!r:.200}: {exc}") from None
        for p in parsed:
            kind, level = p["kind"], p["level"]
            if make_alarm_id(kind, level) not in self._setpoints:
                if saved_sps is None:
                    saved_sps = _saved_setpoints(data)
                if make_alarm_id(kind, level) not in saved_sps:
                    raise StateFileError(f"{p['alarm_id']}: no setpoint in the state file")
        try:
            now = _pf(data.get("now_s"), "now_s")
            changed_t = _pf(data.get("changed_s"), "changed_s")
        except ValueError as exc:
            raise StateFileError(str(exc)) from None
        with self._lock:
            self._gen += 1
            for p in parsed:
                aid = p["alarm_id"]
                a = self._alarms.get(aid)
                if a is None:
                    base = make_alarm_id(p["kind"], p["level"])
                    sp = self._setpoints.get(base)
                    if sp is None:
                        assert saved_sps is not None
                        sp = dataclasses.replace(saved_sps[base], enabled=False)
                        self._setpoints[base] = sp
                    a = _Alarm(sp, p["channel"])
                    self._add(a)
                a.active = p["active"] and a.cfg.enabled
                a.cond = a.active
                a.restart_timers()
                a.acknowledged = p["acknowledged"]
                a.latched = p["latched"]
                a.onset_s = p["onset_s"]
                a.raised_s = p["raised_s"]
                a.extreme = p["extreme_value"]
                a.value = p["value"]
                a.text = p["text"]
                a.cond_text = p["cond_text"]
                a.shelved = p["shelved"]
                a.shelved_until = p["shelved_until_s"] if a.shelved else _NAN
                a.operator = p["operator"]
                rec = p["record"]
                if rec is not None and rec.active != a.active:
                    rec = dataclasses.replace(rec, active=a.active)
                a.record = rec
                if a.standing and math.isnan(a.onset_s):
                    a.onset_s = a.raised_s if math.isfinite(a.raised_s) else 0.0
            self._last_sample_t = None
            self._now = now
            self._changed_t = changed_t
            self._version += 1
            return self.standing()

    def save_state(self, path: str | os.PathLike[str]) -> None:
        """Write the state file atomically (temp file in the same directory, fsync,
        os.replace, directory fsync), with a SHA-256 of the content against corruption."""
        payload = self.to_dict()
        body = _canonical(payload)
        doc = {"sha256": hashlib.sha256(body.encode("utf-8")).hexdigest(), "state": payload}
        text = json.dumps(doc, sort_keys=True, indent=1, allow_nan=False) + "\n"
        path = os.fspath(path)
        directory = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp",
                                   dir=directory)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, 0o644)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        try:
            dfd = os.open(directory, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(dfd)
        except OSError:
            pass
        finally:
            os.close(dfd)

    def load_state(self, path: str | os.PathLike[str]) -> StandingAlarms:
        """Restore from a file written by :meth:`save_state`; returns the standing alarms.

        FileNotFoundError if there is none (a first start); StateFileError (naming the file
        and the reason) if it is corrupt, truncated, tampered with, for another seal or of an
        unknown format: the caller decides (log, keep the file for inspection, start fresh).
        """
        path = os.fspath(path)
        with open(path, "rb") as f:
            raw = f.read(_MAX_STATE_BYTES + 1)
        if len(raw) > _MAX_STATE_BYTES:
            raise StateFileError(f"{path}: larger than {_MAX_STATE_BYTES} bytes")
        try:
            doc = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
        except (UnicodeDecodeError, ValueError) as exc:
            raise StateFileError(f"{path}: not a valid state file ({exc})") from None
        if not isinstance(doc, dict) or set(doc) != {"sha256", "state"}:
            raise StateFileError(f"{path}: not a valid state file (expected sha256 and state)")
        payload = doc["state"]
        try:
            digest = hashlib.sha256(_canonical(payload).encode("utf-8")).hexdigest()
        except (TypeError, ValueError) as exc:
            raise StateFileError(f"{path}: not a valid state file ({exc})") from None
        if digest != doc["sha256"]:
            raise StateFileError(f"{path}: checksum mismatch (corrupt or edited)")
        try:
            return self.restore(payload)
        except StateFileError as exc:
            raise StateFileError(f"{path}: {exc}") from None


def _canonical(payload: Any) -> str:
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-standard JSON constant {name}")


def _check_header(data: Any) -> None:
    if not isinstance(data, Mapping):
        raise StateFileError("state must be a mapping")
    if data.get("format") != STATE_FORMAT:
        raise StateFileError(f"not an alarm state (format {data.get('format')!r})")
    if data.get("format_version") != STATE_FORMAT_VERSION:
        raise StateFileError(f"unsupported alarm state version {data.get('format_version')!r}")
    if not isinstance(data.get("seal_id"), str) or not data["seal_id"]:
        raise StateFileError("state lacks a seal_id")


def _saved_setpoints(data: Mapping[str, Any]) -> dict[str, AlarmSetpoint]:
    raw = data.get("setpoints")
    if not isinstance(raw, Mapping):
        raise StateFileError("state lacks its setpoints")
    out = {}
    for key, d in raw.items():
        try:
            sp = AlarmSetpoint.from_dict(d)
        except ValueError as exc:
            raise StateFileError(f"setpoint {key!r}: {exc}") from None
        if sp.alarm_id != key:
            raise StateFileError(f"setpoint keyed {key!r} is for {sp.alarm_id!r}")
        out[key] = sp
    return out


def _parse_alarm_entry(e: Any) -> dict[str, Any]:
    if not isinstance(e, Mapping):
        raise ValueError("not a mapping")
    kind, level, channel = parse_alarm_id(e["alarm_id"])
    out: dict[str, Any] = {"alarm_id": e["alarm_id"], "kind": kind, "level": level,
                           "channel": channel}
    for k in ("active", "acknowledged", "latched", "shelved"):
        if not isinstance(e[k], bool):
            raise ValueError(f"{k} must be a boolean")
        out[k] = e[k]
    for k in ("onset_s", "raised_s", "extreme_value", "value", "shelved_until_s"):
        out[k] = _pf(e[k], k)
    for k in ("text", "cond_text", "operator"):
        if not isinstance(e[k], str):
            raise ValueError(f"{k} must be a string")
        out[k] = e[k]
    if out["shelved"] and not math.isfinite(out["shelved_until_s"]):
        raise ValueError("shelved without a finite shelved_until_s")
    rec = e["record"]
    out["record"] = None if rec is None else AlarmEvent.from_dict(rec)
    if out["record"] is not None and out["record"].alarm_id != out["alarm_id"]:
        raise ValueError("record is for another alarm")
    return out
