"""The bounded accumulators of ``seal-monitor analyze`` give bit for bit what the earlier
(straightforward) algorithms gave: the envelope with and without a shared bin plan, the bin
plan itself, and the streamed Welch spectrum. No rclpy, no bag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_monitor.bags.analyze import _bin_plan, _EnvelopeAcc, _Welch


# ------------------------------------------------------------------------------------------------
# references: the algorithms as they were (per-bin Python loop, concatenating buffer)
# ------------------------------------------------------------------------------------------------
class _RefEnvelope:
    def __init__(self, bin_s: float, max_bins: int) -> None:
        self.bin_s, self.max_bins = bin_s, max_bins
        self.idx: list[int] = []
        self.vmin: list[float] = []
        self.vmax: list[float] = []
        self.vsum: list[float] = []
        self.n: list[int] = []

    def add(self, t_rel: np.ndarray, v: np.ndarray) -> None:
        ok = np.isfinite(v) & np.isfinite(t_rel)
        if not ok.any():
            return
        t, x = t_rel[ok], v[ok]
        b = np.floor(t / self.bin_s).astype(np.int64)
        starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
        mins = np.minimum.reduceat(x, starts)
        maxs = np.maximum.reduceat(x, starts)
        sums = np.add.reduceat(x, starts)
        counts = np.diff(np.r_[starts, x.size])
        for k, i in enumerate(starts):
            bi = int(b[i])
            if self.idx and self.idx[-1] == bi:
                self.vmin[-1] = min(self.vmin[-1], float(mins[k]))
                self.vmax[-1] = max(self.vmax[-1], float(maxs[k]))
                self.vsum[-1] += float(sums[k])
                self.n[-1] += int(counts[k])
            else:
                self.idx.append(bi)
                self.vmin.append(float(mins[k]))
                self.vmax.append(float(maxs[k]))
                self.vsum.append(float(sums[k]))
                self.n.append(int(counts[k]))
        if len(self.idx) > self.max_bins:
            idx = np.array(self.idx) // 2
            starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
            self.vmin = np.minimum.reduceat(np.array(self.vmin), starts).tolist()
            self.vmax = np.maximum.reduceat(np.array(self.vmax), starts).tolist()
            self.vsum = np.add.reduceat(np.array(self.vsum), starts).tolist()
            self.n = np.add.reduceat(np.array(self.n), starts).tolist()
            self.idx = idx[starts].tolist()
            self.bin_s *= 2.0


def _ref_welch(blocks: list[np.ndarray], nperseg: int) -> tuple[np.ndarray | None, int]:
    buf = np.zeros(0)
    acc, segs = None, 0
    for x in blocks:
        buf = np.concatenate([buf, x[np.isfinite(x)]])
        while buf.size >= nperseg:
            seg = buf[:nperseg]
            win = np.hanning(seg.size + 1)[:-1]
            spec = np.abs(np.fft.rfft((seg - seg.mean()) * win)) ** 2
            if acc is None:
                acc, segs = spec, 1
            else:
                acc += spec
                segs += 1
            buf = buf[nperseg // 2:]
    return acc, segs


def _same(a: object, b: object) -> bool:
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


def _blocks(rng: np.random.Generator, n_blocks: int, *, gaps: bool, bad: bool):
    """20 ms blocks of 400 samples at 20 kHz from an odd start, some missing, some NaN/inf."""
    t0 = 0.000450000001
    for k in range(n_blocks):
        if gaps and rng.random() < 0.05:
            continue  # missing blocks: bins without samples
        n = 400 if rng.random() < 0.9 else int(rng.integers(1, 800))
        t = (t0 + k * 0.02) + np.arange(n) / 20000.0
        v = 3e-6 + 1e-8 * rng.standard_normal(n)
        if rng.random() < 0.2:
            v[rng.random(n) < 0.5] = 0.0 if rng.random() < 0.5 else -0.0
        if bad and rng.random() < 0.2:
            v[rng.integers(0, n, size=int(rng.integers(1, 20)))] = rng.choice(
                [math.nan, math.inf, -math.inf])
        yield t, v


@pytest.mark.parametrize(("gaps", "bad"), [(False, False), (True, False), (True, True)])
def test_envelope_matches_reference_with_and_without_plan(gaps: bool, bad: bool) -> None:
    rng = np.random.default_rng(7)
    ref = _RefEnvelope(0.01, 200)
    plain = _EnvelopeAcc(0.01, max_bins=200)
    planned = _EnvelopeAcc(0.01, max_bins=200)
    for t, v in _blocks(rng, 3000, gaps=gaps, bad=bad):
        ref.add(t, v)
        plain.add(t, v)
        planned.add(t, v, _bin_plan(t, planned.bin_s))
    assert ref.bin_s > 0.01  # coarsened a few times
    for acc in (plain, planned):
        assert acc.bin_s == ref.bin_s
        assert list(acc.idx) == ref.idx and list(acc.n) == ref.n
        assert _same(acc.vmin, ref.vmin) and _same(acc.vmax, ref.vmax)
        assert _same(acc.vsum, ref.vsum)
        env, env_ref = acc.result(), plain.result()
        assert _same(env.vmean, env_ref.vmean) and _same(env.t_s, env_ref.t_s)


def test_bin_plan_is_floor_of_t_over_bin() -> None:
    rng = np.random.default_rng(3)
    for _ in range(3000):
        n = int(rng.integers(1, 900))
        fs = float(rng.choice([20000.0, 19999.9996, 1000.0, 1.0, rng.uniform(0.5, 5e4)]))
        t0 = float(rng.choice([0.0, rng.uniform(0.0, 4000.0), int(rng.integers(0, 9999)) * 0.01]))
        bin_s = float(rng.choice([0.01, 0.02, 0.04, 0.16, 1.28]))
        t = t0 + np.arange(n) / fs
        plan = _bin_plan(t, bin_s)
        b = np.floor(t / bin_s).astype(np.int64)
        starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
        assert plan.starts.tolist() == starts.tolist()
        assert plan.keys == b[starts].tolist()
        assert plan.counts == np.diff(np.r_[starts, n]).tolist()


@pytest.mark.parametrize("bad", [False, True])
def test_streamed_welch_matches_reference(bad: bool) -> None:
    rng = np.random.default_rng(11)
    blocks = [v for _t, v in _blocks(rng, 300, gaps=False, bad=bad)]
    w = _Welch(1024)
    for x in blocks:
        w.add(x, 20000.0)
    acc, segs = _ref_welch(blocks, 1024)
    assert w.segments == segs > 10
    assert _same(w.acc, acc)
    tail = np.concatenate([x[np.isfinite(x)] for x in blocks])
    assert _same(w.buf, tail[segs * 512:])


def _spectra(rng: np.random.Generator):
    """PSD-like test signals: noise floors with lines, plateaus, ties, zeros, NaN."""
    f = np.arange(2049)
    for k in range(300):
        p = rng.exponential(1e-20, f.size) if k % 3 else rng.exponential(1.0, 64 + k)
        for _ in range(int(rng.integers(0, 8))):
            c = int(rng.integers(0, p.size))
            p[max(c - 2, 0):c + 3] += rng.exponential(1e-16 if k % 3 else 10.0)
        if k % 5 == 0:  # plateaus and ties
            p = np.round(p / p.max() * 20.0)
        if k % 7 == 0:
            p[rng.integers(0, p.size, 3)] = 0.0
        if k % 11 == 0:
            p[rng.integers(0, p.size)] = math.nan
        yield p


def test_find_peaks_matches_scipy() -> None:
    from scipy.signal import find_peaks

    from seal_monitor.bags.analyze import _find_peaks

    rng = np.random.default_rng(5)
    for p in _spectra(rng):
        fin = p[np.isfinite(p)]
        for height in (0.0, float(np.median(fin)) * 10.0, float(fin.max()) * 0.3):
            idx, props = find_peaks(p, height=height, prominence=0.0)
            mine, proms = _find_peaks(p, height)
            assert mine == idx.tolist()
            assert _same(np.array(proms, dtype=np.float64), props["prominences"])
