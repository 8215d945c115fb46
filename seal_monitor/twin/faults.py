"""SENSOR_FAULT and MODEL_FAULT: the reasons behind each state alarm, and the detection of
the sensor faults of a block (invalid samples, flat-lined probe, no usable sample).

A state alarm's condition stands while any of its reasons does (a reason is a short word:
"invalid", "stale", "flatline", "engine", ...); the alarm manager is told only when the
condition changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .alarms import AlarmEvent, AlarmKind, AlarmLevel, AlarmManager, make_alarm_id
from .config import MonitorConfig
from .inputs import ANGLE, AXIAL, ChannelStats, InputChecks, is_time

__all__ = ["ALERT", "ANGLE_FAULTS", "AXIAL_FAULTS", "DANGER", "MODEL_FAULTS", "Faults"]

ALERT = AlarmLevel.ALERT
DANGER = AlarmLevel.DANGER
FaultKey = tuple[AlarmKind, AlarmLevel, str]
# the state alarms (kind, level, channel) behind groups of fault reasons
AXIAL_FAULTS: tuple[FaultKey, ...] = (
    (AlarmKind.SENSOR_FAULT, ALERT, AXIAL), (AlarmKind.SENSOR_FAULT, DANGER, AXIAL))
ANGLE_FAULTS: tuple[FaultKey, ...] = ((AlarmKind.SENSOR_FAULT, ALERT, ANGLE),)
MODEL_FAULTS: tuple[FaultKey, ...] = (
    (AlarmKind.MODEL_FAULT, DANGER, ""), (AlarmKind.MODEL_FAULT, ALERT, ""))


class Faults:
    """The reasons of the state alarms of one monitor, and sensor fault detection.

    alarms: the monitor's alarm manager; stats: its channel counters; fault_time: maps a
    requested stamp (maybe not a number) onto the time [s] to stamp a fault with.
    """

    def __init__(self, config: MonitorConfig, alarms: AlarmManager,
                 stats: dict[str, ChannelStats], fault_time: Callable[[Any], float]) -> None:
        self.config = config
        self.alarms = alarms
        self.stats = stats
        self._fault_time = fault_time
        self._faults: dict[tuple[int, int, str], set[str]] = {}
        # (kind, level, channel) -> (its reasons in _faults, alarm id)
        self._fault_ids: dict[FaultKey, tuple[set[str], str]] = {}
        self._fault_gen = 0  # increases on every change of a reason set
        self._quiet_seen: dict[tuple, tuple] = {}  # see quiet
        self.start_ref: float | None = None  # clock [s] of the first tick (start-up inhibit)
        # per channel: (measurement time [s] the samples began to be identical, their value)
        self.flat = {AXIAL: (math.nan, math.nan), ANGLE: (math.nan, math.nan)}

    def set(self, kind: AlarmKind, level: AlarmLevel, ch: str, reason: str, active: bool,
            t_s: float, text: str) -> list[AlarmEvent]:
        """Set or clear one reason of a state alarm at t_s [s]; its condition stands while
        any reason does. The alarm manager is told only when its condition changes (a
        condition restored from a state file is cleared by the first good data too)."""
        ent = self._fault_ids.get((kind, level, ch))
        if ent is None:
            ent = self._entry(kind, level, ch)
        reasons, aid = ent
        if active:
            if reason not in reasons:
                reasons.add(reason)
                self._fault_gen += 1
        elif reason in reasons:
            reasons.discard(reason)
            self._fault_gen += 1
        want = bool(reasons)
        if want == self.alarms.condition(aid):
            return []
        return self.alarms.set_state(kind, level, want, self._fault_time(t_s),
                                     text, channel=ch)

    def _entry(self, kind: AlarmKind, level: AlarmLevel, ch: str) -> tuple[set[str], str]:
        ent = (self._faults.setdefault((int(kind), int(level), ch), set()),
               make_alarm_id(kind, level, ch))
        self._fault_ids[(kind, level, ch)] = ent
        return ent

    def has(self, kind: AlarmKind, level: AlarmLevel, ch: str, reason: str) -> bool:
        """The reason stands behind that state alarm."""
        ent = self._fault_ids.get((kind, level, ch))
        return ent is not None and reason in ent[0]

    def input_faults(self, inputs: InputChecks, ch: str, t0: float, end: float,
                     frame_id: str) -> list[AlarmEvent]:
        """The faults of a block of channel ch accepted (first and last stamps [s]): a
        sample rate that the stamps contradict (Not-OK: SENSOR_FAULT DANGER on the axial,
        ALERT on the angle), two sources on one channel (SENSOR_FAULT ALERT)."""
        rate = inputs.rate_mismatch(ch)
        src = inputs.sources(ch, t0, end, frame_id)
        if rate:
            src = ""  # a mislabelled rate makes the blocks overlap: not a second source
        ev: list[AlarmEvent] = []
        sf = AlarmKind.SENSOR_FAULT
        st = self.stats[ch]
        for reason, why, level in (("rate", rate, DANGER if ch == AXIAL else ALERT),
                                   ("source", src, ALERT)):
            if why:
                if not self.has(sf, level, ch, reason):
                    inputs.notes.append(f"{ch}: {why}")
                st.last_problem = why
                ev += self.set(sf, level, ch, reason, True, t0, f"{ch}: {why}")
            elif self.has(sf, level, ch, reason):
                ev += self.set(sf, level, ch, reason, False, t0, f"{ch}: {reason} OK again")
        return ev

    def never_fed(self, now_s: float, clock_s: float | None) -> list[AlarmEvent]:
        """An axial channel that never received a block is Not-OK once the start-up
        inhibit (``startup_inhibit_s``) has passed since the first tick: SENSOR_FAULT DANGER
        stamped at the caller's clock clock_s [s] (measurement time ``now_s`` offline)."""
        st = self.stats[AXIAL]
        if st.blocks:
            return []
        ref = (float(clock_s) if clock_s is not None and is_time(clock_s)
               else float(now_s) if is_time(now_s) else None)
        if ref is None:
            return []
        if self.start_ref is None or ref < self.start_ref:
            self.start_ref = ref
        waited = ref - self.start_ref
        sf = AlarmKind.SENSOR_FAULT
        if waited <= self.config.startup_inhibit_s or self.has(sf, DANGER, AXIAL, "never"):
            return []
        st.last_problem = f"no axial data received in {waited:.1f} s since start-up"
        return self.set(sf, DANGER, AXIAL, "never", True, ref,
                        f"axial: never received data ({st.last_problem})")

    def quiet(self, keys: tuple[FaultKey, ...]) -> bool:
        """No reason stands behind these state alarms and none has its condition: clearing
        any of their reasons (``set`` with active False) changes nothing. (Remembered
        while neither the reasons nor the alarms changed.)"""
        mgr = self.alarms
        gens = (mgr, mgr.generation, self._fault_gen)
        if self._quiet_seen.get(keys) == gens:
            return True
        cond = mgr.condition
        ids = self._fault_ids
        for key in keys:
            ent = ids.get(key)
            reasons, aid = ent if ent is not None else self._entry(*key)
            if reasons or cond(aid):
                return False
        self._quiet_seen[keys] = gens
        return True

    def reasons(self) -> dict[str, list[str]]:
        """The reasons standing behind each state alarm condition (for diagnostics)."""
        out = {}
        for (k, lv, ch), reasons in self._faults.items():
            if reasons:
                out[make_alarm_id(k, lv, ch)] = sorted(reasons)
        return out

    def flatline(self, ch: str, t0: float, t1: float, fin: np.ndarray, quiet: bool = False
                 ) -> list[AlarmEvent]:
        """Flat-line detection on the raw samples ``fin`` (identical for flatline_s) of a
        chunk from t0 to t1 [s]. quiet: the channel's sensor alarms are known quiet (then a
        clear is a no-op, not made)."""
        cfg = self.config.axial if ch == AXIAL else self.config.angle
        start, val = self.flat[ch]
        if fin.size:
            last = fin.item(-1)
            if (last == fin.item(0) and bool(np.all(fin == fin[0]))
                    and (math.isnan(val) or fin[0] == val)):
                if math.isnan(start):
                    start = t0
                val = float(fin[0])
            else:
                start, val = math.nan, last
            self.flat[ch] = (start, val)
        flat = (not math.isnan(start)) and t1 - start >= cfg.flatline_s
        st = self.stats[ch]
        if flat and not st.flatlined:
            st.last_problem = f"flat-lined for {t1 - start:.2f} s"
        st.flatlined = flat
        if quiet and not flat:
            return []
        level = DANGER if ch == AXIAL else ALERT
        return self.set(AlarmKind.SENSOR_FAULT, level, ch, "flatline", flat, t0,
                        f"{ch}: {st.last_problem}" if flat else f"{ch}: signal moves again")

    def sensor_state(self, t: np.ndarray, good: np.ndarray, raw: np.ndarray, any_good: bool,
                     notes: list[str], nbad: int | None = None, fresh: bool = True
                     ) -> list[AlarmEvent]:
        """The axial sensor alarms after the kept samples of a chunk (times t [s], their
        validity, raw values): invalid samples, flat line, no usable sample. fresh: the
        chunk's block arrived after the channel was last declared stale (only such data is
        data back: a chunk that arrived before does not clear the stale fault)."""
        st = self.stats[AXIAL]
        ev: list[AlarmEvent] = []
        t0 = float(t[0])
        if nbad is None:
            nbad = int((~good).sum())
        if nbad == 0 and any_good and self.quiet(AXIAL_FAULTS):
            # nothing stands: the clears below are no-ops, and after the flat-line check
            # (which sets its alarm as its reasons say) so is the one of no_good
            return self.flatline(AXIAL, t0, float(t[-1]), raw, True)
        t_bad = t0
        if nbad:
            st.last_problem = (f"{nbad} samples NaN/inf or beyond "
                               f"{self.config.axial.max_abs} m")
            notes.append(st.last_problem)
            t_bad = float(t[int(np.argmin(good))])
        sf = AlarmKind.SENSOR_FAULT
        ev += self.set(sf, ALERT, AXIAL, "block", False, t0, "")
        ev += self.set(sf, ALERT, AXIAL, "invalid", nbad > 0, t_bad,
                       f"axial: {st.last_problem}" if nbad else "axial OK")
        ev += self.set(sf, DANGER, AXIAL, "missing", False, t0, "")
        ev += self.set(sf, DANGER, AXIAL, "never", False, t0, "axial data arrives")
        if fresh:
            st.stale = False
            ev += self.set(sf, DANGER, AXIAL, "stale", False, t0, "axial data back")
        # a good sample is a finite raw one (k * x + offset finite needs x finite)
        ev += self.flatline(AXIAL, t0, float(t[-1]), raw if nbad == 0 else raw[np.isfinite(raw)])
        ev += self.set(sf, DANGER, AXIAL, "no_good", not any_good, t0,
                       "axial: no usable sample in a block" if not any_good else "axial OK")
        return ev
