"""Alarm evaluation: monitored values against their setpoints, in measurement time.

Analog alarms (:class:`AnalogEvaluator`): a Schmitt trigger on the setpoint and its deadband,
on- and off-delays, latching, NaN samples carrying no information, vectorised over a block.
State alarms (:class:`StateEvaluator`): conditions set by the caller, with the same delays in
continuous time. Both are parts of :class:`~seal_monitor.twin.alarms.AlarmManager` and work on
its state (``_alarms``, ``_by_kind``, the generation ``_gen``, the first-out snapshot).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..timefmt import iso_utc
from .events import AlarmEvent
from .setpoints import (
    _CHANNEL_RE,
    _KIND_SPECS,
    ANALOG_KINDS,
    HIGH,
    LOW,
    STATE_KINDS,
    AlarmKind,
    AlarmLevel,
    AlarmSetpoint,
    EventType,
    make_alarm_id,
)

__all__ = ["AnalogEvaluator", "StateEvaluator", "monitored_values"]

_NAN = math.nan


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


class AnalogEvaluator:
    """Evaluation of the analog alarms on blocks of samples (part of AlarmManager)."""

    _lock: Any
    _alarms: dict[str, _Alarm]
    _by_kind: dict[AlarmKind, list[_Alarm]]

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


class StateEvaluator:
    """Transitions of every alarm, and the evaluation of the state alarms in continuous time
    (part of AlarmManager)."""

    _lock: Any
    _alarms: dict[str, _Alarm]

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
                    f"{_fmt(cfg.setpoint, cfg.unit)} (condition since {iso_utc(a.since)})")
        op = "<" if cfg.direction == HIGH else ">"
        return (f"{name} returned: {q} {_fmt(value, cfg.unit)} {op} "
                f"{_fmt(cfg.return_threshold, cfg.unit)} for {cfg.off_delay_s:g} s")

    @staticmethod
    def _state_args(kind: int, level: int, channel: str, t_s: float, hint: str = ""
                    ) -> tuple[AlarmKind, AlarmLevel, float]:
        """A state alarm's kind, level and time [s], checked (ValueError says what is wrong)."""
        k = AlarmKind(kind)
        lv = AlarmLevel(level)
        if k not in STATE_KINDS:
            raise ValueError(f"{k.name} is an analog alarm{hint}")
        if not isinstance(channel, str) or (channel and not _CHANNEL_RE.match(channel)):
            raise ValueError(f"bad channel name {channel!r} (letters, digits, _ and -)")
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        return k, lv, t

    def _state_alarm(self, k: AlarmKind, lv: AlarmLevel, channel: str) -> _Alarm:
        """The state alarm of (kind, level, channel), made on first use (hold the lock)."""
        sp = self._setpoints.get(make_alarm_id(k, lv))
        if sp is None:
            raise ValueError(f"no setpoint configured for {make_alarm_id(k, lv)}")
        aid = make_alarm_id(k, lv, channel)
        a = self._alarms.get(aid)
        if a is None:
            a = _Alarm(sp, channel)
            self._add(a)
        return a

    def set_state(self, kind: int, level: int, active: bool, t_s: float, text: str = "",
                  channel: str = "") -> list[AlarmEvent]:
        """Set or clear the condition of a state alarm (SENSOR_FAULT, MODEL_FAULT) at t_s.

        The alarm's delays and latching apply; ``text`` (the reason) goes into the events.
        A t_s earlier than the last time this alarm saw is taken as that time (the fault is
        not lost over a clock mismatch). ValueError for a kind that is not a state alarm, a
        level without a setpoint, a bad channel name or a non-finite time. A disabled alarm
        ignores the call.
        """
        k, lv, t = self._state_args(kind, level, channel, t_s,
                                    ": feed it through update()")
        if not isinstance(text, str):
            raise ValueError("text must be a string")
        with self._lock:
            self._gen += 1
            a = self._state_alarm(k, lv, channel)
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

