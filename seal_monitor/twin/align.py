"""Alignment of the optional angle channel on the axial samples: the angle history
(:class:`_AngleBuffer`), the angle blocks taken in (checked, counted, their faults), whether
an axial chunk's angle is there, and the angle at the axial samples' times (linear
interpolation; SENSOR_FAULT ALERT on the angle channel when it does not cover them)."""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from .alarms import AlarmEvent, AlarmKind
from .config import MonitorConfig
from .faults import ALERT, ANGLE_FAULTS, DANGER, Faults
from .inputs import ANGLE, AXIAL, InputChecks, as_samples, is_rate, is_time

__all__ = ["AngleAlignment"]

_count = np.count_nonzero


class _AngleBuffer:
    """Recent angle samples (time, value) for interpolation at axial sample times."""

    def __init__(self) -> None:
        # per block [times (None: not built yet, see _times), values, sample period, first
        # time, last time, (t0, fs) when the times are t0 + np.arange(n) / fs, else None]
        self.blocks: deque[list[Any]] = deque()
        self.end_s = -math.inf
        self.last_value = 0.0
        self.seen = False
        self.dt_s = 0.0
        # the stored times are non-decreasing (each block's are, t0 + k / fs, and each block
        # starts after the end of the ones before it): sample() need not sort them
        self.ordered = True

    @staticmethod
    def _times(b: list[Any]) -> np.ndarray:
        if b[0] is None:
            t0, fs = b[5]
            b[0] = t0 + np.arange(b[1].size) / fs
        return b[0]

    @property
    def start_s(self) -> float:
        return self.blocks[0][3] if self.blocks else math.inf

    def clear(self) -> None:
        self.blocks.clear()
        self.end_s = -math.inf
        self.ordered = True

    def add(self, t: np.ndarray, v: np.ndarray, dt_s: float) -> None:
        """A block of samples at non-decreasing times t (t0 + k / fs)."""
        if t.size == 0:
            return
        self._add([t, v, dt_s, t.item(0), t.item(-1), None])

    def add_block(self, t0: float, fs: float, v: np.ndarray) -> None:
        """A whole block: the samples v at t0 + np.arange(n) / fs (built when needed; its
        first and last times are t0 + 0.0 and t0 + (n - 1) / fs, bit for bit)."""
        if v.size == 0:
            return
        self._add([None, v, 1.0 / fs, t0 + 0.0, t0 + (v.size - 1) / fs, (t0, fs)])

    def _add(self, b: list[Any]) -> None:
        first, last = b[3], b[4]
        if self.blocks and not first > self.blocks[-1][4]:
            self.ordered = False
        self.blocks.append(b)
        self.end_s = max(self.end_s, last)
        self.last_value = b[1].item(-1)
        self.seen = True
        self.dt_s = b[2]

    def prune(self, before_s: float) -> None:
        """Drop blocks entirely before ``before_s`` (keep the one that covers it)."""
        blocks = self.blocks
        while len(blocks) > 1 and blocks[1][3] <= before_s:
            blocks.popleft()

    def drop_after(self, after_s: float) -> None:
        """Drop blocks starting after ``after_s`` (an old timeline after a jump back)."""
        while self.blocks and self.blocks[-1][3] > after_s:
            self.blocks.pop()
        self.end_s = self.blocks[-1][4] if self.blocks else -math.inf

    def covers(self, t0: float, t1: float) -> bool:
        tol = 1.5 * self.dt_s + 1e-9
        return bool(self.blocks) and self.start_s <= t0 + tol and self.end_s >= t1 - tol

    def sample(self, t: np.ndarray, key: tuple[float, float] | None = None) -> np.ndarray:
        """The angle at times t (linear interpolation); key (t0, fs) when t is
        t0 + np.arange(n) / fs."""
        if not self.blocks:
            return np.full(t.shape, self.last_value)
        if self.ordered and t.size:
            # the axial times are one angle block's own (same stamps and rate, the common
            # case): np.interp returns the stored values at exact hits, as long as the times
            # are strictly increasing (their spacing well above their rounding; the blocks
            # are in strict order). The same key and size: the same times, bit for bit.
            t_0, t_1 = t.item(0), t.item(-1)
            for b in self.blocks:
                if b[3] == t_0:
                    vv = b[1]
                    if (vv.size == t.size and b[4] == t_1
                            and b[2] > 4.0 * math.ulp(max(abs(t_0), abs(t_1)))
                            and ((key is not None and b[5] == key)
                                 or bool((self._times(b) == t).all()))):
                        return vv.copy()
                    break
        if len(self.blocks) == 1:
            b = self.blocks[0]
            return np.interp(t, self._times(b), b[1])
        tt = np.concatenate([self._times(b) for b in self.blocks])
        vv = np.concatenate([b[1] for b in self.blocks])
        if not self.ordered and np.any(np.diff(tt) <= 0):
            order = np.argsort(tt, kind="stable")
            tt, vv = tt[order], vv[order]
        return np.interp(t, tt, vv)


class AngleAlignment:
    """The angle channel: its history and its alignment on the axial samples.

    inputs, faults: the monitor's input checks and fault reasons; events: where the angle
    channel's events go until the next output takes them (the monitor's orphan events).
    """

    def __init__(self, config: MonitorConfig, inputs: InputChecks, faults: Faults,
                 events: list[AlarmEvent]) -> None:
        self.config = config
        self.inputs = inputs
        self.faults = faults
        self.events = events
        self.buffer = _AngleBuffer()
        self._committed = False

    @property
    def active(self) -> bool:
        """The twin uses a measured angle (an angle stream is configured and present)."""
        return (self.config.use_angle and self.buffer.seen
                and not self.inputs.stats[ANGLE].stale)

    def covered(self, t_end: float, newest_axial_end: float, meas_hint: float,
                angle_end0: float = -math.inf) -> bool:
        """An axial chunk ending at t_end [s] may be processed: the angle covers it, or is
        not in use or stale, or it lags the axial stream (or the measurement time passed)
        by more than channel_skew_s, or it moved on by more than channel_skew_s since the
        chunk's block arrived (angle_end0: the angle's end then [s]) without reaching it: a
        block stamped ahead of the angle waits no longer than that, however far ahead."""
        cfg = self.config
        if not cfg.use_angle or self.inputs.stats[ANGLE].stale:
            return True
        buf = self.buffer
        if buf.seen and buf.end_s >= t_end - 0.5 * buf.dt_s:
            return True
        return (newest_axial_end - t_end > cfg.channel_skew_s
                or meas_hint - t_end > cfg.channel_skew_s
                or (math.isfinite(angle_end0)
                    and buf.end_s - angle_end0 > cfg.channel_skew_s))

    def push(self, t0_s: Any, fs: Any, samples: Any, clock_s: float | None,
             pending_s: float) -> None:
        """An angle block [rad, before conversion] stamped at its first sample t0_s [s] at
        fs [Hz], arrived at the caller's clock clock_s [s]; pending_s: stamp [s] of the
        first axial sample still queued (inf: none)."""
        st = self.inputs.stats[ANGLE]
        x, n = as_samples(samples)
        ok = x is not None and is_rate(fs) and is_time(t0_s)
        why = self.inputs.block_problem(t0_s, fs, x, n) if self.config.use_angle else ""
        if ok and n and not why:
            why = self.inputs.stamp_problem(ANGLE, float(t0_s), float(fs), n, clock_s)
        self.inputs.arrival(ANGLE, t0_s, n, clock_s, rates=ok and not why,
                            fs=float(fs) if ok else math.nan)
        self._committed = False
        try:
            self._block(t0_s, fs, x, n, pending_s, why)
        except Exception:
            if not self._committed:  # keep the accounting whole
                st.samples_rejected += n
                st.samples_block_rejected += n
            raise

    def _reject(self, n: int, why: str, t0_s: Any) -> list[AlarmEvent]:
        """Refuse a whole angle block (counted, SENSOR_FAULT ALERT on the angle, stamped at
        t0_s if it can be trusted, else at the last sample's time)."""
        st = self.inputs.stats[ANGLE]
        st.samples_rejected += n
        st.samples_block_rejected += n
        st.blocks_rejected += 1
        self._committed = True
        st.last_problem = f"block rejected: {why}"
        self.inputs.notes.append(f"angle: {st.last_problem}")
        trusted = is_time(t0_s) and not self.inputs.stamp_untrusted(why)
        return self.faults.set(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "block", True,
                               t0_s if trusted else math.nan, f"angle: {why}")

    def _block(self, t0_s: Any, fs_in: Any, x: np.ndarray | None, n: int, pending: float,
               why: str) -> None:
        cfg = self.config
        st = self.inputs.stats[ANGLE]
        if not cfg.use_angle:
            st.samples_rejected += n
            st.samples_disabled += n
            self._committed = True
            st.last_problem = "angle input disabled (use_angle false)"
            return
        if why:
            self.events.extend(self._reject(n, why, t0_s))
            return
        assert x is not None
        t0 = float(t0_s)
        fs = float(fs_in)
        self.inputs.rate_seen(ANGLE, fs)
        v, good = self.inputs.convert_valid(ANGLE, x)
        t_first = t0 + 0.0  # t[0] and t[-1] of t = t0 + np.arange(n) / fs, bit for bit
        t_last = t0 + (n - 1) / fs
        t: np.ndarray | None = None  # built only when needed
        if self.buffer.seen and t0 < self.buffer.end_s - cfg.reinit_gap_s:
            st.time_jumps_back += 1
            self.inputs.notes.append(f"angle: stamp jumped back {self.buffer.end_s - t0:.3f} s: "
                              "angle history dropped")
            self.buffer.clear()
            st.last_stamp_s = math.nan
            self.faults.flat[ANGLE] = (math.nan, math.nan)
        ngood = int(_count(good))
        nbad = n - ngood
        gap_s = t_first - self.buffer.end_s
        if self.buffer.seen and 1.5 / fs < gap_s < cfg.max_missing_gap_s:
            st.samples_missing += max(int(round(gap_s * fs)) - 1, 0)  # lost blocks
        if t_first > self.buffer.end_s:  # the times increase: all after the end
            keep = good
            ndup = 0
        else:
            t = t0 + np.arange(n) / fs
            keep = good & (t > self.buffer.end_s)
            ndup = ngood - int(_count(keep))
        st.samples_invalid += nbad
        st.samples_duplicate += ndup
        st.samples_rejected += nbad + ndup
        st.samples_processed += n - nbad - ndup
        self._committed = True
        if nbad:
            st.last_problem = (f"{nbad} angle samples NaN/inf or beyond {cfg.angle.max_abs} "
                               "rad")
        if ndup:
            st.last_problem = f"{ndup} angle samples overlap earlier ones: rejected"
        if math.isnan(st.first_stamp_s):
            st.first_stamp_s = t0
        st.last_stamp_s = t_last if not math.isfinite(st.last_stamp_s) else max(
            st.last_stamp_s, t_last)
        events: list[AlarmEvent] = self.faults.input_faults(self.inputs, ANGLE, t0, t_last, "")
        if st.stale:
            st.stale = False
        quiet = not nbad and self.faults.quiet(ANGLE_FAULTS)
        if not quiet:  # else these clears are no-ops
            events += self.faults.set(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "block", False, t0, "")
            events += self.faults.set(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "stale", False, t0,
                                  "angle data back")
            events += self.faults.set(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "invalid", nbad > 0,
                                  t0, f"angle: {st.last_problem}" if nbad else "angle OK")
        # a good sample is a finite raw one (k * x + offset finite needs x finite)
        events += self.faults.flatline(ANGLE, t0, t_last, x if nbad == 0 else x[np.isfinite(x)],
                                 quiet)
        if nbad == 0 and ndup == 0:
            self.buffer.add_block(t0, fs, v)
        else:
            if t is None:
                t = t0 + np.arange(n) / fs
            self.buffer.add(t[keep], v[keep], 1.0 / fs)
        # bounded history: what alignment needs plus angle_keep_s (an axial stream lagging
        # more than that is reported as channels drifting apart), but never what queued axial
        # blocks still need (a processing backlog is not a drift), up to max_latency_s more
        keep_s = max(cfg.angle_keep_s, 2 * cfg.channel_skew_s)
        cut = self.buffer.end_s - keep_s
        if pending - cfg.channel_skew_s < cut:
            cut = max(pending - cfg.channel_skew_s,
                      self.buffer.end_s - keep_s - 2.0 * cfg.max_latency_s)
        self.buffer.prune(cut)
        # an angle stream without any axial one: the seal is not watched
        ax = self.inputs.stats[AXIAL]
        if ax.samples_received == 0 and st.last_stamp_s - st.first_stamp_s > cfg.stale_s:
            ax.last_problem = "no axial data while the angle stream flows"
            events += self.faults.set(AlarmKind.SENSOR_FAULT, DANGER, AXIAL, "missing", True,
                                  st.last_stamp_s, f"axial: {ax.last_problem}")
        self.events.extend(events)

    def angle_at(self, tt: np.ndarray, key: tuple[float, float] | None,
                 events: list[AlarmEvent]) -> np.ndarray:
        """The angle [rad] at the axial sample times tt [s] (key (t0, fs) when tt is
        t0 + np.arange(n) / fs); a SENSOR_FAULT ALERT on the angle channel (into events)
        when the history does not cover them. Drops the history before them."""
        buf = self.buffer
        t_first, t_last = float(tt[0]), float(tt[-1])
        if not buf.covers(t_first, t_last):
            if buf.seen and buf.start_s > t_first:
                where = (f"angle history starts {buf.start_s - t_first:.3f}"
                         " s after the first of these axial samples")
            else:
                where = (f"angle ends {t_last - buf.end_s:.3f} s before"
                         " the last of these axial samples")
            why = f"angle does not cover the axial samples ({where}): channels drift apart"
            self.inputs.stats[ANGLE].last_problem = why
            events += self.faults.set(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "skew", True,
                                      t_first, f"angle: {why}")
        elif not self.faults.quiet(ANGLE_FAULTS):
            events += self.faults.set(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "skew", False,
                                      t_first, "angle aligned again")
        aa = buf.sample(tt, key)
        buf.prune(t_first - 2 * buf.dt_s)
        return aa
