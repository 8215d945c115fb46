"""ISA-18.2 alarm management for one seal: the :class:`AlarmManager`.

It is made of parts, each in its own module and all working on the manager's state:
evaluation (:mod:`.evaluate`: analog alarms on samples, state alarms set by the caller),
persistence (:mod:`.store`), and here annunciation (events in time order with the first-out,
the standing alarms) and management (acknowledge, reset, shelve, unshelve, run-time setpoint
changes).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..timefmt import iso_utc
from .evaluate import AnalogEvaluator, StateEvaluator, _Alarm, _Proto
from .events import AlarmEvent, AlarmRecord, ManagementResult, StandingAlarms
from .setpoints import (
    _CHANNEL_RE,
    MAX_SHELVE_S,
    STATE_KINDS,
    AlarmKind,
    AlarmSetpoint,
    EventType,
    check_setpoints,
    default_setpoints,
    pair_problem,
)
from .store import AlarmStore

__all__ = ["AlarmManager", "MAX_ECHO_CHARS", "clip_text"]

_NAN = math.nan
#: The longest piece of a request echoed back in an answer or a log line [characters].
MAX_ECHO_CHARS = 80


def clip_text(value: Any, limit: int = MAX_ECHO_CHARS) -> str:
    """``repr(value)`` cut to about ``limit`` characters, saying how long it was: what a
    request carried, safe to echo into an answer or a log (a 10 MB alarm id is not)."""
    if isinstance(value, str) and len(value) > limit:
        return f"{value[:limit]!r}... ({len(value)} characters)"
    text = repr(value)
    if len(text) > limit:
        return f"{text[:limit]}... ({len(text)} characters)"
    return text

_MGMT_FIELDS = frozenset(
    {"setpoint", "deadband", "on_delay_s", "off_delay_s", "latching", "enabled", "shelvable",
     "description"}
)


class Annunciator:
    """The alarm table, its events in time order with the first-out, and the standing
    alarms (part of AlarmManager)."""

    _seal_id: str
    _setpoints: dict[str, AlarmSetpoint]
    _lock: Any
    _alarms: dict[str, _Alarm]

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


class AlarmManager(AnalogEvaluator, StateEvaluator, AlarmStore, Annunciator):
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

    _check_setpoints = staticmethod(check_setpoints)
    _pair_problem = staticmethod(pair_problem)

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
                return ManagementResult(False, f"unknown setpoint {clip_text(alarm_id)}{hint}")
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


    def raise_notice(self, kind: int, level: int, channel: str, t_s: float, text: str
                     ) -> list[AlarmEvent]:
        """Annunciate a one-off event of a state alarm (e.g. MODEL_FAULT.ALERT.state_file:
        the saved alarm state was lost): raised and returned at ``t_s`` [s] at once, so it
        stands, unacknowledged, until an operator acknowledges it. The manager's time base
        (:attr:`now_s`) is not moved: ``t_s`` may be on another clock than the samples."""
        k, lv, t = self._state_args(kind, level, channel, t_s)
        with self._lock:
            self._gen += 1
            a = self._state_alarm(k, lv, channel)
            init = self._fo_set()
            protos: list[_Proto] = []
            a.cond_text = text
            a.since = None
            self._raise(a, t, 1.0, protos)
            self._clear(a, t, 0.0, protos)
            a.cond = False
            a.restart_timers()
            return self._finish(protos, init)

    # ---------------------------------------------------------------- operator requests

    @staticmethod
    def _time_problem(t_s: Any) -> str | None:
        if isinstance(t_s, bool) or not isinstance(t_s, (int, float, np.integer, np.floating)):
            return f"time must be a number, got {clip_text(t_s)}"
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
            return f"alarm id must be a string, got {clip_text(alarm_id)}", None, op
        aid = alarm_id.strip()
        if aid.lower() == "all":
            if not allow_all:
                return "shelve one alarm at a time (\"all\" is not allowed)", None, op
            return None, None, op
        a = self._alarms.get(aid)
        if a is None:
            known = ", ".join(self._alarms)
            return f"unknown alarm id {clip_text(aid)} (known: {known})", None, op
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
                return ManagementResult(
                    False, f"duration must be a number, got {clip_text(duration_s)}")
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
            note = f"shelved {'again ' if again else ''}for {d:g} s until {iso_utc(t + d)}"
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

