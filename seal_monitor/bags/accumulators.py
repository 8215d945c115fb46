"""The bounded accumulators of ``seal-monitor analyze``: what :func:`seal_monitor.bags.analyze.
analyze_bag` keeps of a bag of any length (nothing per sample of the whole bag).

- :class:`EnvelopeAcc`: min/max/mean of a quantity per time bin (10 ms by default; neighbouring
  bins merge past :data:`ENVELOPE_MAX_BINS`), with :func:`bin_plan` shared by the envelopes of
  one block;
- :class:`BlockTable`: one row per axial block (pairs merge past :data:`BLOCK_TABLE_MAX_ROWS`);
- :class:`Welch`: a streamed Welch spectrum of an input, its lines by :func:`spectral_peaks`;
- :class:`ZoomAcc`: full-resolution samples around one moment (first alarm, smallest gap);
- :class:`BatchRuns` (:func:`batch_runs`): the bins of several blocks at once, for
  :meth:`EnvelopeAcc.extend_runs`.

:class:`~.analysis_state.AnalysisState` (all of them for one analysis) is in
:mod:`.analysis_state`.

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

from .results import Envelope, Peak, Spectrum, Zoom

__all__ = [
    "BLOCK_TABLE_MAX_ROWS", "ENVELOPE_MAX_BINS",
    "BatchRuns", "BinPlan", "BlockTable", "EnvelopeAcc", "Welch", "ZoomAcc",
    "batch_runs", "bin_plan", "find_peaks", "spectral_peaks",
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


def _fold_runs(keys: list[int], mins: list[float], maxs: list[float], sums: list[float],
               counts: list[int]) -> tuple[list[int], ...]:
    """Consecutive runs of one bin merged in order (the sums added left to right)."""
    k2, mn2, mx2, sm2, c2 = [keys[0]], [mins[0]], [maxs[0]], [sums[0]], [counts[0]]
    for j in range(1, len(keys)):
        if keys[j] == k2[-1]:
            if mins[j] < mn2[-1]:
                mn2[-1] = mins[j]
            if maxs[j] > mx2[-1]:
                mx2[-1] = maxs[j]
            sm2[-1] += sums[j]
            c2[-1] += counts[j]
        else:
            k2.append(keys[j])
            mn2.append(mins[j])
            mx2.append(maxs[j])
            sm2.append(sums[j])
            c2.append(counts[j])
    return k2, mn2, mx2, sm2, c2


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

    def extend_runs(self, runs: BatchRuns, vals: np.ndarray) -> bool:
        """Add the stacked blocks ``vals`` (rows, contiguous) cut in ``runs`` (of this bin
        width): what :meth:`add` with each row's plan adds, one row after the other. False
        (nothing added) when :meth:`add` would go another way: a value not finite, or so
        many bins that they would be coarsened on the way."""
        flat = vals.reshape(-1)
        starts = runs.starts
        mins = np.minimum.reduceat(flat, starts)
        maxs = np.maximum.reduceat(flat, starts)
        if not (np.isfinite(mins).all() and np.isfinite(maxs).all()):
            return False
        if len(self.idx) + starts.size > self.max_bins:
            return False
        keys, mn, mx = runs.keys.tolist(), mins.tolist(), maxs.tolist()
        sm, cnt = np.add.reduceat(flat, starts).tolist(), runs.counts.tolist()
        if np.any(runs.keys[1:] == runs.keys[:-1]):
            # a bin continued from one block into the next: fold it, left to right
            keys, mn, mx, sm, cnt = _fold_runs(keys, mn, mx, sm, cnt)
        idx = self.idx
        first = 0
        if idx and idx[-1] == keys[0]:
            if mn[0] < self.vmin[-1]:
                self.vmin[-1] = mn[0]
            if mx[0] > self.vmax[-1]:
                self.vmax[-1] = mx[0]
            self.vsum[-1] += sm[0]
            self.n[-1] += cnt[0]
            first = 1
        idx.extend(keys[first:])
        self.vmin.extend(mn[first:])
        self.vmax.extend(mx[first:])
        self.vsum.extend(sm[first:])
        self.n.extend(cnt[first:])
        return True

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

    def add_rows(self, *columns: list[float]) -> None:
        """Several rows, one list per field in the order of :attr:`FIELDS` (as
        :meth:`add_row` for each in turn)."""
        k = len(columns[0])
        if self.rows + k > self.max_rows:  # pairs merge on the way: row by row
            for values in zip(*columns, strict=True):
                self.add_row(*values)
            return
        for f, col in zip(self.FIELDS, columns, strict=True):
            self.cols[f].extend(col)
        self.rows += k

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
    the middle of a plateau, at least ``height``) and their prominences, computed as scipy
    computes them (``test_find_peaks_matches_scipy`` checks it against scipy on random data).

    Why a port and not scipy.signal (issue 12 asks for the library unless a measured reason is
    written next to it): importing scipy.signal raises the peak resident size of a process that
    has loaded the bag tools from 152 to 197 MB (``ru_maxrss``, measured 2026-12-18), which
    takes ``analyze --report`` of a 3-minute bag from 275 to 306 MB, over benchmark 5's
    300 MB target (docs/performance.md); the peak finding itself is 30 lines.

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


@dataclass
class BatchRuns:
    """The runs of samples of stacked blocks (rows) in one bin and one block each."""

    bin_s: float
    starts: np.ndarray  # into the flattened rows
    keys: np.ndarray  # the bin of each run
    counts: np.ndarray  # samples in each run


def batch_runs(t2: np.ndarray, bin_s: float) -> BatchRuns:
    """Runs of the rows of times ``t2`` in bins ``floor(t / bin_s)`` (as :func:`bin_plan`
    cuts each row), a run never spanning two rows."""
    b = np.floor(t2 / bin_s).astype(np.int64).ravel()
    cut = np.empty(b.size, dtype=bool)
    cut[0] = True
    np.not_equal(b[1:], b[:-1], out=cut[1:])
    cut[:: t2.shape[1]] = True
    starts = np.flatnonzero(cut)
    return BatchRuns(bin_s, starts, b[starts], np.diff(starts, append=b.size))


def __getattr__(name: str) -> Any:
    """``AnalysisState``, which moved to :mod:`.analysis_state` (imported on first use)."""
    if name == "AnalysisState":
        from .analysis_state import AnalysisState

        return AnalysisState
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
