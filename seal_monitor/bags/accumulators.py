"""The bounded accumulators of ``seal-monitor analyze``: what :func:`seal_monitor.bags.analyze.
analyze_bag` keeps of a bag of any length (nothing per sample of the whole bag).

- :class:`EnvelopeAcc`: min/max/mean of a quantity per time bin (10 ms by default; neighbouring
  bins merge past :data:`ENVELOPE_MAX_BINS`), with :func:`bin_plan` shared by the envelopes of
  one block;
- :class:`BlockTable`: one row per axial block (pairs merge past :data:`BLOCK_TABLE_MAX_ROWS`);
- :class:`Welch`: a streamed Welch spectrum of an input, its lines by :func:`spectral_peaks`;
- :class:`ZoomAcc`: full-resolution samples around one moment (first alarm, smallest gap);
- :class:`AnalysisState`: all of them for one analysis, fed the monitor's outputs and events,
  plus the alarm episodes and the gap/separation extremes.

Times are s since the bag's start; SI units (m, rad, s, Hz).
"""

from __future__ import annotations

import math
from array import array
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..twin.alarms import AlarmEvent, AlarmKind, EventType, monitored_values
from ..twin.monitor import MonitorConfig, MonitorOutput, SealMonitor
from .results import AlarmEpisode, Envelope, Peak, Spectrum, Zoom

__all__ = [
    "BLOCK_TABLE_MAX_ROWS", "ENVELOPE_MAX_BINS",
    "AnalysisState", "BinPlan", "BlockTable", "EnvelopeAcc", "Welch", "ZoomAcc",
    "bin_plan", "find_peaks", "spectral_peaks",
]

# Their caps bound what a long bag adds to analyze's memory (bench/bench_analyze.py): 40 bytes
# per envelope bin (three envelopes: gap, separation, input) and 64 bytes per block-table row,
# held twice while the result is assembled. 32768 bins still give a figure 10x more bins than
# it has pixels; 65536 rows keep every 20 ms block of the first 22 minutes. (With the earlier
# 1 << 17 bins and 1 << 19 rows a 60-minute bag added 41 MB to the peak RSS, and a bag of
# 3 hours or more would add about 100 MB.)
ENVELOPE_MAX_BINS = 1 << 15
BLOCK_TABLE_MAX_ROWS = 1 << 16


@dataclass
class BinPlan:
    """The time bins of one block's samples (see :func:`bin_plan`)."""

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


def bin_plan(t_rel: np.ndarray, bin_s: float) -> BinPlan:
    """The bins of finite, nondecreasing times ``t_rel`` as :meth:`EnvelopeAcc.add` cuts
    them (``floor(t / bin_s)``)."""
    n = int(t_rel.size)
    q = t_rel / bin_s
    b0 = math.floor(q[0])
    b1 = math.floor(q[-1])
    if b1 == b0:
        return BinPlan(bin_s, n, _ZERO_START, [b0], [n])
    if not 0 < b1 - b0 <= 64:  # (not nondecreasing, or many bins: the general way)
        b = np.floor(q).astype(np.int64)
        starts = _run_starts(b)
        return BinPlan(bin_s, n, starts, b[starts].tolist(), _run_counts(starts, n))
    # q is nondecreasing: floor(q) >= k from the first q >= k on (k an integer)
    bounds = [0, *np.searchsorted(q, np.arange(b0 + 1, b1 + 1, dtype=np.float64)).tolist(), n]
    starts, keys, counts = [], [], []
    for j in range(len(bounds) - 1):
        c = bounds[j + 1] - bounds[j]
        if c:  # bins without a sample have no run
            starts.append(bounds[j])
            keys.append(b0 + j)
            counts.append(c)
    return BinPlan(bin_s, n, np.array(starts, dtype=np.intp), keys, counts)


_ZERO_START = np.zeros(1, dtype=np.intp)
_ZERO_START.flags.writeable = False


class EnvelopeAcc:
    """Min/max/sum/count per time bin; neighbouring bins merge when there are too many."""

    def __init__(self, bin_s: float = 0.01, max_bins: int = ENVELOPE_MAX_BINS) -> None:
        self.bin_s = float(bin_s)
        self.max_bins = int(max_bins)
        self.idx = array("q")
        self.vmin = array("d")
        self.vmax = array("d")
        self.vsum = array("d")
        self.n = array("q")

    def add(self, t_rel: np.ndarray, v: np.ndarray, plan: BinPlan | None = None) -> None:
        """Samples ``v`` at times ``t_rel`` [s since start], in time order (NaN ignored).

        ``plan``: the bins of ``t_rel`` (:func:`bin_plan`, all times finite), shared by the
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


class BlockTable:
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


class Welch:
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
        peaks = spectral_peaks(freqs, psd, self.fs / n, shaft_hz)
        return Spectrum(channel, unit, self.fs, self.segments, freqs, psd, peaks)


def spectral_peaks(freqs: np.ndarray, psd: np.ndarray, df: float, shaft_hz: float,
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
    idx, proms = find_peaks(p, max(10.0 * floor, 1e-6 * top))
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


def find_peaks(x: np.ndarray, height: float) -> tuple[list[int], list[float]]:
    """``scipy.signal.find_peaks(x, height=height, prominence=0.0)``: the peaks (local maxima,
    the middle of a plateau, at least ``height``) and their prominences, as lists.

    scipy.signal is imported here, on the first spectrum, not with this module: importing it
    raises the peak resident size of a process that has loaded the bag tools from 151 to
    196 MB (measured, ``ru_maxrss``), for every user of ``seal_monitor.bags`` (replay, fleet,
    the consoles) where only the end of an analysis needs it."""
    from scipy.signal import find_peaks as _scipy_find_peaks

    idx, props = _scipy_find_peaks(x, height=height, prominence=0.0)
    return idx.tolist(), props["prominences"].tolist()


class ZoomAcc:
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


class AnalysisState:
    """Everything the analysis accumulates (bounded)."""

    def __init__(self, bin_s: float, pre_s: float, post_s: float, nperseg: int) -> None:
        self.env_gap = EnvelopeAcc(bin_s)
        self.env_sep = EnvelopeAcc(bin_s)
        self.env_z0 = EnvelopeAcc(bin_s)
        self.table = BlockTable()
        self.welch = {"axial": Welch(nperseg), "angle": Welch(nperseg)}
        self.zoom_alarm = ZoomAcc(pre_s, post_s)
        self.zoom_min = ZoomAcc(pre_s, post_s)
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
        plan = bin_plan(t, self.env_gap.bin_s) if math.isfinite(t_first) else None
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
