"""The seal monitor: measured probe blocks in, twin outputs, alarm events and diagnostics out.

Pure Python over the physics core and the alarm manager (no rclpy): the ROS node and the
offline bag analyser both feed blocks into a :class:`SealMonitor` and publish what comes out,
so they give the same gap and the same alarms for the same samples.

Accounting (per channel): every received sample is, at any time, in exactly one of
``samples_processed`` (it passed the checks and the twin predicted a finite gap for it),
``samples_rejected`` (with a sub-count per reason: invalid, duplicate, block_rejected, shed,
model_fault, disabled) or ``samples_queued`` (arrived, not yet processed). Samples that never
arrived (gaps in the stamps) are counted in ``samples_missing``.

Input handling:

- probe conversion: value_SI = sign * scale * raw + offset, per channel;
- whole-block checks: sample rate finite and > 0, stamp finite, block not empty and not larger
  than ``max_block_samples``; a failed check rejects the block (SENSOR_FAULT ALERT);
- NaN/inf or out-of-range samples are rejected (the twin holds the last good value, alarms see
  no information there) and raise SENSOR_FAULT ALERT; a block with no good sample, a flat-lined
  or stale probe raise SENSOR_FAULT DANGER (the seal is not watched);
- stamps: a block that continues the previous one is processed as is; a short gap is bridged
  (the rotor face taken linearly across it, the missing samples counted); a gap longer than
  ``reinit_gap_s`` or a jump backwards larger than that re-initialises the twin at
  equilibrium (MODEL_FAULT ALERT "twin re-initialised"); overlapping, duplicated or late
  samples are rejected (a stream that keeps sending only old samples for longer than
  ``reinit_gap_s`` is taken as a jump back);
- the angle channel is optional and aligned on the axial samples' times by linear
  interpolation; an axial block waits until the angle covers it or the angle lags more than
  ``channel_skew_s``; an angle that does not cover the axial samples raises SENSOR_FAULT
  ALERT on the angle channel; without angle the twin runs axial-only; an angle stream without
  any axial one raises SENSOR_FAULT DANGER on the axial channel after ``stale_s``;
- the engine failing (status not OK, a non-finite state or output, an exception): MODEL_FAULT
  DANGER, the sample counted rejected, the twin re-initialised at the next sample;
- long blocks are processed in chunks of ``chunk_samples`` (the result does not depend on
  it), so a caller that processes with a time budget (:meth:`SealMonitor.process`) can keep
  its event loop responsive; queued blocks that waited longer than ``max_latency_s`` (wall
  clock) are shed (:meth:`SealMonitor.shed_stale_backlog`): counted, and the twin
  re-initialised after them.

Time: every event carries measurement time (the samples' stamps). :meth:`SealMonitor.tick`
takes measurement time too; a live caller passes its clock as ``clock_s`` so staleness is
judged on its own clock and mapped onto measurement time (last stamp + time since arrival).

The work is shared by collaborators, each in its own module: :mod:`.inputs` (per-channel
checks and counts), :mod:`.align` (the angle channel), :mod:`.queue` (the block queue, load
shedding, chunk sizing), :mod:`.timeline` (the measurement time base, the clock mapping,
staleness), :mod:`.faults` (the reasons of SENSOR_FAULT / MODEL_FAULT), :mod:`.advance` (the
twin and its failures), :mod:`.results` (the outputs). :class:`SealMonitor` is their facade;
it alone reads the wall clock.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np

from ..physics.presets import SealSpec, build_model
from .advance import TwinDriver
from .alarms import AlarmEvent, AlarmKind, AlarmManager
from .align import AngleAlignment, _AngleBuffer
from .config import ChannelConfig, MonitorConfig
from .faults import ALERT, DANGER, Faults
from .inputs import (
    ANGLE,
    AXIAL,
    CHANNELS,
    MAX_STAMP_S,
    ChannelStats,
    InputChecks,
    as_samples,
    is_time,
)
from .predict import Predictor
from .queue import MIN_CHUNK, BlockQueue, _Queued
from .results import MonitorOutput, OutputStats, concat_results, twin_diagnostics
from .specs import load_spec, setpoints_for
from .stream import BlockResult, StreamingTwin
from .timeline import Timeline

__all__ = [
    "ANGLE", "AXIAL", "CHANNELS", "MIN_CHUNK", "ChannelConfig", "ChannelStats", "MonitorConfig",
    "MonitorOutput", "SealMonitor", "concat_results", "load_spec", "setpoints_for",
    "AngleAlignment", "BlockQueue", "Faults", "InputChecks", "TwinDriver", "_AngleBuffer",
]

_count = np.count_nonzero
_SF, _MF = AlarmKind.SENSOR_FAULT, AlarmKind.MODEL_FAULT


def _part(part: str, name: str, doc: str) -> property:
    """A read-only attribute of the facade kept by one of its collaborators."""
    return property(lambda self: getattr(getattr(self, part), name), doc=doc)


class SealMonitor:
    """One seal: twin + input checks + alarms. Feed it with push_axial/push_angle.

    ``push_axial``/``push_angle`` process at once and return the outputs released (the
    offline way); with ``defer=True`` they only queue, and :meth:`process` works the queue
    with a wall-clock budget (the live node's way). Either way the outputs, one per axial
    input block and in input order, are the same.
    """

    def __init__(self, spec: SealSpec, config: MonitorConfig | None = None,
                 alarm_manager: AlarmManager | None = None) -> None:
        self.spec = spec
        self.config = cfg = config or MonitorConfig()
        twin = StreamingTwin(build_model(spec), use_angle=cfg.use_angle,
                             gap_tol_m=cfg.gap_tol_m)
        self.model_name = f"{spec.name} ({spec.model_type.replace('_', '-')})"
        self.alarms = alarm_manager or AlarmManager(
            cfg.seal_id, setpoints_for(spec),
            channels={AlarmKind.SENSOR_FAULT: [AXIAL, ANGLE]},
        )
        self.notes: deque[str] = deque(maxlen=20)
        self._orphan_events: list[AlarmEvent] = []
        self.inputs = InputChecks(cfg, self.notes)
        self.stats = self.inputs.stats
        self.timeline = Timeline(cfg)
        self.faults = Faults(cfg, self.alarms, self.stats, self._fault_time)
        self.align = AngleAlignment(cfg, self.inputs, self.faults, self._orphan_events)
        self.queue = BlockQueue(cfg)
        self.driver = TwinDriver(twin, self.faults, self.notes)
        self.out_stats = OutputStats()
        self.internal_errors = 0
        self.wall_processing_s = 0.0
        self.closing_force_n = twin.cc.closing_force_n
        self.predictor = Predictor(self.timeline, self.align, self.driver, self.faults,
                                   self.alarms, self.notes, spec.model_type,
                                   self.closing_force_n)
        #: test hook: measurement times [s] at which the twin state is corrupted (NaN) so the
        #: engine fails there (fault-injection tests of MODEL_FAULT handling)
        self.inject_model_fault_at_s: list[float] = []

    twin = _part("driver", "twin", "The streaming twin.")
    reinitialisations = _part("driver", "reinitialisations", "Re-initialisations so far.")
    last_reinit_reason = _part("driver", "last_reinit_reason", "Why the last one was.")
    model_faults = _part("driver", "model_faults", "Engine failures so far.")
    blocks_shed = _part("queue", "blocks_shed", "Blocks dropped by load shedding so far.")
    last_latency_s = _part("out_stats", "last_latency_s", "Last block's latency [s].")
    measurement_processed_s = _part("predictor", "measurement_processed_s",
                                    "Measurement time processed [s].")
    max_latency_s = _part("out_stats", "max_latency_s", "Largest latency in the window [s].")
    _queue = _part("queue", "items", "The queued axial blocks (in input order).")
    _angle = _part("align", "buffer", "The angle history.")

    def warm_up(self) -> None:
        """Run the engine once on a throwaway twin, so its compiled code is loaded (or
        compiled) now rather than in the first block's processing."""
        try:
            tw = StreamingTwin(self.twin.cc, use_angle=self.config.use_angle,
                               gap_tol_m=self.config.gap_tol_m)
            tw.advance(0.0, 20000.0, np.zeros(4), np.zeros(4) if self.config.use_angle
                       else None)
        except Exception as exc:  # the real blocks will say it again
            self.notes.append(f"engine warm-up failed: {exc!r}")

    @property
    def equilibrium_gap_m(self) -> float:
        """The twin's equilibrium gap [m]."""
        return self.twin.equilibrium_gap_m

    @property
    def contact_gap_m(self) -> float:
        """Gap at which asperity contact of the faces sets in [m] (0 for a contact seal)."""
        return self.twin.cc.contact_gap_m

    @property
    def angle_active(self) -> bool:
        """The twin uses a measured angle (an angle stream is configured and present)."""
        return self.align.active

    @property
    def queued_blocks(self) -> int:
        """Axial blocks queued (not output yet)."""
        return len(self.queue.items)

    def backlog_age_s(self, wall_now: float | None = None) -> float:
        """Wall-clock age [s] of the oldest queued block not started, waiting or not."""
        now = time.monotonic() if wall_now is None else wall_now
        return self.queue.backlog_age_s(now)

    def note_source(self, channel: str, source: str) -> None:
        """The publisher (e.g. a GID as text) of the next block of ``channel``."""
        self.inputs.note_source(channel, source)

    def note_sequence(self, channel: str, seq: int) -> None:
        """The publication sequence number (DDS message info) of the next block."""
        self.inputs.note_sequence(channel, seq)

    def measurement_now(self, clock_s: float) -> float:
        """Estimate of the current measurement time [s] at the caller's clock ``clock_s``
        (see :meth:`Timeline.measurement_now`)."""
        return self.timeline.measurement_now(clock_s, self.stats, self.alarms.now_s)

    def fault_reasons(self) -> dict[str, list[str]]:
        """The reasons standing behind each state alarm condition (for diagnostics)."""
        return self.faults.reasons()

    def _fault_time(self, t_s: float) -> float:
        return self.timeline.fault_time(t_s, self.alarms.now_s)

    def _covered(self, t_end: float, q: _Queued | None = None) -> bool:
        tl = self.timeline
        return self.align.covered(t_end, tl.newest_axial_end, tl.meas_hint,
                                  -math.inf if q is None else q.angle_end0)

    # ------------------------------------------------------------------ inputs
    def push_angle(self, t0_s: float, sample_rate_hz: float, samples: Any, *,
                   clock_s: float | None = None, defer: bool = False) -> list[MonitorOutput]:
        """An angle block [rad, before conversion] stamped at its first sample [s];
        returns the axial outputs it released (none with ``defer``)."""
        try:
            self.align.push(t0_s, sample_rate_hz, samples, clock_s,
                            self.queue.oldest_pending_s())
        except Exception as exc:  # never let bad input kill the caller
            self._internal_error("push_angle", exc)
        return [] if defer else self.process()

    def push_axial(self, t0_s: float, sample_rate_hz: float, samples: Any,
                   frame_id: str = "", *, clock_s: float | None = None,
                   defer: bool = False) -> list[MonitorOutput]:
        """An axial displacement block [m, before conversion] stamped at its first sample
        [s]. Returns the outputs released (none with ``defer``: call :meth:`process`)."""
        try:
            self._push_axial(t0_s, sample_rate_hz, samples, frame_id, clock_s)
        except Exception as exc:  # never let bad input kill the caller
            self._internal_error("push_axial", exc)
        return [] if defer else self.process()

    def _push_axial(self, t0_s: Any, fs: Any, samples: Any, frame_id: str,
                    clock_s: float | None) -> None:
        x, n = as_samples(samples)
        st = self.stats[AXIAL]
        inputs = self.inputs
        why = inputs.block_problem(t0_s, fs, x, n)
        t0 = float(t0_s) if is_time(t0_s) else math.nan
        rate = float(fs) if is_time(fs) else math.nan
        wall = time.monotonic()
        if not why:
            why = inputs.stamp_problem(AXIAL, t0, rate, n, clock_s)
        if why:
            q = _Queued(t0 if t0 < MAX_STAMP_S else math.nan, rate, np.zeros(0), np.zeros(0),
                        str(frame_id), n, wall, reject=why)
            q.fault_t = math.nan if inputs.stamp_untrusted(why) else t0
            inputs.arrival(AXIAL, t0_s, n, clock_s, rates=False)
            st.samples_queued += n
            self.queue.items.append(q)
            return
        assert x is not None
        z, valid = inputs.convert_valid(AXIAL, x)
        q = _Queued(t0, rate, x, z, str(frame_id), n, wall)
        q.valid = valid
        q.angle_end0 = self.align.buffer.end_s
        inputs.rate_seen(AXIAL, rate)
        inputs.arrival(AXIAL, t0_s, n, clock_s, fs=rate)
        self._orphan_events.extend(self.faults.input_faults(inputs, AXIAL, t0, q.end_s,
                                                            str(frame_id)))
        st.samples_queued += n
        # data is back: the stale fault (and st.stale) clears when it is processed
        self.timeline.newest_axial_end = max(self.timeline.newest_axial_end, q.end_s)
        self.queue.insert(q)

    # ------------------------------------------------------------------ processing
    def flush(self) -> list[MonitorOutput]:
        """Process every queued axial block now, without waiting for angle (end of a bag)."""
        return self.process(force=True)

    def process(self, max_wall_s: float | None = None, force: bool = False
                ) -> list[MonitorOutput]:
        """Work the queue: process the axial chunks whose angle is there (or that waited
        long enough), for at most ``max_wall_s`` [s] of wall time (None: no limit). Returns
        the outputs of the blocks completed, in input order."""
        items = self.queue.items
        if not items:
            return []
        outs: list[MonitorOutput] = []
        start = time.perf_counter()
        while items:
            q = items[0]
            if q.reject or q.shed:
                items.popleft()
                outs.append(self._finish_rejected(q))
                continue
            left = None
            if max_wall_s is not None and self.queue.proc_rate > 0:
                left = max_wall_s - (time.perf_counter() - start)
            i1 = min(q.pos + self.queue.chunk_size(left), q.n)
            if not force and not self._covered(q.t0 + (i1 - 1) / q.fs, q):
                break
            c0 = time.perf_counter()
            try:
                self._process_chunk(q, q.pos, i1)
            except Exception as exc:  # last line of defence
                self._internal_error("process", exc)
                self.predictor.give_up(q, q.pos, i1, f"internal error: {exc!r}",
                                       self.stats[AXIAL])
            self.queue.measured(i1 - q.pos, time.perf_counter() - c0)
            q.pos = i1
            if q.pos >= q.n:
                items.popleft()
                outs.append(self.out_stats.finished(q, max(time.monotonic() - q.wall_s, 0.0)))
            if max_wall_s is not None and time.perf_counter() - start >= max_wall_s:
                break
        return outs

    def shed_stale_backlog(self, max_age_s: float | None = None,
                           wall_now: float | None = None) -> int:
        """Load shedding: when the oldest queued block waited longer than ``max_age_s`` [s]
        (wall clock; default config.max_latency_s), drop every queued block not started
        that arrived more than a quarter of that ago. Each shed sample is counted (rejected,
        shed); the twin re-initialises after them. Returns the samples shed."""
        limit = self.config.max_latency_s if max_age_s is None else max_age_s
        now = time.monotonic() if wall_now is None else wall_now
        shed = self.queue.shed(limit, now, self._covered)
        if shed:
            st = self.stats[AXIAL]
            st.last_problem = f"load shed: {shed} samples dropped (processing fell behind)"
            self.notes.append(st.last_problem)
        return shed

    def _finish_rejected(self, q: _Queued) -> MonitorOutput:
        st = self.stats[AXIAL]
        n = q.n
        st.samples_queued -= n
        st.samples_rejected += n
        events = self.take_events()
        notes: list[str] = []
        if q.shed:
            st.samples_shed += n
            notes.append(f"load shed: block of {n} samples dropped")
            if math.isfinite(q.end_s):
                self.timeline.skip_shed(q.t0, q.end_s, q.fs, st)
        else:
            st.samples_block_rejected += n
            st.blocks_rejected += 1
            st.last_problem = f"block rejected: {q.reject}"
            notes.append(st.last_problem)
            self.notes.append(f"axial: {st.last_problem}")
            events += self.faults.set(_SF, ALERT, AXIAL, "block", True, q.fault_t,
                                      f"axial: {q.reject}")
        latency = max(time.monotonic() - q.wall_s, 0.0)
        return self.out_stats.rejected(q, events, notes, latency, self.config.max_block_samples)

    def _internal_error(self, where: str, exc: BaseException) -> None:
        self.internal_errors += 1
        self.notes.append(f"internal error in {where}: {exc!r}")
        try:
            self._orphan_events.extend(self.faults.set(
                _MF, DANGER, "", "internal", True, math.nan,
                f"internal error in {where}: {exc!r}"))
        except Exception:  # the alarm itself failed: counted above
            pass

    def take_events(self) -> list[AlarmEvent]:
        """Events produced outside a processed block (angle faults, ticks)."""
        if not self._orphan_events:
            return []
        ev = list(self._orphan_events)
        self._orphan_events.clear()
        return ev

    def _process_chunk(self, q: _Queued, i0: int, i1: int) -> None:
        """Samples i0:i1 of queued block q: time base, re-initialisation, sensor state,
        the twin (with alignment and alarms), then the counts."""
        # Healthy blocks take the short way through here: no mask is built while every
        # sample is kept (keep is None) and valid (bad is None) and the engine did not fail
        # (fault is None); the values are those the masks would give.
        wall0 = time.perf_counter()
        st = self.stats[AXIAL]
        tl = self.timeline
        fs = q.fs
        dt = 1.0 / fs
        if i0 == 0 and i1 == q.n:  # the whole block
            z, raw, valid = q.z, q.raw, q.valid
        else:
            z, raw, valid = q.z[i0:i1], q.raw[i0:i1], q.valid[i0:i1]
        n = z.size
        # q.t0 + (i0 + k) / fs, as the angle times (t0 + k / fs): bitwise equal stamps
        t = np.arange(i0, i0 + n) / fs
        t += q.t0
        events = self.take_events()
        notes: list[str] = []
        n_valid = int(_count(valid))
        c = tl.continuity(t, z, valid, n_valid, dt, notes, st)
        keep = c.keep
        if keep is None:
            kept, use, n_use = n, valid, n_valid
        else:
            kept = int(_count(keep))
            use = keep & valid
            n_use = int(_count(use))
        if kept and not c.jump_back:
            tl.old_run_s = 0.0
        if c.jump_back:
            tl.jump_back(float(t[0]), self.alarms, self.align.buffer, st,
                         self.queue.newest_end_s, self.faults.flat)
            tl.old_run_s = 0.0
        if c.reinit_why:
            self.predictor.reinit_at(c, t, z, use, n_use, events, notes)
        n_bad = kept - n_use  # kept but not valid
        gap = lift = None
        res: BlockResult | None = None
        n_fault = 0
        angle_used = False
        idx = None if keep is None else np.nonzero(keep)[0]
        if kept:  # sensor state first: stamped at its samples, before the alarm update
            if idx is None:
                tk, vk, rk = t, valid, raw
            else:
                tk, vk, rk = t[idx], valid[idx], raw[idx]
            events += self.faults.sensor_state(tk, vk, rk, n_use > 0, notes, n_bad, q.fresh)
        if kept and (n_use or tl.last_z is not None):
            angle_used = self.angle_active
            res, gap, lift, n_fault = self.predictor.predict(
                q, i0, t, tk, vk, z, idx, n, n_bad, c, events, self.inject_model_fault_at_s)
        elif kept:
            tl.last_t = float(t[-1] if idx is None else t[idx[-1]])
            tl.last_dt = dt
        self.inputs.commit_chunk(t, n, n_use - n_fault, kept, idx, c.n_miss, n_bad, n_fault)
        if gap is None:
            gap = np.full(n, math.nan)
            lift = np.full(n, math.nan)
        q.gap.append(gap)
        q.lift.append(lift)
        if res is not None:
            q.results.append(res)
        q.events.extend(events)
        q.notes.extend(notes)
        q.rejected += n - (n_use - n_fault)
        q.angle_used = q.angle_used or angle_used
        if notes and n_use - n_fault < n:
            self.notes.extend(notes)
        wall = time.perf_counter() - wall0
        q.proc_s += wall
        self.wall_processing_s += wall

    # ------------------------------------------------------------------ time
    def tick(self, now_s: float, clock_s: float | None = None) -> list[AlarmEvent]:
        """Advance time (node timer, measurement or sim time): staleness, shelving expiry.

        now_s: current measurement time [s] (offline: the bag's time; live: see
        :meth:`measurement_now`). clock_s: the caller's clock [s] (node clock, sim time
        when use_sim_time); when given, a channel is stale when no block arrived for
        stale_s of that clock, and the fault is stamped last stamp + that time.
        """
        ev: list[AlarmEvent] = self.take_events()
        try:
            ev += self._tick(now_s, clock_s)
        except Exception as exc:  # never let a timer kill the caller
            self._internal_error("tick", exc)
            ev += self.take_events()
        return ev

    def _tick(self, now_s: float, clock_s: float | None) -> list[AlarmEvent]:
        ev: list[AlarmEvent] = []
        tl = self.timeline
        angle_on = self.config.use_angle and self.align.buffer.seen
        for ch, t_est in tl.stale_channels(now_s, clock_s, self.stats, angle_on):
            level = DANGER if ch == AXIAL else ALERT
            for q in self.queue.items if ch == AXIAL else ():
                q.fresh = False  # queued now, so arrived before: no data back
            ev += self.faults.set(_SF, level, ch, "stale", True, t_est,
                                  f"{ch}: stale, {self.stats[ch].last_problem}")
        ev += self.faults.never_fed(now_s, clock_s)
        if is_time(now_s):
            tl.meas_hint = max(tl.meas_hint, float(now_s))
            t = float(now_s)
            if self.queue.has_pending():
                # blocks still queued: the alarms' time is where processing is (they move
                # on with the samples), so an event of a queued block keeps its own stamp;
                # with nothing processed since the (re)initialisation it waits for them
                if tl.last_t is None:
                    return ev
                t = min(t, tl.last_t)
            ev += self.alarms.tick(t)
        return ev

    # ------------------------------------------------------------------ reporting
    def diagnostics(self, reset_window: bool = False) -> dict[str, dict[str, Any]]:
        """Plain key/value diagnostics per channel and for the twin. The window values (gap
        statistics, latency, shed, re-initialisations) cover the time since the last call
        with ``reset_window``."""
        out = self.inputs.diagnostics(reset_window)
        out[ANGLE]["enabled"] = self.config.use_angle
        out[ANGLE]["skew_s"] = (self.timeline.newest_axial_end - self.align.buffer.end_s
                                if self.angle_active else math.nan)
        out["twin"] = twin_diagnostics(self)
        if reset_window:
            self.out_stats.reset_window()
            self.queue.window_shed = 0
            self.driver.window_reinit = 0
        return out

