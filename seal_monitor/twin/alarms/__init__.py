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

Modules
-------
:mod:`.setpoints` (kinds, levels, setpoints, defaults, ids), :mod:`.events` (events and
records), :mod:`.evaluate` (analog and state alarm evaluation), :mod:`.manage` (the
:class:`AlarmManager`: annunciation, first-out, operator requests), :mod:`.store` (the state
file). This package re-exports their public face.
"""

from __future__ import annotations

import os  # noqa: F401 - re-exported: test_alarms patches A.os.replace (atomic state save)

from .evaluate import monitored_values
from .events import AlarmEvent, AlarmRecord, ManagementResult, StandingAlarms, to_sec_nanosec
from .manage import AlarmManager
from .setpoints import (
    ANALOG_KINDS,
    MAX_DELAY_S,
    MAX_SHELVE_S,
    STATE_KINDS,
    AlarmKind,
    AlarmLevel,
    AlarmSetpoint,
    EventType,
    default_setpoints,
    make_alarm_id,
    parse_alarm_id,
)
from .store import STATE_FORMAT, StateFileError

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

