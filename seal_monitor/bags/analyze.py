"""Offline analysis of a recorded bag through the same monitor the live node runs (no rclpy).

:func:`analyze_bag` streams a bag's ``Waveform`` topics (merged in receive-time order by
:class:`seal_monitor.bags.BagSource`) through one :class:`seal_monitor.twin.monitor.SealMonitor`,
exactly as ``seal_monitor/ros/node.py`` feeds it: each axial block goes to ``push_axial``, each
angle block to ``push_angle``, the outputs they release are published (here: summarised and,
with ``out``, written to a result bag) with their events, then ``take_events()``, then the
standing alarms when they changed. Where the node runs a 1 s timer on its clock (``tick`` and
``/diagnostics``), the analysis ticks on every whole second of measurement time, just before
the first block reaching that second.

Memory stays bounded whatever the bag's length: nothing per sample of the whole bag is kept.
What is kept: per-block summaries and min/max envelopes of the gap, the ring separation and the
input at 10 ms resolution (coarsened by merging neighbouring bins when they grow past a limit),
a streamed Welch spectrum of each input, and full-resolution windows around the first alarm and
around the smallest gap (for the report's zoom).

Times in the result are **measurement times in seconds since the bag's start**, the start being
the measurement time (header stamp) of the first sample analysed (``start_time_s``, epoch s).
SI units throughout (m, rad, s, Hz).
"""

from __future__ import annotations

import math
import time
from array import array
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..twin import outputs
from ..twin.alarms import AlarmEvent, AlarmKind, EventType, monitored_values
from ..twin.monitor import MonitorConfig, MonitorOutput, SealMonitor, load_spec
from .io import (
    ALARM_STATE,
    ANGLE_TOPIC,
    AXIAL_TOPIC,
    DIAGNOSTIC_ARRAY,
    GAP_PREDICTION,
    SEAL_ALARM,
    WAVEFORM,
    BagCorrupt,
    BagMessage,
    BagSource,
    BagTopicMissing,
    LostData,
    ResultBagWriter,
    qualify_topic,
    stamp_to_ns,
)

__all__ = [
    "DEFAULT_PRESET",
    "AlarmEpisode",
    "AnalysisResult",
    "Envelope",
    "Peak",
    "Spectrum",
    "Zoom",
    "analyze_bag",
    "contact_gap_m",
]

#: The preset used when neither a preset nor a seal file is given (the node's default).
DEFAULT_PRESET = "n370"
#: Node name whose /diagnostics the result bag reproduces.
NODE_NAME = "seal_monitor"
#: Relative output topics of the node.
GAP_TOPIC = "seal/gap"
ALARMS_TOPIC = "seal/alarms"
STATE_TOPIC = "seal/alarm_state"
DIAG_TOPIC = "/diagnostics"
#: The node's timers, here in measurement time [s]: staleness/shelving tick, /diagnostics.
TICK_PERIOD_S = 0.1
DIAG_PERIOD_S = 1.0


# ------------------------------------------------------------------------------------------------
# Result types
# ------------------------------------------------------------------------------------------------
@dataclass
class AlarmEpisode:
    """One alarm from its raise to its return (or to the end of the bag).

    ``onset_s``: measurement time the condition first crossed its setpoint, ``raised_s``: when
    the alarm was annunciated (after its on-delay), ``cleared_s``: when it returned (``None``:
    still active at the end of the bag); all in s since the bag's start. ``extreme`` is the
    extreme monitored value over the episode, in ``unit`` ("m", "ratio" or "" for state alarms).
    """

    alarm_id: str
    kind: str
    level: str
    channel: str
    onset_s: float
    raised_s: float
    cleared_s: float | None
    extreme: float
    unit: str
    setpoint: float
    text: str
    latched: bool = False
    first_out: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``onset``/``raised``/``cleared`` in s since the bag's start)."""
        return {
            "kind": self.kind,
            "level": self.level,
            "alarm_id": self.alarm_id,
            "channel": self.channel,
            "onset": _jt(self.onset_s),
            "raised": _jt(self.raised_s),
            "cleared": None if self.cleared_s is None else _jt(self.cleared_s),
            "extreme": _jf(self.extreme),
            "unit": self.unit,
            "setpoint": _jf(self.setpoint),
            "latched": self.latched,
            "first_out": self.first_out,
            "text": self.text,
        }


@dataclass
class Envelope:
    """Min/max/mean of a quantity in time bins (``t_s``: bin starts, s since the bag's start)."""

    bin_s: float
    t_s: np.ndarray
    vmin: np.ndarray
    vmax: np.ndarray
    vmean: np.ndarray


@dataclass
class Peak:
    """A dominant frequency of an input spectrum."""

    freq_hz: float
    psd: float  # power spectral density at the peak [unit^2/Hz]
    amplitude: float  # sinusoid amplitude estimate from the peak's power [unit]
    name: str  # e.g. "800.0 Hz" or "91.7 Hz (1x shaft, 5500 rpm)"

    def to_dict(self) -> dict[str, Any]:
        return {"freq_hz": _jf(self.freq_hz), "psd": _jf(self.psd),
                "amplitude": _jf(self.amplitude), "name": self.name}


@dataclass
class Spectrum:
    """Welch power spectral density of one input channel (Hann window, 50 % overlap)."""

    channel: str
    unit: str
    sample_rate_hz: float
    segments: int
    freqs_hz: np.ndarray
    psd: np.ndarray  # [unit^2/Hz], one-sided
    peaks: list[Peak]


@dataclass
class Zoom:
    """Full-resolution samples around one moment (the first alarm, or the smallest gap)."""

    reason: str
    t_mark_s: float  # the moment (s since the bag's start)
    t_s: np.ndarray
    gap_m: np.ndarray
    z0_m: np.ndarray  # rotor face axial displacement fed to the twin [m]
    separation_m: np.ndarray  # rotor ring lift-off or stator separation [m]


@dataclass
class AnalysisResult:
    """What :func:`analyze_bag` found; :meth:`to_dict` is the ``--json`` document."""

    bags: list[str]
    preset: str
    seal_file: str
    model: str
    model_type: str
    topics: dict[str, str | None]
    start_time_s: float  # epoch measurement time of the first sample (the time origin)
    duration_s: float  # measurement time covered (first to last sample + one period)
    bag_start_ns: int | None
    bag_end_ns: int | None
    blocks: int
    samples_in: int
    samples_processed: int
    samples_rejected: int
    samples_missing: int
    channels: dict[str, dict[str, Any]]
    gap_min_m: float
    gap_max_m: float
    gap_mean_m: float
    gap_min_time_s: float
    equilibrium_gap_m: float
    contact_gap_m: float
    separation_name: str  # "rotor ring lift-off", "stator ring separation" or ""
    separation_max_m: float
    alarms: list[AlarmEpisode]
    events: int
    reinitialisations: int
    model_faults: int
    lost: list[dict[str, Any]]
    damage: str  # the BagCorrupt message ("" when the bag was read completely)
    notes: list[str]
    scenario: dict[str, Any] | None
    setpoints: dict[str, dict[str, Any]]
    speed_rpm: float
    wall_s: float  # wall time of the analysis proper [s]
    setup_s: float = 0.0  # wall time to load the seal and build its model [s]
    out: str | None = None
    gap: Envelope | None = None
    separation: Envelope | None = None
    z0: Envelope | None = None
    block_table: dict[str, np.ndarray] = field(default_factory=dict)
    spectra: list[Spectrum] = field(default_factory=list)
    zoom_alarm: Zoom | None = None
    zoom_min_gap: Zoom | None = None

    @property
    def damaged(self) -> bool:
        """Part of the bag could not be read (the readable part was analysed)."""
        return bool(self.lost)

    def alarm_kinds(self, min_level: str = "ALERT") -> set[str]:
        """Kinds of the alarms raised at ``min_level`` or above."""
        rank = {"ALERT": 1, "DANGER": 2}
        return {a.kind for a in self.alarms if rank[a.level] >= rank[min_level]}

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of ``seal-monitor analyze --json``."""
        return {
            "bags": list(self.bags),
            "preset": self.preset,
            "seal_file": self.seal_file or None,
            "model": self.model,
            "model_type": self.model_type,
            "topics": dict(self.topics),
            "axial_only": self.topics.get("angle") is None,
            "start_time_s": self.start_time_s,
            "duration_s": _jf(self.duration_s),
            "blocks": self.blocks,
            "samples_in": self.samples_in,
            "samples_processed": self.samples_processed,
            "samples_rejected": self.samples_rejected,
            "samples_missing": self.samples_missing,
            "channels": self.channels,
            "gap_min_m": _jf(self.gap_min_m),
            "gap_max_m": _jf(self.gap_max_m),
            "gap_mean_m": _jf(self.gap_mean_m),
            "gap_min_time_s": _jt(self.gap_min_time_s),
            "equilibrium_gap_m": _jf(self.equilibrium_gap_m),
            "contact_gap_m": _jf(self.contact_gap_m),
            "separation": {"name": self.separation_name or None,
                           "max_m": _jf(self.separation_max_m)},
            "alarms": [a.to_dict() for a in self.alarms],
            "alarm_kinds": sorted(self.alarm_kinds()),
            "events": self.events,
            "reinitialisations": self.reinitialisations,
            "model_faults": self.model_faults,
            "damaged": self.damaged,
            "lost": self.lost,
            "damage": self.damage or None,
            "notes": list(self.notes),
            "dominant_frequencies": {
                s.channel: [p.to_dict() for p in s.peaks] for s in self.spectra
            },
            "scenario": self.scenario,
            "wall_s": round(self.wall_s, 3),
            "setup_s": round(self.setup_s, 3),
            "real_time_factor": _jf(self.duration_s / self.wall_s) if self.wall_s > 0 else None,
            "out": self.out,
        }


def _jt(x: float | None) -> float | None:
    """A time for JSON: s since the start, to 0.1 us (an epoch-based float64 carries about
    0.2 us anyway)."""
    v = _jf(x)
    return None if v is None else round(v, 7)


def _jf(x: float | None) -> float | None:
    """A float for JSON (NaN/inf become None)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


# ------------------------------------------------------------------------------------------------
# Bounded accumulators
# ------------------------------------------------------------------------------------------------
# Their caps bound what a long bag adds to analyze's memory (bench/bench_analyze.py): 40 bytes
# per envelope bin (three envelopes: gap, separation, input) and 64 bytes per block-table row,
# held twice while the result is assembled. 32768 bins still give a figure 10x more bins than
# it has pixels; 65536 rows keep every 20 ms block of the first 22 minutes. (With the earlier
# 1 << 17 bins and 1 << 19 rows a 60-minute bag added 41 MB to the peak RSS, and a bag of
# 3 hours or more would add about 100 MB.)
ENVELOPE_MAX_BINS = 1 << 15
BLOCK_TABLE_MAX_ROWS = 1 << 16


@dataclass
class _BinPlan:
    """The time bins of one block's samples (see :func:`_bin_plan`)."""

    bin_s: float
    size: int
    starts: np.ndarray  # index of the first sample of each run of samples in one bin
    keys: list[int]  # the bin of each run
    counts: list[int]  # samples in each run


def _run_starts(b: np.ndarray) -> np.ndarray:
    """Where each run of equal values of ``b`` starts (the first at 0)."""
    return np.concatenate((_ZERO_START, np.flatnonzero(b[1:] != b[:-1]) + 1))


def _run_counts(starts: np.ndarray, size: int) -> list[int]:
    """Lengths of the runs starting at ``starts`` in ``size`` samples."""
    s = starts.tolist()
    s.append(size)
    return [s[k + 1] - s[k] for k in range(len(s) - 1)]


def _bin_plan(t_rel: np.ndarray, bin_s: float) -> _BinPlan:
    """The bins of finite, nondecreasing times ``t_rel`` as :meth:`_EnvelopeAcc.add` cuts
    them (``floor(t / bin_s)``)."""
    n = int(t_rel.size)
    q = t_rel / bin_s
    b0 = math.floor(q[0])
    b1 = math.floor(q[-1])
    if b1 == b0:
        return _BinPlan(bin_s, n, _ZERO_START, [b0], [n])
    if not 0 < b1 - b0 <= 64:  # (not nondecreasing, or many bins: the general way)
        b = np.floor(q).astype(np.int64)
        starts = _run_starts(b)
        return _BinPlan(bin_s, n, starts, b[starts].tolist(), _run_counts(starts, n))
    # q is nondecreasing: floor(q) >= k from the first q >= k on (k an integer)
    bounds = [0, *np.searchsorted(q, np.arange(b0 + 1, b1 + 1, dtype=np.float64)).tolist(), n]
    starts, keys, counts = [], [], []
    for j in range(len(bounds) - 1):
        c = bounds[j + 1] - bounds[j]
        if c:  # bins without a sample have no run
            starts.append(bounds[j])
            keys.append(b0 + j)
            counts.append(c)
    return _BinPlan(bin_s, n, np.array(starts, dtype=np.intp), keys, counts)


_ZERO_START = np.zeros(1, dtype=np.intp)
_ZERO_START.flags.writeable = False


class _EnvelopeAcc:
    """Min/max/sum/count per time bin; neighbouring bins merge when there are too many."""

    def __init__(self, bin_s: float = 0.01, max_bins: int = ENVELOPE_MAX_BINS) -> None:
        self.bin_s = float(bin_s)
        self.max_bins = int(max_bins)
        self.idx = array("q")
        self.vmin = array("d")
        self.vmax = array("d")
        self.vsum = array("d")
        self.n = array("q")

    def add(self, t_rel: np.ndarray, v: np.ndarray, plan: _BinPlan | None = None) -> None:
        """Samples ``v`` at times ``t_rel`` [s since start], in time order (NaN ignored).

        ``plan``: the bins of ``t_rel`` (:func:`_bin_plan`, all times finite), shared by the
        envelopes of one block; used when it has this envelope's bin width and ``v`` is all
        finite (the same bins, sums and counts as without it)."""
        if (plan is not None and plan.bin_s == self.bin_s and v.size == plan.size
                and v.flags.c_contiguous):
            starts = plan.starts
            mins = np.minimum.reduceat(v, starts).tolist()
            maxs = np.maximum.reduceat(v, starts).tolist()
            # NaN propagates through minimum/maximum and an infinity is a min or max: finite
            # extremes mean every sample is finite (an overflow only takes the general path)
            if math.isfinite(sum(mins) + sum(maxs)):
                self._append(plan.keys, mins, maxs, np.add.reduceat(v, starts).tolist(),
                             plan.counts)
                return
        ok = np.isfinite(v) & np.isfinite(t_rel)
        if not ok.any():
            return
        t = t_rel[ok]
        x = v[ok]
        b = np.floor(t / self.bin_s).astype(np.int64)
        starts = _run_starts(b)
        self._append(b[starts].tolist(), np.minimum.reduceat(x, starts).tolist(),
                     np.maximum.reduceat(x, starts).tolist(),
                     np.add.reduceat(x, starts).tolist(), _run_counts(starts, x.size))

    def _append(self, keys: list[int], mins: list[float], maxs: list[float],
                sums: list[float], counts: list[int]) -> None:
        """Runs of samples in consecutive bins ``keys``: only the first can continue the last
        bin held (neighbouring runs are in different bins)."""
        idx = self.idx
        vmin, vmax, vsum, cnt = self.vmin, self.vmax, self.vsum, self.n
        first = 0
        if idx and idx[-1] == keys[0]:
            # min(held, new) / max(held, new): the new value only when strictly beyond
            if mins[0] < vmin[-1]:
                vmin[-1] = mins[0]
            if maxs[0] > vmax[-1]:
                vmax[-1] = maxs[0]
            vsum[-1] += sums[0]
            cnt[-1] += counts[0]
            first = 1
        for k in range(first, len(keys)):
            idx.append(keys[k])
            vmin.append(mins[k])
            vmax.append(maxs[k])
            vsum.append(sums[k])
            cnt.append(counts[k])
        if len(idx) > self.max_bins:
            self._coarsen()

    def _coarsen(self) -> None:
        idx = np.frombuffer(self.idx, np.int64) // 2
        vmin = np.frombuffer(self.vmin, np.float64)
        vmax = np.frombuffer(self.vmax, np.float64)
        vsum = np.frombuffer(self.vsum, np.float64)
        n = np.frombuffer(self.n, np.int64)
        starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
        new = (idx[starts], np.minimum.reduceat(vmin, starts), np.maximum.reduceat(vmax, starts),
               np.add.reduceat(vsum, starts), np.add.reduceat(n, starts))
        self.idx = array("q", new[0].tobytes())
        self.vmin = array("d", new[1].tobytes())
        self.vmax = array("d", new[2].tobytes())
        self.vsum = array("d", new[3].tobytes())
        self.n = array("q", new[4].tobytes())
        self.bin_s *= 2.0

    def result(self) -> Envelope:
        n = np.frombuffer(self.n, np.int64).astype(np.float64) if self.n else np.zeros(0)
        return Envelope(
            bin_s=self.bin_s,
            t_s=np.frombuffer(self.idx, np.int64).astype(np.float64) * self.bin_s
            if self.idx else np.zeros(0),
            vmin=np.array(self.vmin, dtype=np.float64),
            vmax=np.array(self.vmax, dtype=np.float64),
            vmean=np.array(self.vsum, dtype=np.float64) / np.maximum(n, 1.0),
        )


class _BlockTable:
    """Per-block summaries (one row per processed axial block; pairs merge past a limit)."""

    FIELDS = ("t_s", "samples", "rejected", "gap_min_m", "gap_max_m", "gap_mean_m",
              "separation_max_m", "contact_fraction")

    def __init__(self, max_rows: int = BLOCK_TABLE_MAX_ROWS) -> None:
        self.max_rows = max_rows
        self.cols = {f: array("d") for f in self.FIELDS}
        self.rows = 0

    def add(self, **row: float) -> None:
        self.add_row(*(row[f] for f in self.FIELDS))

    def add_row(self, *values: float) -> None:
        """One row, the values in the order of :attr:`FIELDS`."""
        cols = self.cols
        for f, v in zip(self.FIELDS, values, strict=True):
            cols[f].append(float(v))
        self.rows += 1
        if self.rows > self.max_rows:
            self._merge_pairs()

    def _merge_pairs(self) -> None:
        c = {f: np.frombuffer(self.cols[f], np.float64) for f in self.FIELDS}
        m = (self.rows // 2) * 2
        if m == 0:
            return

        def pair(x: np.ndarray, how: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
            return np.concatenate([how(x[:m].reshape(-1, 2)), x[m:]])

        n = c["samples"]
        w = np.where(n > 0, n, 1.0)
        new = {
            "t_s": pair(c["t_s"], lambda a: a[:, 0]),
            "samples": pair(n, lambda a: a.sum(axis=1)),
            "rejected": pair(c["rejected"], lambda a: a.sum(axis=1)),
            "gap_min_m": pair(c["gap_min_m"], lambda a: np.nanmin(a, axis=1)),
            "gap_max_m": pair(c["gap_max_m"], lambda a: np.nanmax(a, axis=1)),
            "gap_mean_m": pair(c["gap_mean_m"] * w, lambda a: a.sum(axis=1))
            / pair(w, lambda a: a.sum(axis=1)),
            "separation_max_m": pair(c["separation_max_m"], lambda a: np.nanmax(a, axis=1)),
            "contact_fraction": pair(c["contact_fraction"] * w, lambda a: a.sum(axis=1))
            / pair(w, lambda a: a.sum(axis=1)),
        }
        self.cols = {f: array("d", np.ascontiguousarray(new[f]).tobytes()) for f in self.FIELDS}
        self.rows = len(self.cols["t_s"])

    def result(self) -> dict[str, np.ndarray]:
        return {f: np.array(self.cols[f], dtype=np.float64) for f in self.FIELDS}


class _Welch:
    """Streamed Welch PSD (Hann window, 50 % overlap, mean removed per segment)."""

    def __init__(self, nperseg: int = 4096) -> None:
        self.nperseg = int(nperseg)
        # the samples not yet in a complete segment: the first _fill of _store
        self._store = np.zeros(0)
        self._fill = 0
        self.acc: np.ndarray | None = None
        self.segments = 0
        self.fs: float | None = None
        self.skipped = 0
        self._win: np.ndarray | None = None

    @property
    def buf(self) -> np.ndarray:
        """The samples waiting for the next segment."""
        return self._store[: self._fill]

    def add(self, x: np.ndarray, fs: float) -> None:
        if self.fs is None:
            self.fs = float(fs)
        elif abs(fs - self.fs) > 1e-6 * self.fs:
            self.skipped += x.size  # another rate: not mixed into one spectrum
            return
        fin = np.isfinite(x)
        if not fin.all():
            x = x[fin]
        end = self._fill + x.size
        if end > self._store.size:
            store = np.empty(max(end, self.nperseg + max(x.size, self.nperseg // 2)))
            store[: self._fill] = self._store[: self._fill]
            self._store = store
        self._store[self._fill:end] = x
        self._fill = end
        if end < self.nperseg:
            return
        step = self.nperseg // 2
        pos = 0
        while end - pos >= self.nperseg:
            self._segment(self._store[pos:pos + self.nperseg])
            pos += step
        self._store[: end - pos] = self._store[pos:end]  # numpy copies overlapping ranges safely
        self._fill = end - pos

    def _window(self, n: int) -> np.ndarray:
        win = self._win
        if win is None or win.size != n:
            win = np.hanning(n + 1)[:-1] if n > 1 else np.ones(1)
            self._win = win
        return win

    def _segment(self, seg: np.ndarray) -> None:
        win = self._window(seg.size)
        spec = np.abs(np.fft.rfft((seg - seg.mean()) * win)) ** 2
        if self.acc is None or self.acc.size != spec.size:
            self.acc = spec
            self.segments = 1
        else:
            self.acc += spec
            self.segments += 1

    def result(self, channel: str, unit: str, shaft_hz: float) -> Spectrum | None:
        if self.fs is None:
            return None
        if self.acc is None:  # shorter than one segment: one segment of what there is
            n = 1 << int(math.floor(math.log2(max(self.buf.size, 1))))
            if n < 64:
                return None
            self.nperseg = n
            self._segment(self.buf[:n])
        assert self.acc is not None
        n = (self.acc.size - 1) * 2
        win = np.hanning(n + 1)[:-1]
        psd = self.acc / self.segments / (self.fs * float(np.sum(win**2)))
        psd[1:-1] *= 2.0
        freqs = np.fft.rfftfreq(n, 1.0 / self.fs)
        peaks = _peaks(freqs, psd, self.fs / n, shaft_hz)
        return Spectrum(channel, unit, self.fs, self.segments, freqs, psd, peaks)


def _peaks(freqs: np.ndarray, psd: np.ndarray, df: float, shaft_hz: float,
           n_max: int = 5) -> list[Peak]:
    """The strongest spectral lines, named in Hz and as shaft orders where they match one.

    A line counts when it stands 10x above the spectrum's median (the broadband floor: white
    probe noise has no lines), above 1e-6 of the strongest line (not a leakage skirt), and
    out of its surroundings by half its height (prominence).
    """
    if psd.size < 8:
        return []
    p = psd.copy()
    p[:2] = 0.0  # DC and the first bin (offsets, drift, leakage of a trend): not a vibration
    top = float(p.max())
    if not top > 0.0:
        return []
    floor = float(np.median(p[1:]))
    idx, proms = _find_peaks(p, max(10.0 * floor, 1e-6 * top))
    keep = [i for i, prom in zip(idx, proms, strict=True) if prom >= 0.5 * p[i]]
    out: list[Peak] = []
    for i in sorted(keep, key=lambda i: -p[i])[:n_max]:
        f = float(freqs[i])
        if 0 < i < p.size - 1 and p[i - 1] > 0 and p[i + 1] > 0:  # parabolic interpolation
            a, b, c = np.log(p[i - 1]), np.log(p[i]), np.log(p[i + 1])
            den = a - 2 * b + c
            if den < 0:
                f += 0.5 * (a - c) / den * df
        # power in the line's bins (Hann main lobe) -> amplitude of an equivalent sinusoid
        lo, hi = max(i - 2, 1), min(i + 3, p.size)
        amp = math.sqrt(2.0 * float(np.sum(p[lo:hi])) * df)
        name = f"{f:.1f} Hz"
        if shaft_hz > 0:
            k = round(f / shaft_hz)
            if 1 <= k <= 20 and abs(f - k * shaft_hz) <= max(1.5 * df, 0.01 * f):
                name += f" ({k}x shaft, {shaft_hz * 60:.0f} rpm)"
        out.append(Peak(f, float(psd[i]), amp, name))
    return out


def _find_peaks(x: np.ndarray, height: float) -> tuple[list[int], list[float]]:
    """``scipy.signal.find_peaks(x, height=height, prominence=0.0)``: the peaks (local maxima,
    the middle of a plateau, at least ``height``) and their prominences, computed as scipy
    computes them (importing scipy.signal would take about a second).

    A local maximum: samples of one value with a smaller sample on either side. Prominence:
    the peak's height above the higher of its two bases, each the lowest sample between the
    peak and the nearest sample that is higher (or not comparable: NaN), or the end."""
    v = x.tolist()
    peaks = []
    i, i_max = 1, len(v) - 1
    while i < i_max:
        if v[i - 1] < v[i]:
            ahead = i + 1
            while ahead < i_max and v[ahead] == v[i]:
                ahead += 1
            if v[ahead] < v[i]:
                peaks.append((i + ahead - 1) // 2)
                i = ahead
        i += 1
    idx: list[int] = []
    proms: list[float] = []
    for k in peaks:
        xp = v[k]
        if not height <= xp:
            continue
        stop = np.flatnonzero(~(x[:k] <= xp))  # where the walk to the left ends
        left_min = float(x[(int(stop[-1]) + 1 if stop.size else 0):k + 1].min())
        stop = np.flatnonzero(~(x[k + 1:] <= xp))
        right_min = float(x[k:(k + 1 + int(stop[0]) if stop.size else x.size)].min())
        prom = xp - max(left_min, right_min)
        if 0.0 <= prom:
            idx.append(k)
            proms.append(prom)
    return idx, proms


class _ZoomAcc:
    """Keeps the last ``pre_s`` of blocks; on a trigger, collects ``post_s`` more."""

    def __init__(self, pre_s: float, post_s: float) -> None:
        self.pre_s = pre_s
        self.post_s = post_s
        self.recent: deque[tuple[np.ndarray, ...]] = deque()
        self.captured: list[tuple[np.ndarray, ...]] | None = None
        self.t_mark: float = math.nan
        self.reason = ""
        self.collecting = False

    def add(self, block: tuple[np.ndarray, ...]) -> None:
        t = block[0]
        if t.size == 0:
            return
        self.recent.append(block)
        while len(self.recent) > 1 and self.recent[1][0][0] <= t[-1] - self.pre_s:
            self.recent.popleft()
        if self.collecting and self.captured is not None:
            self.captured.append(block)
            if t[-1] >= self.t_mark + self.post_s:
                self.collecting = False

    def trigger(self, t_mark: float, reason: str) -> None:
        """Capture around ``t_mark`` (the current block must already have been added)."""
        self.captured = list(self.recent)
        self.t_mark = t_mark
        self.reason = reason
        self.collecting = True
        if self.captured and self.captured[-1][0][-1] >= t_mark + self.post_s:
            self.collecting = False

    def result(self) -> Zoom | None:
        if not self.captured:
            return None
        cols = [np.concatenate([b[k] for b in self.captured]) for k in range(4)]
        keep = (cols[0] >= self.t_mark - self.pre_s) & (cols[0] <= self.t_mark + self.post_s)
        return Zoom(self.reason, self.t_mark, *(c[keep] for c in cols))


# ------------------------------------------------------------------------------------------------
# The analysis
# ------------------------------------------------------------------------------------------------
def contact_gap_m(mon: SealMonitor) -> float:
    """Gap at which asperity contact of the faces sets in [m] (0 for a contact seal)."""
    return mon.contact_gap_m


def _stamp_s(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _samples(msg: Any) -> np.ndarray:
    return np.asarray(msg.samples, dtype=np.float64)


def _namespace_of(topic: str) -> str:
    """The namespace a node would run in to subscribe ``topic`` as rotor/axial_displacement."""
    suffix = "/" + AXIAL_TOPIC
    return topic[: -len(suffix)] if topic.endswith(suffix) else ""


def _resolve(src: BagSource, axial_topic: str, angle_topic: str | None, angle_explicit: bool,
             notes: list[str]) -> tuple[str, str | None]:
    if not src.waveform_topics():
        src.check_topics(None, msgtype=WAVEFORM)  # raises BagTopicMissing listing the holdings
    try:
        axial = src.check_topics([axial_topic], msgtype=WAVEFORM)[0]
    except BagTopicMissing as err:
        wave = ", ".join(src.waveform_topics())
        raise BagTopicMissing(
            f"{err} (its Waveform topics: {wave}; choose one with --axial-topic)",
            missing=err.missing, available=err.available) from None
    angle = None
    if angle_topic:
        try:
            angle = src.check_topics([angle_topic], msgtype=WAVEFORM)[0]
        except BagTopicMissing:
            if angle_explicit:
                raise
            notes.append(f"no {angle_topic} topic: analysed axial-only (as the node with "
                         "use_angle:=false)")
    if angle == axial:
        raise BagTopicMissing(f"the axial and angle topics are both {axial}",
                              missing=[angle_topic or ""], available={})
    return axial, angle


def analyze_bag(
    paths: str | Path | Sequence[str | Path],
    *,
    preset: str = "",
    seal_file: str = "",
    axial_topic: str = AXIAL_TOPIC,
    angle_topic: str | None = ANGLE_TOPIC,
    angle_explicit: bool = False,
    config: MonitorConfig | None = None,
    out: str | Path | None = None,
    overwrite: bool = False,
    progress: Callable[[float, float], None] | None = None,
    on_output: Callable[[MonitorOutput], None] | None = None,
    trace_bin_s: float = 0.01,
    zoom_pre_s: float = 0.1,
    zoom_post_s: float = 0.25,
    welch_nperseg: int = 4096,
) -> AnalysisResult:
    """Run the seal twin over the ``Waveform`` topics of one or several bags at full speed.

    ``paths``: bag(s), merged in time order. ``preset`` or ``seal_file`` chooses the seal (the
    node's default preset when neither is given). ``axial_topic`` / ``angle_topic``: names as
    recorded or relative (``rotor/angle`` matches ``/ns/rotor/angle``); ``angle_topic=None``
    runs axial-only (as the node with ``use_angle:=false``); a missing default angle topic
    also runs axial-only, a missing ``angle_explicit`` one is an error. ``config``: the
    monitor's settings (defaults: the node's). ``out``: write a result bag there (inputs copied,
    ``seal/gap``, ``seal/alarms``, ``seal/alarm_state``, ``/diagnostics``; mcap).
    ``progress(fraction, measurement_s)`` is called now and then; ``on_output`` gets every
    :class:`MonitorOutput` (for tests; the analysis itself keeps none).

    Raises :class:`seal_monitor.bags.BagError` subclasses for bags it cannot analyse at all
    (not found, not a bag, nothing readable, topics missing, other message types) and
    ``ValueError`` (``PresetError``) for a bad seal. A bag that is damaged part-way is analysed
    as far as it can be read: the result's ``lost`` / ``damage`` say what was lost.
    """
    setup0 = time.perf_counter()
    if not preset and not seal_file:
        preset = DEFAULT_PRESET
    spec = load_spec(preset if not seal_file else "", seal_file)
    cfg = config or MonitorConfig()
    if angle_topic is None:
        cfg.use_angle = False
    notes: list[str] = []
    three = spec.model_type == "three_mass"
    contact = spec.model_type == "contact_single"
    sep_name = "rotor ring lift-off" if three else ("stator ring separation" if contact else "")
    speed_rpm = float(spec.get("operating_point.speed_rpm", 0.0) or 0.0)

    paths_list = [paths] if isinstance(paths, (str, Path)) else list(paths)
    src = BagSource(paths_list)
    src.open()
    writer: ResultBagWriter | None = None
    try:
        axial, angle = _resolve(src, axial_topic, angle_topic if cfg.use_angle else None,
                                angle_explicit, notes)
        if angle is None:
            # no angle in the bag: analyse as a node configured axial-only (use_angle false),
            # which processes each axial block at once instead of waiting for an angle
            cfg.use_angle = False
        mon = SealMonitor(spec, cfg)
        wall0 = time.perf_counter()
        desc = src.describe()
        scenario = desc.scenario
        start_ns, end_ns = desc.start_ns, desc.end_ns
        span_ns = (end_ns - start_ns) if start_ns is not None and end_ns is not None else 0
        if scenario is not None and scenario.speed_rpm > 0:
            speed_rpm = scenario.speed_rpm
        topics_info = src.topics
        ns = _namespace_of(axial)
        node_fqn = f"{ns}/{NODE_NAME}" if ns else f"/{NODE_NAME}"
        if out is not None:
            writer = ResultBagWriter(out, overwrite=overwrite, custom_data={
                "seal_monitor.generator": "seal-monitor analyze",
                "seal_monitor.analysis": _json({"bags": [str(p) for p in paths_list],
                                                "preset": preset, "seal_file": seal_file,
                                                "axial": axial, "angle": angle}),
            })
            for name in (axial, angle):
                if name:
                    writer.add_topic(name, WAVEFORM, qos=topics_info[name].qos or None)
            gap_topic = qualify_topic(GAP_TOPIC, ns)
            alarms_topic = qualify_topic(ALARMS_TOPIC, ns)
            state_topic = qualify_topic(STATE_TOPIC, ns)
            writer.add_topic(gap_topic, GAP_PREDICTION)
            writer.add_topic(alarms_topic, SEAL_ALARM)
            writer.add_topic(state_topic, ALARM_STATE)
            writer.add_topic(DIAG_TOPIC, DIAGNOSTIC_ARRAY)

        eq = mon.equilibrium_gap_m
        acc = _State(trace_bin_s, zoom_pre_s, zoom_post_s, welch_nperseg)
        origin: float | None = None
        state_version = -1
        last_log_ns = start_ns or 0
        last_progress = 0.0

        def write_state(log_ns: int) -> None:
            nonlocal state_version
            if mon.alarms.version == state_version:  # unchanged: no snapshot needed
                return
            st = mon.alarms.standing()
            state_version = st.version
            if writer is not None:
                writer.write(state_topic, outputs.alarm_state(st), msgtype=ALARM_STATE,
                             log_time_ns=log_ns)

        def emit_events(events: list[AlarmEvent], log_ns: int) -> None:
            for ev in events:
                acc.event(mon, ev, origin or 0.0)
                if writer is not None:
                    writer.write(alarms_topic, outputs.seal_alarm(ev), msgtype=SEAL_ALARM,
                                 log_time_ns=log_ns)

        def emit(outs: list[MonitorOutput], log_ns: int) -> None:
            for o in outs:
                acc.output(mon, o, origin or 0.0, cfg, sep_name)
                if on_output is not None:
                    on_output(o)
                if writer is not None:
                    writer.write(gap_topic, outputs.gap_prediction(mon, o),
                                 msgtype=GAP_PREDICTION, log_time_ns=log_ns)
                emit_events(o.events, log_ns)
            emit_events(mon.take_events(), log_ns)
            write_state(log_ns)

        def tick(t_s: float, diag: bool) -> None:
            t_ns = round(t_s * 1e9)
            emit_events(mon.tick(t_s), t_ns)
            write_state(t_ns)
            if diag and writer is not None:
                writer.write(DIAG_TOPIC, _diagnostics(mon, t_s, node_fqn),
                             msgtype=DIAGNOSTIC_ARRAY, log_time_ns=t_ns)

        clock = _TickClock()

        write_state(start_ns or 0)  # the node publishes its (empty) standing alarms at start
        names = [n for n in (axial, angle) if n]
        t_end = -math.inf
        for m in src.messages(names, msgtype=WAVEFORM, on_corrupt="record"):
            msg = m.msg
            t0 = _stamp_s(msg)
            x = _samples(msg)
            fs = float(msg.sample_rate_hz)
            if origin is None and math.isfinite(t0):
                origin = t0
            blk_end = t0 + (x.size - 1) / fs if x.size and fs > 0 and math.isfinite(fs) else t0
            if math.isfinite(blk_end):
                t_end = max(t_end, blk_end + (1.0 / fs if fs > 0 else 0.0))
                for t_tick, diag in clock.until(blk_end):
                    tick(t_tick, diag)
            if writer is not None:
                _copy_input(writer, m)
            if m.topic == axial:
                acc.input(t0, x, fs, "axial", cfg)
                emit(mon.push_axial(t0, fs, x, msg.header.frame_id), m.log_time_ns)
            else:
                acc.input(t0, x, fs, "angle", cfg)
                emit(mon.push_angle(t0, fs, x), m.log_time_ns)
            last_log_ns = m.log_time_ns
            if progress is not None and span_ns > 0:
                now = time.perf_counter()
                if now - last_progress > 0.1:
                    last_progress = now
                    progress(min(max((m.log_time_ns - (start_ns or 0)) / span_ns, 0.0), 1.0),
                             (t_end - origin) if origin is not None else 0.0)
        emit(mon.flush(), last_log_ns)
        corruption: BagCorrupt | None = src.corruption
        if writer is not None:
            writer.close()
            writer = None
        if progress is not None:
            progress(1.0, (t_end - origin) if origin is not None else 0.0)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        src.close()

    if origin is None:
        raise BagTopicMissing(
            f"{', '.join(str(p) for p in paths_list)}: no readable {axial} message"
            + (f" ({corruption})" if corruption is not None else ""),
            missing=[axial], available={})

    episodes = acc.finish_alarms(mon, origin)
    diag = mon.diagnostics()
    chans = {ch: {k: diag[ch][k] for k in ("samples_received", "samples_processed",
                                           "samples_rejected", "samples_missing", "blocks",
                                           "blocks_rejected", "sample_rate_hz")}
             for ch in ("axial", "angle")}
    for ch in chans.values():
        if isinstance(ch["sample_rate_hz"], float) and not math.isfinite(ch["sample_rate_hz"]):
            ch["sample_rate_hz"] = None
    lost = []
    if corruption is not None:
        t0_ns = start_ns
        for x in corruption.lost:
            lost.append(_lost_dict(x, t0_ns))
    spectra = [s for s in (acc.welch["axial"].result("axial", "m", speed_rpm / 60.0),
                           acc.welch["angle"].result("angle", "rad", speed_rpm / 60.0)
                           if angle else None) if s is not None]
    notes.extend(dict.fromkeys(mon.notes))
    return AnalysisResult(
        bags=[str(p) for p in paths_list],
        preset=spec.name if not seal_file else spec.name,
        seal_file=str(seal_file) if seal_file else "",
        model=mon.model_name,
        model_type=spec.model_type,
        topics={"axial": axial, "angle": angle},
        start_time_s=origin,
        duration_s=t_end - origin,
        bag_start_ns=start_ns,
        bag_end_ns=end_ns,
        blocks=acc.blocks,
        samples_in=sum(c["samples_received"] for c in chans.values()),
        samples_processed=sum(c["samples_processed"] for c in chans.values()),
        samples_rejected=sum(c["samples_rejected"] for c in chans.values()),
        samples_missing=sum(c["samples_missing"] for c in chans.values()),
        channels=chans,
        gap_min_m=acc.gap_min,
        gap_max_m=acc.gap_max,
        gap_mean_m=acc.gap_sum / acc.gap_n if acc.gap_n else math.nan,
        gap_min_time_s=acc.gap_min_t,
        equilibrium_gap_m=eq,
        contact_gap_m=contact_gap_m(mon),
        separation_name=sep_name,
        separation_max_m=acc.sep_max if sep_name else math.nan,
        alarms=episodes,
        events=acc.n_events,
        reinitialisations=mon.reinitialisations,
        model_faults=mon.model_faults,
        lost=lost,
        damage=str(corruption) if corruption is not None else "",
        notes=notes,
        scenario=scenario.to_dict() if scenario is not None else None,
        setpoints={aid: sp.to_dict() for aid, sp in mon.alarms.setpoints.items()},
        speed_rpm=speed_rpm,
        wall_s=time.perf_counter() - wall0,
        setup_s=wall0 - setup0,
        out=str(out) if out is not None else None,
        gap=acc.env_gap.result(),
        separation=acc.env_sep.result() if sep_name else None,
        z0=acc.env_z0.result(),
        block_table=acc.table.result(),
        spectra=spectra,
        zoom_alarm=acc.zoom_alarm.result(),
        zoom_min_gap=acc.zoom_min.result(),
    )


class _TickClock:
    """The node's timers in measurement time: a tick every :data:`TICK_PERIOD_S` (the node's
    staleness / shelving timer) and /diagnostics on every whole :data:`DIAG_PERIOD_S`."""

    def __init__(self) -> None:
        self.base: float | None = None
        self.k = 0
        self.per_diag = round(DIAG_PERIOD_S / TICK_PERIOD_S)

    def until(self, t_s: float) -> list[tuple[float, bool]]:
        """The ticks due up to measurement time ``t_s`` (each once), with whether /diagnostics
        is due at it; a jump back of more than a second restarts the schedule."""
        if self.base is None or t_s < self.base + (self.k - 1) * TICK_PERIOD_S - 1.0:
            self.base = float(math.floor(t_s))
            self.k = int(math.floor((t_s - self.base) / TICK_PERIOD_S)) + 1
        out = []
        while self.base + self.k * TICK_PERIOD_S <= t_s:
            out.append((self.base + self.k * TICK_PERIOD_S, self.k % self.per_diag == 0))
            self.k += 1
        return out


def _diagnostics(mon: SealMonitor, t_s: float, node_fqn: str) -> dict[str, Any]:
    """/diagnostics as the node publishes it (a new window each period)."""
    try:
        return outputs.diagnostics(mon, t_s, node_fqn, extra={"source": "seal-monitor analyze"},
                                   reset_window=True)
    except TypeError:  # an outputs module without window support
        return outputs.diagnostics(mon, t_s, node_fqn)


def _json(d: dict[str, Any]) -> str:
    import json  # noqa: PLC0415

    return json.dumps(d, sort_keys=True)


def _lost_dict(x: LostData, t0_ns: int | None) -> dict[str, Any]:
    def rel(ns: int | None) -> float | None:
        if ns is None or t0_ns is None:
            return None
        return (ns - t0_ns) / 1e9

    return {"bag": x.bag, "file": x.file, "reason": x.reason,
            "start": rel(x.start_ns), "end": rel(x.end_ns), "messages": x.messages,
            "topics": list(x.topics), "text": x.describe(t0_ns)}


def _copy_input(writer: ResultBagWriter, m: BagMessage) -> None:
    """Copy an input message (CDR byte for byte; other serializations re-encoded)."""
    if m.serialization == "cdr" and m.raw is not None:
        writer.write(m.topic, m, msgtype=WAVEFORM)
        return
    msg = m.msg
    writer.write_waveform(m.topic, stamp_to_ns(msg.header.stamp), msg.header.frame_id,
                          float(msg.sample_rate_hz), _samples(msg), log_time_ns=m.log_time_ns)


class _State:
    """Everything the analysis accumulates (bounded)."""

    def __init__(self, bin_s: float, pre_s: float, post_s: float, nperseg: int) -> None:
        self.env_gap = _EnvelopeAcc(bin_s)
        self.env_sep = _EnvelopeAcc(bin_s)
        self.env_z0 = _EnvelopeAcc(bin_s)
        self.table = _BlockTable()
        self.welch = {"axial": _Welch(nperseg), "angle": _Welch(nperseg)}
        self.zoom_alarm = _ZoomAcc(pre_s, post_s)
        self.zoom_min = _ZoomAcc(pre_s, post_s)
        self.blocks = 0
        self.gap_min = math.inf
        self.gap_max = -math.inf
        self.gap_min_t = math.nan
        self.gap_sum = 0.0
        self.gap_n = 0
        self.sep_max = 0.0
        self.n_events = 0
        self.episodes: list[AlarmEpisode] = []
        self.open: dict[str, AlarmEpisode] = {}
        self.pending_inputs: deque[tuple[float, np.ndarray]] = deque()
        self._last_vals: tuple[np.ndarray, dict[AlarmKind, np.ndarray]] | None = None
        # what the last block's monitored values are computed from, until they are needed
        self._vals_from: tuple[Any, ...] | None = None
        self._ramp_key: tuple[int, float] = (-1, math.nan)
        self._ramp = np.zeros(0)
        self._nan_key = -1
        self._nan = np.zeros(0)

    def input(self, t0: float, x: np.ndarray, fs: float, ch: str, cfg: MonitorConfig) -> None:
        c = cfg.axial if ch == "axial" else cfg.angle
        z = c.sign * c.scale * x + c.offset
        if ch == "axial":
            self.pending_inputs.append((t0, z))
        if x.size and math.isfinite(fs) and fs > 0:
            self.welch[ch].add(z, fs)

    def _times(self, n: int, fs: float) -> np.ndarray:
        """``np.arange(n) / fs`` (the same for every block of one size and rate)."""
        if self._ramp_key != (n, fs):
            self._ramp = np.arange(n) / fs
            self._ramp.flags.writeable = False
            self._ramp_key = (n, fs)
        return self._ramp

    def _nans(self, n: int) -> np.ndarray:
        """``np.full(n, nan)``, shared (read-only)."""
        if self._nan_key != n:
            self._nan = np.full(n, math.nan)
            self._nan.flags.writeable = False
            self._nan_key = n
        return self._nan

    def output(self, mon: SealMonitor, o: MonitorOutput, origin: float, cfg: MonitorConfig,
               sep_name: str) -> None:
        self.blocks += 1
        gap = o.gap_m
        n = gap.size
        if n == 0:
            return
        fs = o.sample_rate_hz if math.isfinite(o.sample_rate_hz) and o.sample_rate_hz > 0 else 1.0
        t_first = o.stamp_s - origin
        t = t_first + self._times(n, fs)
        res = o.result
        if sep_name == "stator ring separation" and res is not None:
            sep = np.full(n, math.nan)
            k = min(n, res.stator_separation_m.size)
            # result arrays cover the processed samples (the tail of the block)
            sep[n - k:] = res.stator_separation_m[-k:] if k else sep[n - k:]
            sep[~np.isfinite(gap)] = math.nan
        elif sep_name:
            sep = o.liftoff_m
        else:
            sep = self._nans(n)
        # the finite gap values: their min, max, sum (as gap[np.isfinite(gap)] gives them)
        lo = float(gap.min())
        hi = float(gap.max())
        if (math.isfinite(lo) and math.isfinite(hi) and gap.flags.c_contiguous
                and gap.dtype == np.float64):
            # NaN propagates and an infinity is the min or max: every value is finite
            g_sum = float(gap.sum())
            g_n = n
            g_mean = g_sum / n  # as g.mean(): the sum over the count
            new_min = lo < self.gap_min
            if new_min:
                i = int(np.argmin(gap))
                self.gap_min = float(gap[i])
                self.gap_min_t = float(t[i])
            self.gap_max = max(self.gap_max, hi)
            self.gap_sum += g_sum
            self.gap_n += g_n
        else:
            finite = np.isfinite(gap)
            if finite.any():
                g = gap[finite]
                i = int(np.argmin(np.where(finite, gap, np.inf)))
                new_min = float(gap[i]) < self.gap_min
                if new_min:
                    self.gap_min = float(gap[i])
                    self.gap_min_t = float(t[i])
                lo = float(g.min())
                hi = float(g.max())
                g_mean = float(g.mean())
                self.gap_max = max(self.gap_max, hi)
                self.gap_sum += float(g.sum())
                self.gap_n += int(g.size)
            else:
                new_min = False
                lo = hi = g_mean = math.nan
        if sep is self._nan:
            sep_hi = math.nan  # no separation in this model
        else:
            # the largest finite value (with the min and max finite, every value is)
            sep_hi = float(sep.max()) if sep.size else math.nan
            if not (math.isfinite(sep_hi) and math.isfinite(float(sep.min()))
                    and sep.flags.c_contiguous):
                sf = sep[np.isfinite(sep)]
                sep_hi = float(sf.max()) if sf.size else math.nan
            if math.isfinite(sep_hi):
                self.sep_max = max(self.sep_max, sep_hi)
        raw = self._input_for(o.stamp_s, n)
        plan = _bin_plan(t, self.env_gap.bin_s) if math.isfinite(t_first) else None
        self.env_gap.add(t, gap, plan)
        if sep is not self._nan:
            self.env_sep.add(t, sep, plan)
        self.env_z0.add(t, raw, plan)
        if res is not None and res.face_contact.size:
            face = res.face_contact
            # the mean of the flags: the count over the number (exact in float64)
            contact = (np.count_nonzero(face) / face.size if face.dtype == np.bool_
                       else float(np.mean(face)))
        else:
            contact = 0.0
        self.table.add_row(float(t[0]), n, o.samples_rejected, lo, hi, g_mean, sep_hi, contact)
        self._track_extremes(mon, o, t, gap)
        block = (t, gap, raw, sep)
        self.zoom_alarm.add(block)
        self.zoom_min.add(block)
        if new_min:
            self.zoom_min.trigger(self.gap_min_t, "smallest gap")

    def _track_extremes(self, mon: SealMonitor, o: MonitorOutput, t: np.ndarray,
                        gap: np.ndarray) -> None:
        """Monitored values of this block (the same :func:`monitored_values` call the monitor
        makes), to follow the extreme of each open alarm episode between its events. They
        are computed only when needed: with an alarm episode open, or for an alarm raised
        before the next block (:meth:`_values`)."""
        res = o.result
        self._last_vals = None
        self._vals_from = None
        if res is None or res.gap_m.size == 0:
            return
        self._vals_from = (mon.spec.model_type, mon.equilibrium_gap_m, mon.closing_force_n,
                           res, t, gap)
        if self.open:
            vals = self._values()
            assert vals is not None
            for ep in self.open.values():
                self._extend(mon, ep, vals[0], vals[1], -math.inf)

    def _values(self) -> tuple[np.ndarray, dict[AlarmKind, np.ndarray]] | None:
        """The last block's (times, monitored values), ``None`` when it had no result."""
        if self._vals_from is not None:
            model_type, heq, fc, res, t, gap = self._vals_from
            self._vals_from = None
            k = res.gap_m.size
            tt = t[-k:]
            bad = ~np.isfinite(gap[-k:])

            def masked(x: np.ndarray) -> np.ndarray:
                return np.where(bad, np.nan, x)

            vals = monitored_values(
                gap_min_m=masked(res.gap_m), gap_equilibrium_m=heq,
                gap_axial_m=masked(res.gap_axial_m), contact_force_n=masked(res.contact_force_n),
                closing_force_n=fc,
                rotor_ring_liftoff_m=masked(res.rotor_ring_liftoff_m)
                if model_type == "three_mass" else None,
                stator_separation_m=masked(res.stator_separation_m)
                if model_type == "contact_single" else None,
            )
            self._last_vals = (tt, vals)
        return self._last_vals

    def _extend(self, mon: SealMonitor, ep: AlarmEpisode, tt: np.ndarray,
                vals: dict[AlarmKind, np.ndarray], after_s: float) -> None:
        kind = AlarmKind[ep.kind]
        v = vals.get(kind)
        if v is None:
            return
        v = v[tt >= after_s]
        v = v[np.isfinite(v)]
        if not v.size:
            return
        sp = mon.alarms.setpoints.get(f"{ep.kind}.{ep.level}")
        low = sp is not None and sp.direction == "low"
        x = float(v.min()) if low else float(v.max())
        if not math.isfinite(ep.extreme):
            ep.extreme = x
        else:
            ep.extreme = min(ep.extreme, x) if low else max(ep.extreme, x)

    def _input_for(self, stamp_s: float, n: int) -> np.ndarray:
        """The converted axial samples of the block an output belongs to (outputs come out in
        the order the blocks went in)."""
        while self.pending_inputs:
            t0, z = self.pending_inputs.popleft()
            if t0 == stamp_s or (math.isnan(t0) and math.isnan(stamp_s)):
                return z if z.size == n else np.full(n, math.nan)
        return np.full(n, math.nan)

    def event(self, mon: SealMonitor, ev: AlarmEvent, origin: float) -> None:
        self.n_events += 1
        if ev.event == EventType.RAISED:
            ep = AlarmEpisode(
                alarm_id=ev.alarm_id, kind=AlarmKind(ev.kind).name, level=ev.level.name,
                channel=ev.channel, onset_s=ev.onset_s - origin, raised_s=ev.t_s - origin,
                cleared_s=None, extreme=ev.extreme_value, unit=ev.unit, setpoint=ev.setpoint,
                text=ev.text, latched=ev.latched, first_out=ev.first_out)
            self.episodes.append(ep)
            self.open[ev.alarm_id] = ep
            last = self._values()
            if last is not None:
                self._extend(mon, ep, last[0], last[1], ev.t_s - origin)
            if self.zoom_alarm.captured is None:
                self.zoom_alarm.trigger(ev.onset_s - origin if math.isfinite(ev.onset_s)
                                        else ev.t_s - origin,
                                        f"first alarm: {ev.alarm_id}")
        elif ev.event == EventType.CLEARED:
            ep = self.open.pop(ev.alarm_id, None)
            if ep is not None:
                ep.cleared_s = ev.t_s - origin
                ep.extreme = ev.extreme_value
        else:
            ep = self.open.get(ev.alarm_id)
            if ep is not None and math.isfinite(ev.extreme_value):
                ep.extreme = ev.extreme_value

    def finish_alarms(self, mon: SealMonitor, origin: float) -> list[AlarmEpisode]:
        standing = {r.alarm_id: r for r in mon.alarms.standing().alarms}
        for aid, ep in self.open.items():
            rec = standing.get(aid)
            if rec is not None:
                ep.first_out = rec.first_out
        return self.episodes
