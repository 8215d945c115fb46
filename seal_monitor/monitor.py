"""The seal monitor: measured probe blocks in, twin outputs, alarm events and diagnostics out.

Pure Python over the physics core and the alarm manager (no rclpy): the ROS node and the
offline bag analyser both feed blocks into a :class:`SealMonitor` and publish what comes out,
so they give the same gap and the same alarms for the same samples.

Input handling (every received sample ends up counted as processed or rejected; samples
that never arrived are counted as missing):

- probe conversion: value_SI = sign * scale * raw + offset, per channel;
- NaN/inf or out-of-range samples are rejected (the twin holds the last good value, alarms
  see no information there) and raise SENSOR_FAULT ALERT; a block with no good sample, a
  flat-lined or stale probe raise SENSOR_FAULT DANGER (the seal is not watched);
- stamps: a block that continues the previous one is processed as is; a short gap is bridged
  (the rotor face taken linearly across it, the missing samples counted); a gap longer than
  ``reinit_gap_s`` or a jump backwards larger than that re-initialises the twin at
  equilibrium; overlapping or duplicated samples are rejected;
- the angle channel is optional and aligned on the axial samples' times by linear
  interpolation; an axial block waits until the angle covers it or the angle lags more than
  ``channel_skew_s``; without angle the twin runs axial-only.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .alarms import (
    AlarmEvent,
    AlarmKind,
    AlarmLevel,
    AlarmManager,
    AlarmSetpoint,
    default_setpoints,
    make_alarm_id,
    monitored_values,
)
from .physics.presets import SealSpec, alarm_setpoints, build_model, load_preset, load_seal_file
from .physics.twin import BlockResult, StreamingTwin

AXIAL = "axial"
ANGLE = "angle"


@dataclass
class ChannelConfig:
    """Probe conversion and plausibility limits of one input channel (SI after conversion)."""

    sign: float = 1.0
    scale: float = 1.0
    offset: float = 0.0
    max_abs: float = 5e-3  # [m] axial / [rad] angle
    flatline_s: float = 1.0  # identical samples for this long = dead probe


@dataclass
class MonitorConfig:
    """Settings of one seal monitor (SI units; times are measurement time)."""

    seal_id: str = "seal"
    use_angle: bool = True
    axial: ChannelConfig = field(default_factory=ChannelConfig)
    angle: ChannelConfig = field(default_factory=lambda: ChannelConfig(max_abs=0.02))
    reinit_gap_s: float = 0.5
    channel_skew_s: float = 0.1
    stale_s: float = 0.5
    max_block_samples: int = 200_000
    gap_tol_m: float = 1e-10


@dataclass
class ChannelStats:
    """Counters of one channel (every received sample is processed or rejected)."""

    blocks: int = 0
    samples_received: int = 0
    samples_processed: int = 0
    samples_rejected: int = 0
    samples_missing: int = 0
    blocks_rejected: int = 0
    last_stamp_s: float = math.nan  # measurement time of the newest sample received
    first_stamp_s: float = math.nan
    sample_rate_hz: float = math.nan
    rate_changes: int = 0
    last_problem: str = ""
    stale: bool = False
    flatlined: bool = False

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class MonitorOutput:
    """What one processed axial block produced."""

    stamp_s: float  # measurement time of the block's first sample
    frame_id: str
    sample_rate_hz: float
    result: BlockResult | None  # None when no sample could be processed
    gap_m: np.ndarray  # per input sample; NaN where nothing could be predicted
    liftoff_m: np.ndarray
    samples_in: int
    samples_rejected: int
    angle_used: bool
    events: list[AlarmEvent]
    notes: list[str]
    processing_s: float  # wall-clock processing time of the block [s]

    @property
    def gap_min_m(self) -> float:
        g = self.gap_m[np.isfinite(self.gap_m)]
        return float(g.min()) if g.size else math.nan

    @property
    def gap_max_m(self) -> float:
        g = self.gap_m[np.isfinite(self.gap_m)]
        return float(g.max()) if g.size else math.nan

    @property
    def gap_mean_m(self) -> float:
        g = self.gap_m[np.isfinite(self.gap_m)]
        return float(g.mean()) if g.size else math.nan


def load_spec(preset: str = "", seal_file: str = "") -> SealSpec:
    """A seal spec from a preset name or a seal file (exactly one of them)."""
    if bool(preset) == bool(seal_file):
        raise ValueError("give exactly one of preset or seal_file")
    return load_preset(preset) if preset else load_seal_file(seal_file)


def setpoints_for(spec: SealSpec) -> dict[str, AlarmSetpoint]:
    """Default alarm setpoints for this seal type with the preset's overrides applied."""
    contact = spec.model_type == "contact_single"
    rotor = spec.model_type == "three_mass"
    sps = default_setpoints(contact_seal=contact, rotor_ring=rotor)
    for kind_name, levels in alarm_setpoints(spec).items():
        if not isinstance(levels, dict):
            continue
        for level_name, value in levels.items():
            aid = make_alarm_id(AlarmKind[kind_name], AlarmLevel[level_name])
            if aid in sps:
                sp = sps[aid]
                d = sp.to_dict()
                d["setpoint"] = float(value)
                if kind_name in ("ROTOR_RING_SEPARATION", "STATOR_RING_SEPARATION"):
                    frac = sp.deadband / sp.setpoint if sp.setpoint else 0.0
                    d["deadband"] = frac * float(value)
                sps[aid] = AlarmSetpoint.from_dict(d)
    return sps


class _AngleBuffer:
    """Recent angle samples (time, value) for interpolation at axial sample times."""

    def __init__(self) -> None:
        self.blocks: deque[tuple[np.ndarray, np.ndarray]] = deque()
        self.end_s = -math.inf
        self.last_value = 0.0
        self.seen = False

    def add(self, t: np.ndarray, v: np.ndarray) -> None:
        if t.size == 0:
            return
        self.blocks.append((t, v))
        self.end_s = max(self.end_s, float(t[-1]))
        self.last_value = float(v[-1])
        self.seen = True

    def prune(self, before_s: float) -> None:
        while len(self.blocks) > 1 and self.blocks[1][0][0] <= before_s:
            self.blocks.popleft()

    def sample(self, t: np.ndarray) -> np.ndarray:
        if not self.blocks:
            return np.full(t.shape, self.last_value)
        tt = np.concatenate([b[0] for b in self.blocks])
        vv = np.concatenate([b[1] for b in self.blocks])
        order = np.argsort(tt, kind="stable")
        return np.interp(t, tt[order], vv[order])


class SealMonitor:
    """One seal: twin + input checks + alarms. Feed it with push_axial/push_angle."""

    def __init__(self, spec: SealSpec, config: MonitorConfig | None = None,
                 alarm_manager: AlarmManager | None = None) -> None:
        self.spec = spec
        self.config = config or MonitorConfig()
        cfg = self.config
        self.twin = StreamingTwin(build_model(spec), use_angle=cfg.use_angle,
                                  gap_tol_m=cfg.gap_tol_m)
        self.model_name = f"{spec.name} ({spec.model_type.replace('_', '-')})"
        self.alarms = alarm_manager or AlarmManager(
            cfg.seal_id, setpoints_for(spec),
            channels={AlarmKind.SENSOR_FAULT: [AXIAL, ANGLE]},
        )
        self.stats = {AXIAL: ChannelStats(), ANGLE: ChannelStats()}
        self._angle = _AngleBuffer()
        self._pending: deque[tuple[float, float, np.ndarray, np.ndarray, str]] = deque()
        self._last_t: float | None = None  # time of the last axial sample fed to the twin
        self._last_dt: float | None = None
        self._last_z: float | None = None
        self._newest_axial_end = -math.inf
        self._flat = {AXIAL: (math.nan, math.nan), ANGLE: (math.nan, math.nan)}
        self.reinitialisations = 0
        self.model_faults = 0
        self.wall_processing_s = 0.0
        self.measurement_processed_s = 0.0
        self.last_latency_s = 0.0
        self.notes: deque[str] = deque(maxlen=20)
        self.closing_force_n = self.twin.cc.closing_force_n
        self._orphan_events: list[AlarmEvent] = []

    # ------------------------------------------------------------------ inputs
    @property
    def equilibrium_gap_m(self) -> float:
        return self.twin.equilibrium_gap_m

    @property
    def angle_active(self) -> bool:
        """The twin uses a measured angle (an angle stream is configured and present)."""
        return self.config.use_angle and self._angle.seen and not self.stats[ANGLE].stale

    def _convert(self, ch: str, raw: np.ndarray) -> np.ndarray:
        c = self.config.axial if ch == AXIAL else self.config.angle
        return c.sign * c.scale * raw + c.offset

    def _check_block(self, ch: str, t0_s: float, rate_hz: float, raw: Any
                     ) -> tuple[np.ndarray | None, str]:
        st = self.stats[ch]
        st.blocks += 1
        try:
            x = np.asarray(raw, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            return None, "samples are not numbers"
        st.samples_received += x.size
        if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
            return x, f"sample_rate_hz {rate_hz!r} is not finite and > 0"
        if not math.isfinite(t0_s):
            return x, "stamp is not finite"
        if x.size == 0:
            return x, "empty block"
        if x.size > self.config.max_block_samples:
            return x, (f"block of {x.size} samples exceeds max_block_samples "
                       f"{self.config.max_block_samples}")
        if math.isfinite(st.sample_rate_hz) and abs(rate_hz - st.sample_rate_hz) > (
                1e-6 * st.sample_rate_hz):
            st.rate_changes += 1
            self.notes.append(f"{ch}: sample rate changed {st.sample_rate_hz:g} -> "
                              f"{rate_hz:g} Hz")
        st.sample_rate_hz = float(rate_hz)
        return x, ""

    def _reject_block(self, ch: str, n: int, t_s: float, why: str) -> list[AlarmEvent]:
        st = self.stats[ch]
        st.samples_rejected += n
        st.blocks_rejected += 1
        st.last_problem = why
        self.notes.append(f"{ch}: block rejected: {why}")
        return self.alarms.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.ALERT, True,
                                     self._fault_time(t_s), f"{ch}: {why}", channel=ch)

    def _fault_time(self, t_s: float) -> float:
        if math.isfinite(t_s):
            return t_s
        return self._last_t if self._last_t is not None else 0.0

    def push_angle(self, t0_s: float, sample_rate_hz: float, samples: Any) -> list[MonitorOutput]:
        """An angle block [rad, before conversion]; returns axial outputs it released."""
        events: list[AlarmEvent] = []
        if not self.config.use_angle:
            x = np.asarray(samples, dtype=float).ravel()
            self.stats[ANGLE].samples_received += x.size
            self.stats[ANGLE].samples_rejected += x.size
            self.stats[ANGLE].last_problem = "angle input disabled (use_angle false)"
            return []
        x, why = self._check_block(ANGLE, t0_s, sample_rate_hz, samples)
        if why:
            events += self._reject_block(ANGLE, 0 if x is None else x.size, t0_s, why)
            return self._release(events)
        v = self._convert(ANGLE, x)
        t = t0_s + np.arange(v.size) / sample_rate_hz
        good = np.isfinite(v) & (np.abs(v) <= self.config.angle.max_abs)
        st = self.stats[ANGLE]
        if not np.all(good):
            nb = int((~good).sum())
            st.samples_rejected += nb
            st.last_problem = f"{nb} angle samples NaN/inf or beyond {self.config.angle.max_abs}"
            events += self.alarms.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.ALERT, True,
                                            float(t[0]), st.last_problem, channel=ANGLE)
        # stamps must increase: drop samples at or before what we have
        keep = good & (t > self._angle.end_s)
        dup = int((good & ~keep).sum())
        if dup:
            st.samples_rejected += dup
            st.last_problem = f"{dup} angle samples overlap earlier ones"
        st.samples_processed += int(keep.sum())
        if math.isnan(st.first_stamp_s):
            st.first_stamp_s = float(t[0])
        st.last_stamp_s = max(st.last_stamp_s, float(t[-1])) if math.isfinite(
            st.last_stamp_s) else float(t[-1])
        if st.stale:
            st.stale = False
            events += self.alarms.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.ALERT, False,
                                            float(t[0]), "angle data back", channel=ANGLE)
        if np.all(good) and not dup and not st.stale:
            events += self.alarms.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.ALERT, False,
                                            float(t[0]), "angle OK", channel=ANGLE)
        self._angle.add(t[keep], v[keep])
        return self._release(events)

    def push_axial(self, t0_s: float, sample_rate_hz: float, samples: Any,
                   frame_id: str = "") -> list[MonitorOutput]:
        """An axial displacement block [m, before conversion] stamped at its first sample."""
        x, why = self._check_block(AXIAL, t0_s, sample_rate_hz, samples)
        if why:
            ev = self._reject_block(AXIAL, 0 if x is None else x.size, t0_s, why)
            n = 0 if x is None else x.size
            out = MonitorOutput(float(t0_s) if math.isfinite(t0_s) else math.nan, frame_id,
                                float(sample_rate_hz) if isinstance(sample_rate_hz, (int, float))
                                else math.nan, None, np.full(n, math.nan),
                                np.full(n, math.nan), n, n, False, ev, [why], 0.0)
            return self._release([]) + [out]
        z = self._convert(AXIAL, x)
        end = t0_s + (z.size - 1) / sample_rate_hz
        self._newest_axial_end = max(self._newest_axial_end, end)
        self._pending.append((float(t0_s), float(sample_rate_hz), z, x, frame_id))
        return self._release([])

    def flush(self) -> list[MonitorOutput]:
        """Process every pending axial block now (end of a bag)."""
        outs: list[MonitorOutput] = []
        while self._pending:
            outs.append(self._process(*self._pending.popleft(), []))
        return outs

    def _release(self, events: list[AlarmEvent]) -> list[MonitorOutput]:
        outs: list[MonitorOutput] = []
        while self._pending:
            t0, fs, z, raw, fid = self._pending[0]
            end = t0 + (z.size - 1) / fs
            covered = (not self.config.use_angle or self._angle.end_s >= end
                       or self._newest_axial_end - end > self.config.channel_skew_s)
            if not covered:
                break
            self._pending.popleft()
            outs.append(self._process(t0, fs, z, raw, fid, events))
            events = []
        if events:
            if outs:
                outs[0].events[:0] = events
            else:
                self._orphan_events.extend(events)
        return outs

    def take_events(self) -> list[AlarmEvent]:
        """Events produced outside a processed block (angle faults, ticks)."""
        ev = list(self._orphan_events)
        self._orphan_events.clear()
        return ev

    # ------------------------------------------------------------------ processing
    def _reinit(self, z0: float, a0: float, t_s: float, why: str) -> list[AlarmEvent]:
        self.twin.reset(z0, a0)
        self.reinitialisations += 1
        self.notes.append(f"twin re-initialised at t={t_s:.6f} s: {why}")
        self.alarms.reset_time(t_s)
        return self.alarms.set_state(AlarmKind.MODEL_FAULT, AlarmLevel.ALERT, True, t_s,
                                     f"twin re-initialised: {why}")

    def _process(self, t0: float, fs: float, z: np.ndarray, raw: np.ndarray, frame_id: str,
                 events: list[AlarmEvent]) -> MonitorOutput:
        wall0 = time.perf_counter()
        events = list(events) + self.take_events()
        self._orphan_events = []
        cfg = self.config
        st = self.stats[AXIAL]
        notes: list[str] = []
        n = z.size
        dt = 1.0 / fs
        t = t0 + np.arange(n) * dt
        valid = np.isfinite(z) & (np.abs(z) <= cfg.axial.max_abs)
        keep = np.ones(n, bool)
        # stamps against the previous block
        bridge_t = bridge_z = None
        if self._last_t is not None:
            expected = self._last_t + (self._last_dt or dt)
            delta = t0 - expected
            if delta < -0.5 * dt:
                if t0 < self._last_t - cfg.reinit_gap_s:
                    a0 = self._angle.sample(t[:1])[0] if self.angle_active else 0.0
                    zi = z[valid][0] if valid.any() else 0.0
                    events += self._reinit(zi, a0, float(t0), f"stamp jumped back "
                                           f"{self._last_t - t0:.3f} s")
                    notes.append("backward jump: re-initialised")
                    self._last_t = None
                else:
                    keep = t > self._last_t + 0.5 * dt
                    nd = int((~keep).sum())
                    notes.append(f"{nd} samples overlap or duplicate earlier ones: rejected")
                    st.last_problem = notes[-1]
            elif delta > 0.5 * dt:
                n_miss = int(round(delta / dt))
                st.samples_missing += n_miss
                if delta >= cfg.reinit_gap_s:
                    a0 = self._angle.sample(t[:1])[0] if self.angle_active else 0.0
                    zi = z[valid][0] if valid.any() else 0.0
                    events += self._reinit(zi, a0, float(t0), f"gap of {delta:.3f} s in data")
                    notes.append(f"gap of {delta:.3f} s ({n_miss} samples): re-initialised")
                    self._last_t = None
                else:
                    notes.append(f"gap of {delta * 1e3:.1f} ms ({n_miss} samples missing): "
                                 "bridged")
                    first = z[valid][0] if valid.any() else (self._last_z or 0.0)
                    bridge_t = self._last_t + np.arange(1, n_miss + 1) * (
                        (t0 - self._last_t) / (n_miss + 1))
                    bridge_z = np.interp(bridge_t, [self._last_t, t0], [self._last_z, first])
        use = keep & valid
        rejected = int((~use).sum())
        st.samples_rejected += rejected
        st.samples_processed += n - rejected
        if math.isnan(st.first_stamp_s):
            st.first_stamp_s = float(t0)
        st.last_stamp_s = float(t[-1]) if not math.isfinite(st.last_stamp_s) else max(
            st.last_stamp_s, float(t[-1]))
        st.stale = False
        if int((keep & ~valid).sum()):
            nb = int((keep & ~valid).sum())
            st.last_problem = f"{nb} samples NaN/inf or beyond {cfg.axial.max_abs} m"
            notes.append(st.last_problem)
        gap = np.full(n, math.nan)
        lift = np.full(n, math.nan)
        res: BlockResult | None = None
        idx = np.nonzero(keep)[0]
        if idx.size and (use.any() or self._last_z is not None):
            # hold the last good value over rejected samples (no information, not zero)
            zz = z[idx].copy()
            bad = ~valid[idx]
            if bad.any():
                last = self._last_z if self._last_z is not None else zz[~bad][0]
                for i in range(zz.size):
                    if bad[i]:
                        zz[i] = last
                    else:
                        last = zz[i]
            tt = t[idx]
            if idx.size != n or (idx.size > 1 and np.any(np.diff(idx) != 1)):
                pass  # kept samples are a contiguous tail (overlap only cuts the head)
            aa = self._angle.sample(tt) if self.angle_active else None
            if bridge_z is not None:
                ab = self._angle.sample(bridge_t) if self.angle_active else None
                r0 = self.twin.advance(float(bridge_t[0]), 1.0 / (bridge_t[1] - bridge_t[0])
                                       if bridge_t.size > 1 else fs, bridge_z, ab)
                if not r0.ok:
                    events += self._model_fault(float(bridge_t[0]), bridge_z[0], r0)
            res, ev = self._advance(float(tt[0]), fs, zz, aa)
            events += ev
            gap[idx] = res.gap_m
            lift[idx] = res.rotor_ring_liftoff_m
            gap[idx[bad]] = math.nan
            lift[idx[bad]] = math.nan
            self._last_t = float(tt[-1])
            self._last_dt = dt
            self._last_z = float(zz[-1])
            # alarms: NaN where the input was not good
            vals = monitored_values(
                gap_min_m=np.where(bad, np.nan, res.gap_m),
                gap_equilibrium_m=self.twin.equilibrium_gap_m,
                gap_axial_m=np.where(bad, np.nan, res.gap_axial_m),
                contact_force_n=np.where(bad, np.nan, res.contact_force_n),
                closing_force_n=self.closing_force_n,
                rotor_ring_liftoff_m=np.where(bad, np.nan, res.rotor_ring_liftoff_m)
                if self.spec.model_type == "three_mass" else None,
                stator_separation_m=np.where(bad, np.nan, res.stator_separation_m)
                if self.spec.model_type == "contact_single" else None,
            )
            events += self.alarms.update(tt, vals)
            self.measurement_processed_s += idx.size * dt
        # sensor state of the axial channel
        events += self._sensor_state(t, valid & keep, raw, use.any())
        if not (use.all()):
            self.notes.extend(notes)
        wall = time.perf_counter() - wall0
        self.wall_processing_s += wall
        self.last_latency_s = wall
        return MonitorOutput(float(t0), frame_id, float(fs), res, gap, lift, n, rejected,
                             self.angle_active, events, notes, wall)

    def _advance(self, t0: float, fs: float, z: np.ndarray, a: np.ndarray | None
                 ) -> tuple[BlockResult, list[AlarmEvent]]:
        events: list[AlarmEvent] = []
        res = self.twin.advance(t0, fs, z, a)
        if res.ok:
            if self.alarms_state_active(AlarmKind.MODEL_FAULT, AlarmLevel.DANGER):
                events += self.alarms.set_state(AlarmKind.MODEL_FAULT, AlarmLevel.DANGER,
                                                False, t0, "twin advancing again")
            return res, events
        # the engine could not advance: MODEL_FAULT, re-initialise, finish the block
        k = res.samples_done
        events += self._model_fault(t0 + k / fs, float(z[k]), res)
        if k + 1 < z.size:
            rest = self.twin.advance(t0 + (k + 1) / fs, fs, z[k + 1:],
                                     None if a is None else a[k + 1:])
            for name in ("gap_m", "gap_axial_m", "rotor_ring_liftoff_m", "stator_separation_m",
                         "contact_force_n", "face_contact"):
                arr = getattr(res, name)
                arr[k + 1:] = getattr(rest, name)
                arr[k] = np.nan if arr.dtype.kind == "f" else False
        return res, events

    def _model_fault(self, t_s: float, z0: float, res: BlockResult) -> list[AlarmEvent]:
        self.model_faults += 1
        why = f"engine status {res.status} after {res.samples_done} samples"
        ev = self.alarms.set_state(AlarmKind.MODEL_FAULT, AlarmLevel.DANGER, True, t_s,
                                   f"twin could not advance ({why})")
        self.twin.reset(z0, 0.0)
        self.reinitialisations += 1
        self.notes.append(f"model fault at t={t_s:.6f} s: {why}; re-initialised")
        return ev

    def alarms_state_active(self, kind: AlarmKind, level: AlarmLevel, channel: str = "") -> bool:
        aid = make_alarm_id(kind, level) + (f".{channel}" if channel else "")
        for rec in self.alarms.standing().alarms:
            if rec.alarm_id == aid and rec.active:
                return True
        return False

    def _sensor_state(self, t: np.ndarray, good: np.ndarray, raw: np.ndarray, any_good: bool
                      ) -> list[AlarmEvent]:
        cfg = self.config
        ev: list[AlarmEvent] = []
        t0 = float(t[0])
        degraded = not bool(good.all())
        ev += self.alarms.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.ALERT, degraded, t0,
                                    "axial: samples rejected" if degraded else "axial OK",
                                    channel=AXIAL)
        # flat line: identical raw samples for flatline_s
        fin = raw[np.isfinite(raw)]
        start, val = self._flat[AXIAL]
        if fin.size:
            if fin.size and np.all(fin == fin[0]) and (math.isnan(val) or fin[0] == val):
                if math.isnan(start):
                    start = t0
                val = float(fin[0])
            else:
                start, val = math.nan, float(fin[-1])
                # the tail of this block may start a new flat run
            self._flat[AXIAL] = (start, val)
        flat = (not math.isnan(start)) and float(t[-1]) - start >= cfg.axial.flatline_s
        st = self.stats[AXIAL]
        if flat != st.flatlined:
            st.flatlined = flat
            if flat:
                st.last_problem = f"flat-lined for {float(t[-1]) - start:.2f} s"
        dead = flat or not any_good
        why = st.last_problem if dead else "axial OK"
        ev += self.alarms.set_state(AlarmKind.SENSOR_FAULT, AlarmLevel.DANGER, dead, t0,
                                    f"axial: {why}", channel=AXIAL)
        return ev

    def tick(self, now_s: float) -> list[AlarmEvent]:
        """Advance the clock (node timer, measurement or sim time): staleness, shelving."""
        ev: list[AlarmEvent] = self.take_events()
        cfg = self.config
        for ch in (AXIAL, ANGLE):
            st = self.stats[ch]
            if ch == ANGLE and not (cfg.use_angle and self._angle.seen):
                continue
            last = st.last_stamp_s
            if not math.isfinite(last):
                continue
            stale = now_s - last > cfg.stale_s
            if stale and not st.stale:
                st.stale = True
                st.last_problem = f"no data for {now_s - last:.2f} s"
                level = AlarmLevel.DANGER if ch == AXIAL else AlarmLevel.ALERT
                ev += self.alarms.set_state(AlarmKind.SENSOR_FAULT, level, True, now_s,
                                            f"{ch}: stale, {st.last_problem}", channel=ch)
        if math.isfinite(now_s):
            ev += self.alarms.tick(now_s)
        return ev

    def recover_if_stale_cleared(self) -> None:  # pragma: no cover - kept for API symmetry
        return None

    # ------------------------------------------------------------------ reporting
    def diagnostics(self) -> dict[str, dict[str, Any]]:
        """Plain key/value diagnostics per channel and for the twin."""
        out: dict[str, dict[str, Any]] = {}
        for ch, st in self.stats.items():
            d = st.as_dict()
            d["accounted"] = st.samples_processed + st.samples_rejected == st.samples_received
            out[ch] = d
        tw = self.twin
        rtf = (self.measurement_processed_s / self.wall_processing_s
               if self.wall_processing_s > 0 else math.nan)
        out["twin"] = {
            "model": self.model_name,
            "mode": "axial+angle" if self.angle_active else "axial-only",
            "equilibrium_gap_m": tw.equilibrium_gap_m,
            "reinitialisations": self.reinitialisations,
            "model_faults": self.model_faults,
            "steps": int(tw.stats[0]),
            "rejected_steps": int(tw.stats[1]),
            "events": int(tw.stats[2]),
            "real_time_factor": rtf,
            "processing_latency_s": self.last_latency_s,
            "pending_blocks": len(self._pending),
        }
        return out
