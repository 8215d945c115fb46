"""The measurement time base of the axial channel: where the twin is in measurement time,
how a new chunk's stamps continue it (in order, a short gap bridged, a long gap or a jump
back re-initialising, overlaps rejected), the caller's clock mapped onto measurement time,
and staleness judged on that clock."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .alarms import AlarmManager
from .config import MonitorConfig
from .inputs import ANGLE, AXIAL, CHANNELS, ChannelStats, is_time

__all__ = ["Continuity", "Timeline"]

_count = np.count_nonzero


class Continuity:
    """How a chunk continues the time base (what :meth:`Timeline.continuity` found).

    keep: per sample, not overlapping what came before (None: all kept); jump_back: the
    stamps went back (a new time base); reinit_why: why the twin re-initialises ("" if not);
    bridge_t, bridge_z: the bridged gap's times [s] and axial values [m] (None if none);
    n_miss: samples missing in the gap before the chunk.
    """

    __slots__ = ("keep", "jump_back", "reinit_why", "bridge_t", "bridge_z", "n_miss")

    def __init__(self, reinit_why: str) -> None:
        self.keep: np.ndarray | None = None
        self.jump_back = False
        self.reinit_why = reinit_why
        self.bridge_t: np.ndarray | None = None
        self.bridge_z: np.ndarray | None = None
        self.n_miss = 0


class Timeline:
    """The axial time base (measurement time [s]) and the clock mapping."""

    def __init__(self, config: MonitorConfig) -> None:
        self.config = config
        self.last_t: float | None = None  # time of the last axial sample fed to the twin
        self.last_dt: float | None = None
        self.last_z: float | None = None
        self.newest_axial_end = -math.inf
        self.meas_hint = -math.inf  # measurement time known to have passed (ticks)
        self.old_run_s = 0.0  # consecutive measurement time of only old (late) samples
        self.force_reinit = ""
        self.time_anchor: tuple[float, float] | None = None

    def forget(self) -> None:
        """Re-initialise the twin at the next sample: no last sample to continue from."""
        self.last_t = None
        self.last_z = None

    def jump_back(self, t_new: float, alarms: AlarmManager, angle: Any, st: ChannelStats,
                  newest_end_s: Callable[[float], float],
                  flat: dict[str, tuple[float, float]]) -> None:
        """A jump back in time to t_new [s]: forget the old time base (the alarms', the
        angle history after it, the axial stamps st, the flat-line start)."""
        old = self.last_t if self.last_t is not None else self.newest_axial_end
        alarms.reset_time(t_new)
        angle.drop_after(0.5 * (t_new + old))
        st.last_stamp_s = math.nan
        st.time_jumps_back += 1
        self.newest_axial_end = newest_end_s(t_new)
        self.meas_hint = -math.inf
        flat[AXIAL] = (math.nan, math.nan)

    def continuity(self, t: np.ndarray, z: np.ndarray, valid: np.ndarray, n_valid: int,
                   dt: float, notes: list[str], st: ChannelStats) -> Continuity:
        """How the chunk at times t [s] (axial values z [m], their validity) continues the
        time base; notes and the axial counters st get what was found."""
        cfg = self.config
        c = Continuity(self.force_reinit)
        n = z.size
        if self.last_t is None:
            return c
        expected = self.last_t + (self.last_dt or dt)
        delta = float(t[0]) - expected
        if delta < -0.5 * dt:
            if t[0] < self.last_t - cfg.reinit_gap_s:
                c.jump_back = True
                c.reinit_why = f"stamp jumped back {self.last_t - t[0]:.3f} s"
            else:
                keep = c.keep = t > self.last_t + 0.5 * dt
                nd = n - int(keep.sum())
                if not keep.any():
                    self.old_run_s += n * dt
                    if self.old_run_s > cfg.reinit_gap_s:
                        # only old samples for a while: the time base went back
                        c.jump_back = True
                        keep[:] = True
                        c.reinit_why = (f"only old stamps for {self.old_run_s:.3f} s "
                                        "(time went back)")
                if not c.jump_back:
                    notes.append(f"{nd} samples overlap, duplicate or are late: rejected")
                    st.last_problem = notes[-1]
        elif delta > 0.5 * dt:
            if delta < cfg.max_missing_gap_s:
                c.n_miss = int(round(delta / dt))
            else:
                st.time_jumps_forward += 1
            n_miss = c.n_miss
            if delta >= cfg.reinit_gap_s:
                c.reinit_why = c.reinit_why or f"gap of {delta:.3f} s in data"
                notes.append(f"gap of {delta:.3f} s ({n_miss} samples missing): "
                             "re-initialised")
            elif not c.reinit_why:
                notes.append(f"gap of {delta * 1e3:.1f} ms ({n_miss} samples missing): "
                             "bridged")
                first = z[valid][0] if n_valid else (self.last_z or 0.0)
                last = self.last_z if self.last_z is not None else first
                c.bridge_t = self.last_t + np.arange(1, n_miss + 1) * (
                    (t[0] - self.last_t) / (n_miss + 1))
                c.bridge_z = np.interp(c.bridge_t, [self.last_t, t[0]], [last, first])
        return c

    def skip_shed(self, t0: float, end: float, fs: float, st: ChannelStats) -> None:
        """A block from t0 to end [s] at fs [Hz] was shed: the twin continues after it
        (re-initialised); the samples lost before it (they never arrived) are counted
        missing in st, from the stamps."""
        if self.last_t is not None:
            dt = self.last_dt or 1.0 / fs
            gap = t0 - (self.last_t + dt)
            if 0.5 * dt < gap < self.config.max_missing_gap_s:
                st.samples_missing += int(round(gap / dt))
        self.last_t = end if self.last_t is None else max(self.last_t, end)
        self.last_dt = 1.0 / fs
        self.force_reinit = "load shed (processing fell behind)"

    def fault_time(self, t_s: Any, alarms_now_s: float) -> float:
        """The time [s] to stamp a fault with: t_s if it is one, else the last sample's,
        else the alarms' current time, else 0."""
        if is_time(t_s):
            return float(t_s)
        if self.last_t is not None:
            return self.last_t
        return alarms_now_s if math.isfinite(alarms_now_s) else 0.0

    def measurement_now(self, clock_s: float, stats: dict[str, ChannelStats],
                        alarms_now_s: float) -> float:
        """Estimate of the current measurement time [s] at the caller's clock ``clock_s``:
        the newest stamp plus the clock time since it arrived; without data, the alarm
        state's time carried on by the clock; NaN when there is no time base at all."""
        for ch in CHANNELS:  # the axial channel's time base first
            st = stats[ch]
            if math.isfinite(st.arrival_end_s) and math.isfinite(st.last_arrival_clock_s):
                return st.arrival_end_s + max(clock_s - st.last_arrival_clock_s, 0.0)
        now = alarms_now_s
        if not math.isfinite(now):
            return math.nan
        if self.time_anchor is None:
            self.time_anchor = (now, clock_s)
        return self.time_anchor[0] + max(clock_s - self.time_anchor[1], 0.0)

    def stale_channels(self, now_s: float, clock_s: float | None,
                       stats: dict[str, ChannelStats], angle_on: bool
                       ) -> list[tuple[str, float]]:
        """The channels that turn stale now, with the measurement time [s] to stamp the fault
        with: no block for longer than stale_s of the caller's clock ``clock_s`` (when given,
        the fault stamped last stamp + that time), else of measurement time ``now_s``.
        angle_on: the angle channel is in use and seen."""
        out = []
        cfg = self.config
        for ch in CHANNELS:
            st = stats[ch]
            if ch == ANGLE and not angle_on:
                continue
            last = st.arrival_end_s
            if not math.isfinite(last):
                continue
            if clock_s is not None and not math.isfinite(st.last_arrival_clock_s):
                st.last_arrival_clock_s = float(clock_s)  # arrived before the clock ran
            if clock_s is not None:
                age = clock_s - st.last_arrival_clock_s
                t_est = last + max(age, 0.0)
            elif is_time(now_s):
                age = now_s - last
                t_est = float(now_s)
            else:
                continue
            st.age_s = age
            if age > cfg.stale_s and not st.stale:
                st.stale = True
                st.last_problem = f"no data for {age:.2f} s"
                out.append((ch, t_est))
        return out

