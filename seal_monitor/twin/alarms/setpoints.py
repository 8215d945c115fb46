"""Alarm setpoints: kinds, levels, setpoints and their validation, the defaults, alarm ids.

What each alarm means and why its default setpoint is what it is: ``docs/alarms.md``. The
monitored values are SI (m) or ratios; a setpoint outside its kind's physical range is refused
(that catches unit slips such as um given for m).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "ANALOG_KINDS", "HIGH", "LOW", "MAX_DELAY_S", "MAX_SHELVE_S", "STATE", "STATE_KINDS",
    "AlarmKind", "AlarmLevel", "AlarmSetpoint", "EventType",
    "check_setpoints", "default_setpoints", "make_alarm_id", "pair_problem", "parse_alarm_id",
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
_CHANNEL_RE = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")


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


def check_setpoints(
    setpoints: Mapping[str, AlarmSetpoint] | Iterable[AlarmSetpoint],
) -> dict[str, AlarmSetpoint]:
    """The setpoints keyed by setpoint id, checked: each an AlarmSetpoint, keyed by its own id,
    no duplicates, DANGER not less severe than ALERT of the same kind (ValueError)."""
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
        problem = pair_problem(out, sp)
        if problem:
            raise ValueError(problem)
    return out


def pair_problem(sps: Mapping[str, AlarmSetpoint], sp: AlarmSetpoint) -> str | None:
    """DANGER must not be less severe than ALERT of the same kind: the reason, or None."""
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
