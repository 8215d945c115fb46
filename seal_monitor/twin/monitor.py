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
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..physics.presets import (
    PresetError,
    SealSpec,
    alarm_setpoints,
    build_model,
    load_preset,
    load_seal_file,
)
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
from .stream import BlockResult, StreamingTwin

AXIAL = "axial"
ANGLE = "angle"
CHANNELS = (AXIAL, ANGLE)
ALERT = AlarmLevel.ALERT
DANGER = AlarmLevel.DANGER
_FLOAT_FIELDS = ("gap_m", "gap_axial_m", "rotor_ring_liftoff_m", "stator_separation_m",
                 "contact_force_n")
_MAX_FAULT_RETRIES = 3  # engine failures tolerated within one chunk before giving it up
# the state alarms (kind, level, channel) behind groups of fault reasons
_AXIAL_FAULTS = ((AlarmKind.SENSOR_FAULT, ALERT, AXIAL), (AlarmKind.SENSOR_FAULT, DANGER, AXIAL))
_ANGLE_FAULTS = ((AlarmKind.SENSOR_FAULT, ALERT, ANGLE),)
_MODEL_FAULTS = ((AlarmKind.MODEL_FAULT, DANGER, ""), (AlarmKind.MODEL_FAULT, ALERT, ""))


@dataclass
class ChannelConfig:
    """Probe conversion and plausibility limits of one input channel (SI after conversion)."""

    sign: float = 1.0
    scale: float = 1.0
    offset: float = 0.0
    max_abs: float = 5e-3  # [m] axial / [rad] angle
    flatline_s: float = 1.0  # identical samples for this long = dead probe [s]
    nominal_rate_hz: float = 0.0  # configured sample rate [Hz]; 0: not checked
    nominal_block_rate_hz: float = 0.0  # configured blocks per second [Hz]; 0: not checked


@dataclass
class MonitorConfig:
    """Settings of one seal monitor (SI units; times are measurement time unless noted)."""

    seal_id: str = "seal"
    use_angle: bool = True
    axial: ChannelConfig = field(default_factory=ChannelConfig)
    angle: ChannelConfig = field(default_factory=lambda: ChannelConfig(max_abs=0.02))
    reinit_gap_s: float = 0.5
    channel_skew_s: float = 0.1
    stale_s: float = 0.5
    max_block_samples: int = 200_000
    gap_tol_m: float = 1e-10
    chunk_samples: int = 2048  # processing granularity (results do not depend on it)
    max_latency_s: float = 2.0  # [s] wall clock: queued longer than this is shed
    max_missing_gap_s: float = 60.0  # longer forward gaps: a time jump, not missing samples
    angle_keep_s: float = 2.0  # [s] angle history kept for alignment beyond what axial needs
    rate_range_hz: tuple[float, float] = (1.0, 1e7)  # plausible sample rates [Hz]


@dataclass
class ChannelStats:
    """Counters of one channel: received = processed + rejected + queued."""

    blocks: int = 0
    blocks_rejected: int = 0
    samples_received: int = 0
    samples_processed: int = 0
    samples_rejected: int = 0
    samples_queued: int = 0
    samples_missing: int = 0
    # reasons of rejection (they sum to samples_rejected)
    samples_invalid: int = 0  # NaN/inf or beyond max_abs
    samples_duplicate: int = 0  # overlap, duplicate or late
    samples_block_rejected: int = 0  # whole block refused (rate, stamp, size)
    samples_shed: int = 0  # load shedding
    samples_model_fault: int = 0  # the engine failed on them
    samples_disabled: int = 0  # channel not in use (use_angle false)
    rate_changes: int = 0
    time_jumps_back: int = 0
    time_jumps_forward: int = 0
    first_stamp_s: float = math.nan
    last_stamp_s: float = math.nan  # newest sample of the current timeline
    sample_rate_hz: float = math.nan  # stamped rate of the last good block
    last_arrival_clock_s: float = math.nan  # caller's clock at the last block's arrival
    arrival_end_s: float = math.nan  # stamp of the last sample of the last block arrived
    age_s: float = math.nan  # time since the last block (caller's clock) at the last tick
    stale: bool = False
    flatlined: bool = False
    last_problem: str = ""

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    def rejected_breakdown(self) -> int:
        return (self.samples_invalid + self.samples_duplicate + self.samples_block_rejected
                + self.samples_shed + self.samples_model_fault + self.samples_disabled)


@dataclass
class MonitorOutput:
    """What one axial input block produced (processed, rejected or shed)."""

    stamp_s: float  # measurement time of the block's first sample
    frame_id: str
    sample_rate_hz: float
    result: BlockResult | None  # the samples fed to the twin; None when none could be
    gap_m: np.ndarray  # per input sample; NaN where nothing could be predicted
    liftoff_m: np.ndarray
    samples_in: int
    samples_rejected: int
    angle_used: bool
    events: list[AlarmEvent]
    notes: list[str]
    processing_s: float  # wall-clock processing time of the block [s]
    latency_s: float = 0.0  # wall clock from arrival to output [s]
    shed: bool = False  # dropped by load shedding (all samples rejected)

    # statistics of the finite gap values: computed once (by the monitor, or at the first
    # use) for this gap_m array, which is not to be changed in place
    def _stats(self) -> tuple[float, float, float]:
        c = self.__dict__.get("_gap_stats")
        if c is None or c[0] is not self.gap_m:
            c = (self.gap_m, *_finite_stats(self.gap_m)[:3])
            self._gap_stats = c
        return c[1:]

    @property
    def gap_min_m(self) -> float:
        return self._stats()[0]

    @property
    def gap_max_m(self) -> float:
        return self._stats()[2]

    @property
    def gap_mean_m(self) -> float:
        return self._stats()[1]


def _finite_stats(x: np.ndarray) -> tuple[float, float, float, int, float]:
    """(min, mean, max, count, sum) of the finite values of x, NaN (count 0) if none: as
    ``g = x[np.isfinite(x)]; g.min(), g.mean(), g.max(), g.size, g.sum()`` give them."""
    x = np.asarray(x)
    if x.ndim == 1 and x.size and x.dtype == np.float64:
        lo, hi = float(_MIN(x)), float(_MAX(x))
        if math.isfinite(lo) and math.isfinite(hi):  # neither NaN (it propagates) nor inf
            s = float(_SUM(x))
            return lo, s / x.size, hi, int(x.size), s  # mean = sum / size, as numpy's
    g = x[np.isfinite(x)]
    if not g.size:
        return math.nan, math.nan, math.nan, 0, 0.0
    return float(g.min()), float(g.mean()), float(g.max()), int(g.size), float(g.sum())


def load_spec(preset: str = "", seal_file: str = "") -> SealSpec:
    """A seal spec from a preset name or a seal file (exactly one of them)."""
    if bool(preset) == bool(seal_file):
        raise ValueError("give exactly one of preset or seal_file")
    return load_preset(preset) if preset else load_seal_file(seal_file)


def setpoints_for(spec: SealSpec) -> dict[str, AlarmSetpoint]:
    """Default alarm setpoints for this seal type with the preset's overrides applied
    (``alarms: {KIND: {LEVEL: setpoint}}``); PresetError naming the key of a bad one."""
    contact = spec.model_type == "contact_single"
    rotor = spec.model_type == "three_mass"
    sps = default_setpoints(contact_seal=contact, rotor_ring=rotor)
    overrides = spec.get("alarms", None)
    overrides = alarm_setpoints(spec) if overrides is None else overrides
    if not isinstance(overrides, dict):
        raise PresetError("alarms", "must be a mapping KIND: {ALERT: x, DANGER: y}",
                          spec.source)
    for kind_name, levels in overrides.items():
        key = f"alarms.{kind_name}"
        if kind_name not in AlarmKind.__members__:
            raise PresetError(key, f"unknown alarm kind (known: "
                              f"{', '.join(AlarmKind.__members__)})", spec.source)
        if not isinstance(levels, dict):
            raise PresetError(key, "must be a mapping {ALERT: x, DANGER: y}", spec.source)
        for level_name, value in levels.items():
            lkey = f"{key}.{level_name}"
            if level_name not in AlarmLevel.__members__:
                raise PresetError(lkey, "unknown level (ALERT or DANGER)", spec.source)
            aid = make_alarm_id(AlarmKind[kind_name], AlarmLevel[level_name])
            if aid not in sps:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise PresetError(lkey, f"must be a number, got {value!r}", spec.source)
            sp = sps[aid]
            d = sp.to_dict()
            d["setpoint"] = float(value)
            if kind_name in ("ROTOR_RING_SEPARATION", "STATOR_RING_SEPARATION"):
                frac = sp.deadband / sp.setpoint if sp.setpoint else 0.0
                d["deadband"] = frac * float(value)
            try:
                sps[aid] = AlarmSetpoint.from_dict(d)
            except ValueError as exc:
                raise PresetError(lkey, str(exc), spec.source) from None
    return sps


def _is_rate(x: Any) -> bool:
    if type(x) is float:
        return math.isfinite(x) and x > 0
    return (isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
            and math.isfinite(float(x)) and float(x) > 0)


def _is_time(x: Any) -> bool:
    if type(x) is float:
        return math.isfinite(x)
    return (isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
            and math.isfinite(float(x)))


_count = np.count_nonzero
# what ndarray.min(), .max() and .sum() reduce with (without their Python wrappers)
_MIN, _MAX, _SUM = np.minimum.reduce, np.maximum.reduce, np.add.reduce


def _all_finite(x: np.ndarray) -> bool:
    return _count(np.isfinite(x)) == x.size


def _lohi_finite(x: np.ndarray, out: list) -> bool:
    """All of x finite, by its extremes (a NaN propagates into them): out[1:] = min, max
    (NaN for no samples)."""
    if not x.size:
        out[1] = out[2] = math.nan
        return True
    out[1], out[2] = float(_MIN(x)), float(_MAX(x))
    return math.isfinite(out[1]) and math.isfinite(out[2])


def _as_samples(raw: Any) -> tuple[np.ndarray | None, int]:
    """Samples as a 1-D float64 array, or None (and a best-effort count) if not numbers."""
    if isinstance(raw, (str, bytes)):
        return None, 0
    try:
        x = np.asarray(raw, dtype=np.float64).ravel()
    except (TypeError, ValueError, OverflowError):
        try:
            n = len(raw)
        except TypeError:
            n = 0
        return None, n
    return x, int(x.size)


def _slice_result(r: BlockResult, a: int, b: int) -> BlockResult:
    return BlockResult(
        t_s=r.t_s[a:b], gap_m=r.gap_m[a:b], gap_axial_m=r.gap_axial_m[a:b],
        rotor_ring_liftoff_m=r.rotor_ring_liftoff_m[a:b],
        stator_separation_m=r.stator_separation_m[a:b], contact_force_n=r.contact_force_n[a:b],
        face_contact=r.face_contact[a:b], ring_z_m=r.ring_z_m[a:b],
        interface_contact=r.interface_contact[a:b], ok=r.ok, status=r.status,
        samples_done=min(r.samples_done, b) - a, steps=r.steps,
        rejected_steps=r.rejected_steps, events=r.events)


def concat_results(results: list[BlockResult]) -> BlockResult | None:
    """One BlockResult of several consecutive ones (None for an empty list)."""
    if not results:
        return None
    if len(results) == 1:
        return results[0]
    cat = {f: np.concatenate([getattr(r, f) for r in results])
           for f in ("t_s", "face_contact", "ring_z_m", "interface_contact", *_FLOAT_FIELDS)}
    bad = [r for r in results if not r.ok]
    return BlockResult(
        **cat, ok=not bad, status=bad[-1].status if bad else results[-1].status,
        samples_done=sum(r.samples_done for r in results),
        steps=sum(r.steps for r in results),
        rejected_steps=sum(r.rejected_steps for r in results),
        events=sum(r.events for r in results))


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


MIN_CHUNK = 32  # [samples] smallest chunk under a time budget


@dataclass(slots=True)
class _Queued:
    """One axial input block on its way through the monitor."""

    t0: float
    fs: float
    raw: np.ndarray
    z: np.ndarray
    frame_id: str
    n: int
    wall_s: float
    reject: str = ""  # whole-block rejection reason ("" = fine)
    valid: np.ndarray | None = None  # per sample: finite and within max_abs
    lohi: tuple[float, float] | None = None  # min and max of the gap of a one-chunk block
    shed: bool = False
    pos: int = 0  # samples processed so far
    gap: list[np.ndarray] = field(default_factory=list)
    lift: list[np.ndarray] = field(default_factory=list)
    results: list[BlockResult] = field(default_factory=list)
    events: list[AlarmEvent] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    rejected: int = 0
    proc_s: float = 0.0
    angle_used: bool = False

    @property
    def end_s(self) -> float:
        return self.t0 + (self.n - 1) / self.fs if self.n else self.t0

    @property
    def started(self) -> bool:
        return self.pos > 0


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
        self._queue: deque[_Queued] = deque()
        self._last_t: float | None = None  # time of the last axial sample fed to the twin
        self._last_dt: float | None = None
        self._last_z: float | None = None
        self._newest_axial_end = -math.inf
        self._meas_hint = -math.inf  # measurement time known to have passed (ticks)
        self._old_run_s = 0.0  # consecutive measurement time of only old (late) samples
        self._force_reinit = ""
        self._flat = {AXIAL: (math.nan, math.nan), ANGLE: (math.nan, math.nan)}
        self._faults: dict[tuple[int, int, str], set[str]] = {}
        # (kind, level, channel) -> (its reasons in _faults, alarm id)
        self._fault_ids: dict[tuple[int, int, str], tuple[set[str], str]] = {}
        self._fault_gen = 0  # increases on every change of a reason set
        self._quiet_seen: dict[tuple, tuple] = {}  # see _quiet
        self._arrivals = {ch: deque(maxlen=50) for ch in CHANNELS}
        self._time_anchor: tuple[float, float] | None = None
        self._angle_committed = False
        self._prev_rejected = {ch: 0 for ch in CHANNELS}
        self.reinitialisations = 0
        self.last_reinit_reason = ""
        self.model_faults = 0
        self.internal_errors = 0
        self.blocks_shed = 0
        self.wall_processing_s = 0.0
        self.measurement_processed_s = 0.0
        self.last_latency_s = 0.0
        self.max_latency_s = 0.0  # since the last diagnostics(reset_window=True)
        self._proc_rate = 0.0  # [samples/s] of wall time, measured (chunk sizing)
        self.notes: deque[str] = deque(maxlen=20)
        self.closing_force_n = self.twin.cc.closing_force_n
        # the gap of the last _advance result in one piece, with its min and max
        self._adv_lohi: list = [None, math.nan, math.nan]
        self._three = spec.model_type == "three_mass"  # monitored: rotor ring lift-off
        self._contact = spec.model_type == "contact_single"  # stator ring separation
        self._orphan_events: list[AlarmEvent] = []
        self._gap_window: list[float] = [math.inf, -math.inf, 0.0, 0.0]  # min, max, sum, n
        self._gap_last = (math.nan, math.nan, math.nan)
        self._window_shed = 0
        self._window_reinit = 0
        #: test hook: measurement times [s] at which the twin state is corrupted (NaN) so the
        #: engine fails there (fault-injection tests of MODEL_FAULT handling)
        self.inject_model_fault_at_s: list[float] = []

    def warm_up(self) -> None:
        """Run the engine once on a throwaway twin, so its compiled code is loaded (or
        compiled) now rather than in the first block's processing."""
        try:
            tw = StreamingTwin(self.twin.cc, use_angle=self.config.use_angle,
                               gap_tol_m=self.config.gap_tol_m)
            tw.advance(0.0, 20000.0, np.zeros(4), np.zeros(4) if self.config.use_angle
                       else None)
        except Exception as exc:  # noqa: BLE001 - the real blocks will say it again
            self.notes.append(f"engine warm-up failed: {exc!r}")

    # ------------------------------------------------------------------ properties
    @property
    def equilibrium_gap_m(self) -> float:
        return self.twin.equilibrium_gap_m

    @property
    def contact_gap_m(self) -> float:
        """Gap at which asperity contact of the faces sets in [m] (0 for a contact seal)."""
        return self.twin.cc.contact_gap_m

    @property
    def angle_active(self) -> bool:
        """The twin uses a measured angle (an angle stream is configured and present)."""
        return self.config.use_angle and self._angle.seen and not self.stats[ANGLE].stale

    @property
    def queued_blocks(self) -> int:
        return len(self._queue)

    def backlog_age_s(self, wall_now: float | None = None) -> float:
        """Wall-clock age [s] of the oldest queued block that could be processed now but
        is not started (0 if none): the processing backlog. A block waiting for its angle
        data (measurement time to pass) is not backlog."""
        now = time.monotonic() if wall_now is None else wall_now
        for q in self._queue:
            if q.reject or q.shed or q.started:
                continue
            if not self._covered(q.t0 + (min(q.n, self.config.chunk_samples) - 1) / q.fs):
                return 0.0
            return max(now - q.wall_s, 0.0)
        return 0.0

    def measurement_now(self, clock_s: float) -> float:
        """Estimate of the current measurement time [s] at the caller's clock ``clock_s``:
        the newest stamp plus the clock time since it arrived; without data, the alarm
        state's time carried on by the clock; NaN when there is no time base at all."""
        for ch in CHANNELS:  # the axial channel's time base first
            st = self.stats[ch]
            if math.isfinite(st.arrival_end_s) and math.isfinite(st.last_arrival_clock_s):
                return st.arrival_end_s + max(clock_s - st.last_arrival_clock_s, 0.0)
        now = self.alarms.now_s
        if not math.isfinite(now):
            return math.nan
        if self._time_anchor is None:
            self._time_anchor = (now, clock_s)
        return self._time_anchor[0] + max(clock_s - self._time_anchor[1], 0.0)

    # ------------------------------------------------------------------ faults (state alarms)
    def _fault(self, kind: AlarmKind, level: AlarmLevel, ch: str, reason: str, active: bool,
               t_s: float, text: str) -> list[AlarmEvent]:
        """Set or clear one reason of a state alarm; its condition stands while any reason
        does. The alarm manager is told only when its condition changes (a condition
        restored from a state file is cleared by the first good data too)."""
        ent = self._fault_ids.get((kind, level, ch))
        if ent is None:
            ent = self._fault_entry(kind, level, ch)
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

    def _fault_entry(self, kind: AlarmKind, level: AlarmLevel, ch: str
                     ) -> tuple[set[str], str]:
        ent = (self._faults.setdefault((int(kind), int(level), ch), set()),
               make_alarm_id(kind, level, ch))
        self._fault_ids[(kind, level, ch)] = ent
        return ent

    def _quiet(self, keys: tuple[tuple[AlarmKind, AlarmLevel, str], ...]) -> bool:
        """No reason stands behind these state alarms and none has its condition: clearing
        any of their reasons (``_fault`` with active False) changes nothing. (Remembered
        while neither the reasons nor the alarms changed.)"""
        mgr = self.alarms
        gens = (mgr, mgr.generation, self._fault_gen)
        if self._quiet_seen.get(keys) == gens:
            return True
        cond = mgr.condition
        ids = self._fault_ids
        for key in keys:
            ent = ids.get(key)
            reasons, aid = ent if ent is not None else self._fault_entry(*key)
            if reasons or cond(aid):
                return False
        self._quiet_seen[keys] = gens
        return True

    def fault_reasons(self) -> dict[str, list[str]]:
        """The reasons standing behind each state alarm condition (for diagnostics)."""
        out = {}
        for (k, lv, ch), reasons in self._faults.items():
            if reasons:
                out[make_alarm_id(k, lv, ch)] = sorted(reasons)
        return out

    def _fault_time(self, t_s: float) -> float:
        if _is_time(t_s):
            return float(t_s)
        if self._last_t is not None:
            return self._last_t
        now = self.alarms.now_s
        return now if math.isfinite(now) else 0.0

    # ------------------------------------------------------------------ inputs
    def _convert(self, ch: str, raw: np.ndarray) -> np.ndarray:
        c = self.config.axial if ch == AXIAL else self.config.angle
        k = c.sign * c.scale
        with np.errstate(all="ignore"):
            if k == 1.0:  # 1.0 * x is x, bit for bit (NaN included)
                return raw + c.offset
            return k * raw + c.offset

    @staticmethod
    def _valid(v: np.ndarray, max_abs: float) -> np.ndarray:
        """Finite and within +-max_abs (a NaN compares false, and so does inf while max_abs
        is finite)."""
        if max_abs < math.inf:
            return np.abs(v) <= max_abs
        return np.isfinite(v) & (np.abs(v) <= max_abs)

    def _convert_valid(self, ch: str, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The converted samples and which are valid: ``_convert`` and ``_valid``.

        Without a conversion (sign * scale 1, offset +-0: the usual case) z = x + offset has
        the magnitudes of x, so the validity is read off x (comparisons raise no
        floating-point error, not even for a signalling NaN); and when every sample is
        valid, x + offset cannot raise one, so it needs no error-state context (costly per
        block)."""
        c = self.config.axial if ch == AXIAL else self.config.angle
        if c.sign * c.scale == 1.0 and c.offset == 0.0:
            valid = self._valid(raw, c.max_abs)
            if _count(valid) == valid.size:
                return raw + c.offset, valid  # as 1.0 * x + offset, bit for bit
            return self._convert(ch, raw), valid
        z = self._convert(ch, raw)
        return z, self._valid(z, c.max_abs)

    def _block_problem(self, ch: str, t0_s: Any, rate_hz: Any, x: np.ndarray | None,
                       n: int) -> str:
        if x is None:
            return "samples are not numbers"
        if not _is_rate(rate_hz):
            return f"sample_rate_hz {rate_hz!r} is not finite and > 0"
        lo, hi = self.config.rate_range_hz
        if not lo <= float(rate_hz) <= hi:
            return f"sample_rate_hz {float(rate_hz):g} outside the plausible {lo:g}..{hi:g} Hz"
        if not _is_time(t0_s):
            return f"stamp {t0_s!r} is not finite"
        if n == 0:
            return "empty block"
        if n > self.config.max_block_samples:
            return (f"block of {n} samples exceeds max_block_samples "
                    f"{self.config.max_block_samples}")
        end = float(t0_s) + (n - 1) / float(rate_hz)
        if not math.isfinite(end):
            return "block end time is not finite"
        return ""

    def _arrival(self, ch: str, t0: Any, n: int, clock_s: float | None,
                 rates: bool = True, fs: float = math.nan) -> None:
        """Count a block in; remember its arrival (for the measured rates and staleness)."""
        st = self.stats[ch]
        st.blocks += 1
        st.samples_received += n
        arr = self._arrivals[ch]
        if not (rates and _is_time(t0) and n > 0):
            return
        t0f = float(t0)
        ck = float(clock_s) if clock_s is not None and _is_time(clock_s) else None
        end = t0f + (n - 1) / fs if math.isfinite(fs) and fs > 0 else t0f
        if math.isfinite(end):
            st.arrival_end_s = end
            st.last_arrival_clock_s = math.nan if ck is None else ck
        if arr:
            last = arr[-1]
            if t0f <= last[0] or t0f - last[0] > self.config.reinit_gap_s + last[1] / max(
                    st.sample_rate_hz, 1e-9):
                arr.clear()  # a discontinuity: measure the rates afresh
        arr.append((t0f, n, t0f if ck is None else ck))

    def _rate_seen(self, ch: str, rate_hz: float) -> None:
        st = self.stats[ch]
        if math.isfinite(st.sample_rate_hz) and abs(rate_hz - st.sample_rate_hz) > (
                1e-6 * st.sample_rate_hz):
            st.rate_changes += 1
            st.last_problem = (f"sample rate changed {st.sample_rate_hz:g} -> {rate_hz:g} Hz")
            self.notes.append(f"{ch}: {st.last_problem}")
        st.sample_rate_hz = float(rate_hz)

    def push_angle(self, t0_s: float, sample_rate_hz: float, samples: Any, *,
                   clock_s: float | None = None, defer: bool = False) -> list[MonitorOutput]:
        """An angle block [rad, before conversion] stamped at its first sample [s];
        returns the axial outputs it released (none with ``defer``)."""
        try:
            self._push_angle(t0_s, sample_rate_hz, samples, clock_s)
        except Exception as exc:  # noqa: BLE001 - never let bad input kill the caller
            self._internal_error("push_angle", exc)
        return [] if defer else self.process()

    def _push_angle(self, t0_s: Any, fs: Any, samples: Any, clock_s: float | None) -> None:
        st = self.stats[ANGLE]
        x, n = _as_samples(samples)
        ok = x is not None and _is_rate(fs) and _is_time(t0_s)
        self._arrival(ANGLE, t0_s, n, clock_s, rates=ok, fs=float(fs) if ok else math.nan)
        self._angle_committed = False
        try:
            self._angle_block(t0_s, fs, x, n)
        except Exception:
            if not self._angle_committed:  # keep the accounting whole
                st.samples_rejected += n
                st.samples_block_rejected += n
            raise

    def _angle_reject(self, n: int, why: str, t0_s: Any) -> list[AlarmEvent]:
        st = self.stats[ANGLE]
        st.samples_rejected += n
        st.samples_block_rejected += n
        st.blocks_rejected += 1
        self._angle_committed = True
        st.last_problem = f"block rejected: {why}"
        self.notes.append(f"angle: {st.last_problem}")
        return self._fault(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "block", True, t0_s,
                           f"angle: {why}")

    def _angle_block(self, t0_s: Any, fs_in: Any, x: np.ndarray | None, n: int) -> None:
        cfg = self.config
        st = self.stats[ANGLE]
        if not cfg.use_angle:
            st.samples_rejected += n
            st.samples_disabled += n
            self._angle_committed = True
            st.last_problem = "angle input disabled (use_angle false)"
            return
        why = self._block_problem(ANGLE, t0_s, fs_in, x, n)
        if why:
            self._orphan_events.extend(self._angle_reject(n, why, t0_s))
            return
        assert x is not None
        t0 = float(t0_s)
        fs = float(fs_in)
        self._rate_seen(ANGLE, fs)
        v, good = self._convert_valid(ANGLE, x)
        t_first = t0 + 0.0  # t[0] and t[-1] of t = t0 + np.arange(n) / fs, bit for bit
        t_last = t0 + (n - 1) / fs
        t: np.ndarray | None = None  # built only when needed
        if self._angle.seen and t0 < self._angle.end_s - cfg.reinit_gap_s:
            st.time_jumps_back += 1
            self.notes.append(f"angle: stamp jumped back {self._angle.end_s - t0:.3f} s: "
                              "angle history dropped")
            self._angle.clear()
            st.last_stamp_s = math.nan
            self._flat[ANGLE] = (math.nan, math.nan)
        ngood = int(_count(good))
        nbad = n - ngood
        if t_first > self._angle.end_s:  # the times increase: all after the end
            keep = good
            ndup = 0
        else:
            t = t0 + np.arange(n) / fs
            keep = good & (t > self._angle.end_s)
            ndup = ngood - int(_count(keep))
        st.samples_invalid += nbad
        st.samples_duplicate += ndup
        st.samples_rejected += nbad + ndup
        st.samples_processed += n - nbad - ndup
        self._angle_committed = True
        if nbad:
            st.last_problem = (f"{nbad} angle samples NaN/inf or beyond {cfg.angle.max_abs} "
                               "rad")
        if ndup:
            st.last_problem = f"{ndup} angle samples overlap earlier ones: rejected"
        if math.isnan(st.first_stamp_s):
            st.first_stamp_s = t0
        st.last_stamp_s = t_last if not math.isfinite(st.last_stamp_s) else max(
            st.last_stamp_s, t_last)
        events: list[AlarmEvent] = []
        if st.stale:
            st.stale = False
        quiet = not nbad and self._quiet(_ANGLE_FAULTS)
        if not quiet:  # else these clears are no-ops
            events += self._fault(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "block", False, t0, "")
            events += self._fault(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "stale", False, t0,
                                  "angle data back")
            events += self._fault(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "invalid", nbad > 0,
                                  t0, f"angle: {st.last_problem}" if nbad else "angle OK")
        # a good sample is a finite raw one (k * x + offset finite needs x finite)
        events += self._flatline(ANGLE, t0, t_last, x if nbad == 0 else x[np.isfinite(x)],
                                 quiet)
        if nbad == 0 and ndup == 0:
            self._angle.add_block(t0, fs, v)
        else:
            if t is None:
                t = t0 + np.arange(n) / fs
            self._angle.add(t[keep], v[keep], 1.0 / fs)
        # bounded history: what alignment needs plus angle_keep_s (an axial stream lagging
        # more than that is reported as channels drifting apart), but never what queued axial
        # blocks still need (a processing backlog is not a drift), up to max_latency_s more
        keep_s = max(cfg.angle_keep_s, 2 * cfg.channel_skew_s)
        cut = self._angle.end_s - keep_s
        pending = self._oldest_pending_axial_s()
        if pending - cfg.channel_skew_s < cut:
            cut = max(pending - cfg.channel_skew_s,
                      self._angle.end_s - keep_s - 2.0 * cfg.max_latency_s)
        self._angle.prune(cut)
        # an angle stream without any axial one: the seal is not watched
        ax = self.stats[AXIAL]
        if ax.samples_received == 0 and st.last_stamp_s - st.first_stamp_s > cfg.stale_s:
            ax.last_problem = "no axial data while the angle stream flows"
            events += self._fault(AlarmKind.SENSOR_FAULT, DANGER, AXIAL, "missing", True,
                                  st.last_stamp_s, f"axial: {ax.last_problem}")
        self._orphan_events.extend(events)

    def push_axial(self, t0_s: float, sample_rate_hz: float, samples: Any,
                   frame_id: str = "", *, clock_s: float | None = None,
                   defer: bool = False) -> list[MonitorOutput]:
        """An axial displacement block [m, before conversion] stamped at its first sample
        [s]. Returns the outputs released (none with ``defer``: call :meth:`process`)."""
        try:
            self._push_axial(t0_s, sample_rate_hz, samples, frame_id, clock_s)
        except Exception as exc:  # noqa: BLE001 - never let bad input kill the caller
            self._internal_error("push_axial", exc)
        return [] if defer else self.process()

    def _push_axial(self, t0_s: Any, fs: Any, samples: Any, frame_id: str,
                    clock_s: float | None) -> None:
        x, n = _as_samples(samples)
        st = self.stats[AXIAL]
        why = self._block_problem(AXIAL, t0_s, fs, x, n)
        t0 = float(t0_s) if _is_time(t0_s) else math.nan
        rate = float(fs) if _is_time(fs) else math.nan
        wall = time.monotonic()
        if why:
            q = _Queued(t0, rate, np.zeros(0), np.zeros(0), str(frame_id), n, wall, reject=why)
            self._arrival(AXIAL, t0_s, n, clock_s, rates=False)
            st.samples_queued += n
            self._queue.append(q)
            return
        assert x is not None
        z, valid = self._convert_valid(AXIAL, x)
        q = _Queued(t0, rate, x, z, str(frame_id), n, wall)
        q.valid = valid
        # mild reordering: insert among the blocks not started yet, by stamp
        pos = len(self._queue)
        if pos:
            start = 1 if self._queue[0].started else 0
            items = list(self._queue)[start:]
            if items and not any(i.reject for i in items) and (
                    items[-1].t0 - self.config.reinit_gap_s < t0 < items[-1].t0):
                pos = bisect.bisect_right([i.t0 for i in items], t0) + start
        self._rate_seen(AXIAL, rate)
        self._arrival(AXIAL, t0_s, n, clock_s, fs=rate)
        st.samples_queued += n
        st.stale = False  # data is back: the stale fault clears when it is processed
        self._newest_axial_end = max(self._newest_axial_end, q.end_s)
        self._queue.insert(pos, q)

    # ------------------------------------------------------------------ processing
    def flush(self) -> list[MonitorOutput]:
        """Process every queued axial block now, without waiting for angle (end of a bag)."""
        return self.process(force=True)

    def process(self, max_wall_s: float | None = None, force: bool = False
                ) -> list[MonitorOutput]:
        """Work the queue: process the axial chunks whose angle is there (or that waited
        long enough), for at most ``max_wall_s`` [s] of wall time (None: no limit). Returns
        the outputs of the blocks completed, in input order."""
        if not self._queue:
            return []
        outs: list[MonitorOutput] = []
        start = time.perf_counter()
        chunk_max = max(int(self.config.chunk_samples), 1)
        while self._queue:
            q = self._queue[0]
            if q.reject or q.shed:
                self._queue.popleft()
                outs.append(self._finish_rejected(q))
                continue
            chunk = chunk_max
            if max_wall_s is not None and self._proc_rate > 0:
                # with a budget: chunks the measured processing rate fits into what is left
                # of it (at least MIN_CHUNK), so one chunk never holds the caller for long
                left = max_wall_s - (time.perf_counter() - start)
                chunk = int(min(chunk_max, max(MIN_CHUNK, self._proc_rate * max(left, 0.0))))
            i1 = min(q.pos + chunk, q.n)
            if not force and not self._covered(q.t0 + (i1 - 1) / q.fs):
                break
            c0 = time.perf_counter()
            try:
                self._process_chunk(q, q.pos, i1)
            except Exception as exc:  # noqa: BLE001 - last line of defence
                self._internal_error("process", exc)
                self._give_up_chunk(q, q.pos, i1, f"internal error: {exc!r}")
            dt_chunk = time.perf_counter() - c0
            if dt_chunk > 0:
                rate = (i1 - q.pos) / dt_chunk  # samples per wall second, smoothed
                self._proc_rate = rate if self._proc_rate <= 0 else (
                    0.7 * self._proc_rate + 0.3 * rate)
            q.pos = i1
            if q.pos >= q.n:
                self._queue.popleft()
                outs.append(self._finish(q))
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
        if self.backlog_age_s(now) <= limit:
            return 0
        keep_after = now - 0.25 * limit
        shed = 0
        st = self.stats[AXIAL]
        for q in self._queue:
            if q.started or q.reject or q.shed:
                continue
            if q.wall_s > keep_after or not self._covered(q.end_s):
                break  # newer blocks, or waiting for data rather than for the processor
            q.shed = True
            shed += q.n
            self.blocks_shed += 1
        if shed:
            self._window_shed += shed
            st.last_problem = f"load shed: {shed} samples dropped (processing fell behind)"
            self.notes.append(st.last_problem)
        return shed

    def _oldest_pending_axial_s(self) -> float:
        """Stamp [s] of the first axial sample queued and not processed yet (inf: none)."""
        for q in self._queue:
            if not (q.reject or q.shed) and math.isfinite(q.t0) and q.fs > 0:
                return q.t0 + q.pos / q.fs
        return math.inf

    def _covered(self, t_end: float) -> bool:
        cfg = self.config
        if not cfg.use_angle or self.stats[ANGLE].stale:
            return True
        if self._angle.seen and self._angle.end_s >= t_end - 0.5 * self._angle.dt_s:
            return True
        return (self._newest_axial_end - t_end > cfg.channel_skew_s
                or self._meas_hint - t_end > cfg.channel_skew_s)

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
                # the twin continues after the shed data: no missing samples, a re-init
                self._last_t = q.end_s if self._last_t is None else max(self._last_t, q.end_s)
                self._last_dt = 1.0 / q.fs
                self._force_reinit = "load shed (processing fell behind)"
        else:
            st.samples_block_rejected += n
            st.blocks_rejected += 1
            st.last_problem = f"block rejected: {q.reject}"
            notes.append(st.last_problem)
            self.notes.append(f"axial: {st.last_problem}")
            events += self._fault(AlarmKind.SENSOR_FAULT, ALERT, AXIAL, "block", True, q.t0,
                                  f"axial: {q.reject}")
        latency = max(time.monotonic() - q.wall_s, 0.0)
        # an oversize block gets no per-sample NaN echo (it would be as large as the block)
        m = 0 if n > self.config.max_block_samples else n
        gap = np.full(m, math.nan)
        out = MonitorOutput(q.t0, q.frame_id, q.fs, None, gap, np.full(m, math.nan), n, n,
                            False, events, notes, 0.0, latency, shed=q.shed)
        out._gap_stats = (gap, math.nan, math.nan, math.nan)
        return out

    def _finish(self, q: _Queued) -> MonitorOutput:
        if len(q.gap) == 1:  # the chunk's own arrays (nothing else holds them)
            gap, lift = q.gap[0], q.lift[0]
        else:
            gap = np.concatenate(q.gap) if q.gap else np.full(q.n, math.nan)
            lift = np.concatenate(q.lift) if q.lift else np.full(q.n, math.nan)
        latency = max(time.monotonic() - q.wall_s, 0.0)
        self.last_latency_s = latency
        self.max_latency_s = max(self.max_latency_s, latency)
        lohi = q.lohi if len(q.gap) == 1 else None
        if lohi is not None and math.isfinite(lohi[0]) and math.isfinite(lohi[1]):
            s = float(_SUM(gap))  # all finite: as _finite_stats finds
            stats = (lohi[0], s / gap.size, lohi[1], int(gap.size), s)
        else:
            stats = _finite_stats(gap)
        if stats[3]:
            w = self._gap_window
            w[0] = min(w[0], stats[0])
            w[1] = max(w[1], stats[2])
            w[2] += stats[4]
            w[3] += stats[3]
            self._gap_last = stats[:3]
        out = MonitorOutput(q.t0, q.frame_id, q.fs, concat_results(q.results), gap, lift,
                            q.n, q.rejected, q.angle_used, q.events, q.notes, q.proc_s,
                            latency)
        out._gap_stats = (gap, *stats[:3])
        return out

    def _give_up_chunk(self, q: _Queued, i0: int, i1: int, why: str) -> None:
        """Count a chunk that could not be processed at all as rejected (model fault)."""
        n = i1 - i0
        st = self.stats[AXIAL]
        st.samples_queued -= n
        st.samples_rejected += n
        st.samples_model_fault += n
        q.rejected += n
        q.gap.append(np.full(n, math.nan))
        q.lift.append(np.full(n, math.nan))
        q.notes.append(why)
        self.twin.y = None  # re-initialise at the next sample
        self._last_t = None
        self._last_z = None

    def _internal_error(self, where: str, exc: BaseException) -> None:
        self.internal_errors += 1
        self.notes.append(f"internal error in {where}: {exc!r}")
        try:
            self._orphan_events.extend(self._fault(
                AlarmKind.MODEL_FAULT, DANGER, "", "internal", True, math.nan,
                f"internal error in {where}: {exc!r}"))
        except Exception:  # noqa: BLE001 - the alarm itself failed: counted above
            pass

    def take_events(self) -> list[AlarmEvent]:
        """Events produced outside a processed block (angle faults, ticks)."""
        if not self._orphan_events:
            return []
        ev = list(self._orphan_events)
        self._orphan_events.clear()
        return ev

    def _reinit(self, z0: float | None, a0: float, t_s: float, why: str) -> list[AlarmEvent]:
        """Re-initialise the twin at equilibrium (at z0, or at the next sample if None)."""
        try:
            if z0 is None:
                self.twin.y = None
            else:
                self.twin.reset(z0, a0)
        except Exception as exc:  # noqa: BLE001 - equilibrium failed: init at next sample
            self.twin.y = None
            self.notes.append(f"equilibrium at re-init failed: {exc!r}")
        self.reinitialisations += 1
        self._window_reinit += 1
        self.last_reinit_reason = why
        self.notes.append(f"twin re-initialised at t={t_s:.6f} s: {why}")
        return self._fault(AlarmKind.MODEL_FAULT, ALERT, "", "reinit", True, t_s,
                           f"twin re-initialised: {why}")

    def _timeline_reset(self, t_new: float) -> None:
        """A jump back in time: forget the old time base (alarms, angle, stamps)."""
        old = self._last_t if self._last_t is not None else self._newest_axial_end
        self.alarms.reset_time(t_new)
        self._angle.drop_after(0.5 * (t_new + old))
        self.stats[AXIAL].last_stamp_s = math.nan
        self.stats[AXIAL].time_jumps_back += 1
        self._newest_axial_end = max((q.end_s for q in self._queue if not q.reject),
                                     default=t_new)
        self._meas_hint = -math.inf
        self._flat[AXIAL] = (math.nan, math.nan)

    def _process_chunk(self, q: _Queued, i0: int, i1: int) -> None:
        # Healthy blocks take the short way through here: no mask is built while every
        # sample is kept (keep is None) and valid (bad is None) and the engine did not fail
        # (fault is None); the values are those the masks would give.
        wall0 = time.perf_counter()
        cfg = self.config
        st = self.stats[AXIAL]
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
        keep: np.ndarray | None = None  # None: all samples kept
        reinit_why = self._force_reinit
        jump_back = False
        bridge_t = bridge_z = None
        n_miss = 0
        if self._last_t is not None:
            expected = self._last_t + (self._last_dt or dt)
            delta = float(t[0]) - expected
            if delta < -0.5 * dt:
                if t[0] < self._last_t - cfg.reinit_gap_s:
                    jump_back = True
                    reinit_why = f"stamp jumped back {self._last_t - t[0]:.3f} s"
                else:
                    keep = t > self._last_t + 0.5 * dt
                    nd = n - int(keep.sum())
                    if not keep.any():
                        self._old_run_s += n * dt
                        if self._old_run_s > cfg.reinit_gap_s:
                            # only old samples for a while: the time base went back
                            jump_back = True
                            keep[:] = True
                            reinit_why = (f"only old stamps for {self._old_run_s:.3f} s "
                                          "(time went back)")
                    if not jump_back:
                        notes.append(f"{nd} samples overlap, duplicate or are late: rejected")
                        st.last_problem = notes[-1]
            elif delta > 0.5 * dt:
                if delta < cfg.max_missing_gap_s:
                    n_miss = int(round(delta / dt))
                else:
                    st.time_jumps_forward += 1
                if delta >= cfg.reinit_gap_s:
                    reinit_why = reinit_why or f"gap of {delta:.3f} s in data"
                    notes.append(f"gap of {delta:.3f} s ({n_miss} samples missing): "
                                 "re-initialised")
                elif not reinit_why:
                    notes.append(f"gap of {delta * 1e3:.1f} ms ({n_miss} samples missing): "
                                 "bridged")
                    first = z[valid][0] if n_valid else (self._last_z or 0.0)
                    last = self._last_z if self._last_z is not None else first
                    bridge_t = self._last_t + np.arange(1, n_miss + 1) * (
                        (t[0] - self._last_t) / (n_miss + 1))
                    bridge_z = np.interp(bridge_t, [self._last_t, t[0]], [last, first])
        if keep is None:
            kept, use, n_use = n, valid, n_valid
        else:
            kept = int(_count(keep))
            use = keep & valid
            n_use = int(_count(use))
        if kept and not jump_back:
            self._old_run_s = 0.0
        if jump_back:
            self._timeline_reset(float(t[0]))
            self._old_run_s = 0.0
        if reinit_why:
            if n_use:
                k = int(np.argmax(use))
                a0 = (float(self._angle.sample(t[k:k + 1])[0]) if self.angle_active else 0.0)
                events += self._reinit(float(z[k]), a0, float(t[k]), reinit_why)
                self._force_reinit = ""
                notes.append(f"re-initialised: {reinit_why}")
            else:
                self._force_reinit = reinit_why  # at the next chunk with good data
                if jump_back:
                    self.twin.y = None
            self._last_t = None
            self._last_z = None
            bridge_t = bridge_z = None
        n_dup = n - kept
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
            events += self._sensor_state(tk, vk, rk, n_use > 0, notes, n_bad)
        if kept and (n_use or self._last_z is not None):
            # the twin only reads its input: the chunk's own converted samples will do
            zz = z if idx is None else z[idx]
            bad = None
            if n_bad:  # hold the last good value (no information, not zero)
                bad = ~vk
                first_good = self._last_z if self._last_z is not None else zz[~bad][0]
                pos = np.where(~bad, np.arange(zz.size), -1)
                pos = np.maximum.accumulate(pos)
                zz = np.where(pos >= 0, zz[np.maximum(pos, 0)], first_good)
            tt = tk
            aa = None
            if self.angle_active:
                angle_used = True
                if not self._angle.covers(float(tt[0]), float(tt[-1])):
                    if self._angle.seen and self._angle.start_s > float(tt[0]):
                        where = (f"angle history starts {self._angle.start_s - float(tt[0]):.3f}"
                                 " s after the first of these axial samples")
                    else:
                        where = (f"angle ends {float(tt[-1]) - self._angle.end_s:.3f} s before"
                                 " the last of these axial samples")
                    why = (f"angle does not cover the axial samples ({where}): channels "
                           "drift apart")
                    self.stats[ANGLE].last_problem = why
                    events += self._fault(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "skew", True,
                                          float(tt[0]), f"angle: {why}")
                elif not self._quiet(_ANGLE_FAULTS):
                    events += self._fault(AlarmKind.SENSOR_FAULT, ALERT, ANGLE, "skew",
                                          False, float(tt[0]), "angle aligned again")
                aa = self._angle.sample(tt, (q.t0, fs) if i0 == 0 and idx is None else None)
                self._angle.prune(float(tt[0]) - 2 * self._angle.dt_s)
            if bridge_z is not None and bridge_t is not None and bridge_t.size:
                ab = self._angle.sample(bridge_t) if aa is not None else None
                bfs = 1.0 / (bridge_t[1] - bridge_t[0]) if bridge_t.size > 1 else fs
                events += self._advance(bridge_t, bfs, bridge_z, ab)[2]
            res, fault, ev = self._advance(tt, fs, zz, aa)
            events += ev
            if fault is None:
                none = bad
            elif bad is None:
                none = fault
                n_fault = int(_count(fault))
            else:
                n_fault = int(_count(fault & ~bad))
                none = bad | fault
            if none is None:
                g_m, ga_m, cf_n = res.gap_m, res.gap_axial_m, res.contact_force_n
                lo_m, ss_m = res.rotor_ring_liftoff_m, res.stator_separation_m
            else:
                g_m = np.where(none, math.nan, res.gap_m)
                ga_m = np.where(none, np.nan, res.gap_axial_m)
                cf_n = np.where(none, np.nan, res.contact_force_n)
                lo_m = np.where(none, math.nan, res.rotor_ring_liftoff_m)
                ss_m = np.where(none, np.nan, res.stator_separation_m) if self._contact else None
            if idx is None:
                # per input sample; never the twin's own arrays (the output carries both)
                gap = res.gap_m.copy() if none is None else g_m
                lift = res.rotor_ring_liftoff_m.copy() if none is None else lo_m
                if none is None and i0 == 0 and self._adv_lohi[0] is res.gap_m:
                    q.lohi = (self._adv_lohi[1], self._adv_lohi[2])  # the block's gap
            else:
                gap = np.full(n, math.nan)
                lift = np.full(n, math.nan)
                gap[idx] = g_m
                lift[idx] = lo_m
            self._last_t = float(tt[-1])
            self._last_dt = dt
            self._last_z = float(zz[-1])
            vals = monitored_values(
                gap_min_m=g_m,
                gap_equilibrium_m=self.twin.equilibrium_gap_m,
                gap_axial_m=ga_m,
                contact_force_n=cf_n,
                closing_force_n=self.closing_force_n,
                rotor_ring_liftoff_m=lo_m if self._three else None,
                stator_separation_m=ss_m if self._contact else None,
            )
            # t0 + k / fs for increasing k strictly increases while the sample period is well
            # above the rounding of the times (always, but at absurd stamps and rates)
            update = (self.alarms.update_increasing if dt > 4.0 * math.ulp(max(
                abs(q.t0), (i0 + n) / fs, abs(float(t[0])), abs(float(t[-1]))))
                else self.alarms.update)
            try:
                events += update(tt, vals)
            except ValueError as exc:  # time base confusion: never lose the block's alarms
                self.notes.append(f"alarm time base reset: {exc}")
                self.alarms.reset_time(float(tt[0]))
                events += update(tt, vals)
            if fault is None:  # the twin advanced over the last sample
                t_ok = float(tt[-1])
                advancing = True
            else:
                ok_after = ~fault
                advancing = False
                if ok_after.any():
                    t_ok = float(tt[int(np.nonzero(ok_after)[0][-1])])
                    advancing = not fault[-1]
            if advancing and not self._quiet(_MODEL_FAULTS):
                events += self._fault(AlarmKind.MODEL_FAULT, DANGER, "", "engine", False,
                                      t_ok, "twin advancing again")
                events += self._fault(AlarmKind.MODEL_FAULT, DANGER, "", "internal",
                                      False, t_ok, "twin advancing again")
                events += self._fault(AlarmKind.MODEL_FAULT, ALERT, "", "reinit", False,
                                      t_ok, "twin running after re-initialisation")
            self.measurement_processed_s += n * dt
        elif kept:
            self._last_t = float(t[-1] if idx is None else t[idx[-1]])
            self._last_dt = dt
        if n_miss:
            st.samples_missing += n_miss
        # commit the counts
        n_proc = n_use - n_fault
        st.samples_queued -= n
        st.samples_processed += n_proc
        st.samples_duplicate += n_dup
        st.samples_invalid += n_bad
        st.samples_model_fault += n_fault
        st.samples_rejected += n - n_proc
        if math.isnan(st.first_stamp_s):
            st.first_stamp_s = float(t[0])
        if kept:
            tl = float(t[-1] if idx is None else t[idx[-1]])
            st.last_stamp_s = tl if not math.isfinite(st.last_stamp_s) else max(
                st.last_stamp_s, tl)
        if gap is None:
            gap = np.full(n, math.nan)
            lift = np.full(n, math.nan)
        q.gap.append(gap)
        q.lift.append(lift)
        if res is not None:
            q.results.append(res)
        q.events.extend(events)
        q.notes.extend(notes)
        q.rejected += n - n_proc
        q.angle_used = q.angle_used or angle_used
        if notes and n_proc < n:
            self.notes.extend(notes)
        wall = time.perf_counter() - wall0
        q.proc_s += wall
        self.wall_processing_s += wall

    def _advance(self, t: np.ndarray, fs: float, z: np.ndarray, a: np.ndarray | None
                 ) -> tuple[BlockResult, np.ndarray | None, list[AlarmEvent]]:
        """Advance the twin over samples; an engine failure at a sample (status, non-finite
        state or output, exception) is a MODEL_FAULT there, the twin re-initialised at the
        next sample. Returns the result (NaN at failed samples), the failure mask (None when
        nothing failed), events."""
        n = z.size
        events: list[AlarmEvent] = []
        fault: np.ndarray | None = None
        pieces: list[tuple[int, BlockResult]] = []
        self._adv_lohi[0] = None
        k0 = 0
        tries = 0
        t0 = float(t[0])
        while k0 < n:
            inj = self.inject_model_fault_at_s
            if inj and self.twin.y is not None and float(t[-1]) >= inj[0]:
                inj.pop(0)
                self.twin.y[:] = np.nan  # test hook: a non-finite twin state
            status = "OK"
            done = n - k0
            r: BlockResult | None = None
            try:
                r = self.twin.advance(t0 + k0 / fs, fs, z[k0:], None if a is None else a[k0:])
                if not r.ok:
                    done = max(0, min(int(r.samples_done), n - k0 - 1))
                    status = f"engine status {r.status} after {r.samples_done} samples"
                elif not (_lohi_finite(r.gap_m, self._adv_lohi) and _all_finite(r.gap_axial_m)
                          and (self.twin.y is None or _all_finite(self.twin.y))):
                    fin = np.isfinite(r.gap_m) & np.isfinite(r.gap_axial_m)
                    done = int(np.argmin(fin)) if not fin.all() else n - k0 - 1
                    status = "non-finite twin state or output"
            except Exception as exc:  # noqa: BLE001 - numerical trouble in the engine
                done = 0
                r = None
                status = f"engine raised {exc!r}"
            if status == "OK" and r is not None:
                pieces.append((k0, r))
                if k0 == 0:  # the result is this one: its gap's extremes are known
                    self._adv_lohi[0] = r.gap_m
                break
            if r is not None and done > 0:
                pieces.append((k0, _slice_result(r, 0, done)))
            kf = k0 + done
            if fault is None:
                fault = np.zeros(n, bool)
            fault[kf] = True
            self.model_faults += 1
            why = f"twin could not advance at t={t0 + kf / fs:.6f} s ({status})"
            self.notes.append(why + "; re-initialised")
            events += self._fault(AlarmKind.MODEL_FAULT, DANGER, "", "engine", True,
                                  t0 + kf / fs, why)
            events += self._reinit(None, 0.0, t0 + kf / fs, f"model fault: {status}")
            k0 = kf + 1
            tries += 1
            if tries >= _MAX_FAULT_RETRIES and k0 < n:
                fault[k0:] = True
                self.notes.append(f"engine failed {tries} times in one chunk: rest of the "
                                  "chunk not predicted")
                break
        return self._assemble(t, pieces, n, fault), fault, events

    def _assemble(self, t: np.ndarray, pieces: list[tuple[int, BlockResult]], n: int,
                  fault: np.ndarray | None) -> BlockResult:
        if len(pieces) == 1 and pieces[0][0] == 0 and pieces[0][1].gap_m.size == n:
            return pieces[0][1]
        failed = fault is not None and bool(fault.any())
        cc = self.twin.cc
        nr, ni = cc.n_rings, len(cc.interface_names)
        arrs = {f: np.full(n, math.nan) for f in _FLOAT_FIELDS}
        face = np.zeros(n, bool)
        ring = np.full((n, nr), math.nan)
        ic = np.zeros((n, ni), bool)
        steps = rej = evs = done = 0
        for k0, r in pieces:
            m = min(r.gap_m.size, n - k0)
            for f in _FLOAT_FIELDS:
                arrs[f][k0:k0 + m] = getattr(r, f)[:m]
            face[k0:k0 + m] = r.face_contact[:m]
            ring[k0:k0 + m] = r.ring_z_m[:m]
            ic[k0:k0 + m] = r.interface_contact[:m]
            steps += r.steps
            rej += r.rejected_steps
            evs += r.events
            done += m
        return BlockResult(t_s=t, **arrs, face_contact=face, ring_z_m=ring,
                           interface_contact=ic, ok=not failed,
                           status=0 if not failed else -1, samples_done=done,
                           steps=steps, rejected_steps=rej, events=evs)

    def _flatline(self, ch: str, t0: float, t1: float, fin: np.ndarray, quiet: bool = False
                  ) -> list[AlarmEvent]:
        """Flat-line detection on the raw samples (identical for flatline_s). quiet: the
        channel's sensor alarms are known quiet (then a clear is a no-op, not made)."""
        cfg = self.config.axial if ch == AXIAL else self.config.angle
        start, val = self._flat[ch]
        if fin.size:
            last = fin.item(-1)
            if (last == fin.item(0) and bool(np.all(fin == fin[0]))
                    and (math.isnan(val) or fin[0] == val)):
                if math.isnan(start):
                    start = t0
                val = float(fin[0])
            else:
                start, val = math.nan, last
            self._flat[ch] = (start, val)
        flat = (not math.isnan(start)) and t1 - start >= cfg.flatline_s
        st = self.stats[ch]
        if flat and not st.flatlined:
            st.last_problem = f"flat-lined for {t1 - start:.2f} s"
        st.flatlined = flat
        if quiet and not flat:
            return []
        level = DANGER if ch == AXIAL else ALERT
        return self._fault(AlarmKind.SENSOR_FAULT, level, ch, "flatline", flat, t0,
                           f"{ch}: {st.last_problem}" if flat else f"{ch}: signal moves again")

    def _sensor_state(self, t: np.ndarray, good: np.ndarray, raw: np.ndarray, any_good: bool,
                      notes: list[str], nbad: int | None = None) -> list[AlarmEvent]:
        st = self.stats[AXIAL]
        ev: list[AlarmEvent] = []
        t0 = float(t[0])
        if nbad is None:
            nbad = int((~good).sum())
        if nbad == 0 and any_good and self._quiet(_AXIAL_FAULTS):
            # nothing stands: the clears below are no-ops, and after the flat-line check
            # (which sets its alarm as its reasons say) so is the one of no_good
            return self._flatline(AXIAL, t0, float(t[-1]), raw, True)
        t_bad = t0
        if nbad:
            st.last_problem = (f"{nbad} samples NaN/inf or beyond "
                               f"{self.config.axial.max_abs} m")
            notes.append(st.last_problem)
            t_bad = float(t[int(np.argmin(good))])
        ev += self._fault(AlarmKind.SENSOR_FAULT, ALERT, AXIAL, "block", False, t0, "")
        ev += self._fault(AlarmKind.SENSOR_FAULT, ALERT, AXIAL, "invalid", nbad > 0, t_bad,
                          f"axial: {st.last_problem}" if nbad else "axial OK")
        ev += self._fault(AlarmKind.SENSOR_FAULT, DANGER, AXIAL, "missing", False, t0, "")
        ev += self._fault(AlarmKind.SENSOR_FAULT, DANGER, AXIAL, "stale", False, t0,
                          "axial data back")
        # a good sample is a finite raw one (k * x + offset finite needs x finite)
        ev += self._flatline(AXIAL, t0, float(t[-1]), raw if nbad == 0 else raw[np.isfinite(raw)])
        ev += self._fault(AlarmKind.SENSOR_FAULT, DANGER, AXIAL, "no_good", not any_good, t0,
                          "axial: no usable sample in a block" if not any_good else "axial OK")
        return ev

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
        except Exception as exc:  # noqa: BLE001 - never let a timer kill the caller
            self._internal_error("tick", exc)
            ev += self.take_events()
        return ev

    def _tick(self, now_s: float, clock_s: float | None) -> list[AlarmEvent]:
        ev: list[AlarmEvent] = []
        cfg = self.config
        for ch in CHANNELS:
            st = self.stats[ch]
            if ch == ANGLE and not (cfg.use_angle and self._angle.seen):
                continue
            last = st.arrival_end_s
            if not math.isfinite(last):
                continue
            if clock_s is not None and not math.isfinite(st.last_arrival_clock_s):
                st.last_arrival_clock_s = float(clock_s)  # arrived before the clock ran
            if clock_s is not None:
                age = clock_s - st.last_arrival_clock_s
                t_est = last + max(age, 0.0)
            elif _is_time(now_s):
                age = now_s - last
                t_est = float(now_s)
            else:
                continue
            st.age_s = age
            if age > cfg.stale_s and not st.stale:
                st.stale = True
                st.last_problem = f"no data for {age:.2f} s"
                level = DANGER if ch == AXIAL else ALERT
                ev += self._fault(AlarmKind.SENSOR_FAULT, level, ch, "stale", True, t_est,
                                  f"{ch}: stale, {st.last_problem}")
        if _is_time(now_s):
            self._meas_hint = max(self._meas_hint, float(now_s))
            t = float(now_s)
            if any(not q.reject and not q.shed for q in self._queue):
                # blocks still queued: the alarms' time is where processing is (they move
                # on with the samples), so an event of a queued block keeps its own stamp;
                # with nothing processed since the (re)initialisation it waits for them
                if self._last_t is None:
                    return ev
                t = min(t, self._last_t)
            ev += self.alarms.tick(t)
        return ev

    def recover_if_stale_cleared(self) -> None:  # pragma: no cover - kept for API symmetry
        return None

    # ------------------------------------------------------------------ reporting
    def _rates(self, ch: str) -> tuple[float, float]:
        """Measured (sample rate from stamps, block rate from arrivals) [Hz]."""
        arr = self._arrivals[ch]
        if len(arr) < 2:
            return math.nan, math.nan
        t0s = [a[0] for a in arr]
        span_t = t0s[-1] - t0s[0]
        span_c = arr[-1][2] - arr[0][2]
        n = sum(a[1] for a in list(arr)[:-1])
        fs = n / span_t if span_t > 0 else math.nan
        br = (len(arr) - 1) / span_c if span_c > 0 else math.nan
        return fs, br

    def diagnostics(self, reset_window: bool = False) -> dict[str, dict[str, Any]]:
        """Plain key/value diagnostics per channel and for the twin. The window values (gap
        statistics, latency, shed, re-initialisations) cover the time since the last call
        with ``reset_window``."""
        out: dict[str, dict[str, Any]] = {}
        cfg = self.config
        for ch, st in self.stats.items():
            d = st.as_dict()
            c = cfg.axial if ch == AXIAL else cfg.angle
            fs, br = self._rates(ch)
            d["measured_sample_rate_hz"] = fs
            d["block_rate_hz"] = br
            d["nominal_sample_rate_hz"] = c.nominal_rate_hz
            d["nominal_block_rate_hz"] = c.nominal_block_rate_hz
            d["samples_rejected_window"] = st.samples_rejected - self._prev_rejected[ch]
            if reset_window:
                self._prev_rejected[ch] = st.samples_rejected
            d["accounted"] = (st.samples_processed + st.samples_rejected + st.samples_queued
                              == st.samples_received
                              and st.rejected_breakdown() == st.samples_rejected)
            out[ch] = d
        out[ANGLE]["enabled"] = cfg.use_angle
        out[ANGLE]["skew_s"] = (self._newest_axial_end - self._angle.end_s
                                if self.angle_active else math.nan)
        tw = self.twin
        rtf = (self.measurement_processed_s / self.wall_processing_s
               if self.wall_processing_s > 0 else math.nan)
        w = self._gap_window
        has = w[3] > 0
        out["twin"] = {
            "model": self.model_name,
            "mode": "axial+angle" if self.angle_active else "axial-only",
            "equilibrium_gap_m": tw.equilibrium_gap_m,
            "gap_min_m": w[0] if has else math.nan,
            "gap_mean_m": w[2] / w[3] if has else math.nan,
            "gap_max_m": w[1] if has else math.nan,
            "last_block_gap_min_m": self._gap_last[0],
            "last_block_gap_mean_m": self._gap_last[1],
            "last_block_gap_max_m": self._gap_last[2],
            "reinitialisations": self.reinitialisations,
            "reinitialisations_window": self._window_reinit,
            "last_reinit_reason": self.last_reinit_reason,
            "model_faults": self.model_faults,
            "internal_errors": self.internal_errors,
            "steps": int(tw.stats[0]),
            "rejected_steps": int(tw.stats[1]),
            "events": int(tw.stats[2]),
            "real_time_factor": rtf,
            "processing_latency_s": self.last_latency_s,
            "processing_latency_max_s": self.max_latency_s,
            "queued_blocks": len(self._queue),
            "backlog_age_s": self.backlog_age_s(),
            "blocks_shed": self.blocks_shed,
            "samples_shed": self.stats[AXIAL].samples_shed,
            "load_shedding": self._window_shed > 0,
            "samples_shed_window": self._window_shed,
        }
        if reset_window:
            self._gap_window = [math.inf, -math.inf, 0.0, 0.0]
            self._window_shed = 0
            self._window_reinit = 0
            self.max_latency_s = 0.0
        return out
