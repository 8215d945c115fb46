"""Per-channel input checks: whole-block checks, probe conversion and sample validity, the
measured rates, and the counts of received, processed, rejected and missing samples.

Accounting (per channel): every received sample is, at any time, in exactly one of
``samples_processed``, ``samples_rejected`` (with a sub-count per reason) or
``samples_queued``; samples that never arrived (gaps in the stamps) are ``samples_missing``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import ChannelConfig, MonitorConfig

__all__ = ["ANGLE", "AXIAL", "CHANNELS", "ChannelStats", "InputChecks", "as_samples",
           "is_rate", "is_time"]

AXIAL = "axial"
ANGLE = "angle"
CHANNELS = (AXIAL, ANGLE)

_count = np.count_nonzero
# what ndarray.min(), .max() and .sum() reduce with (without their Python wrappers)
_MIN, _MAX, _SUM = np.minimum.reduce, np.maximum.reduce, np.add.reduce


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
        """The counters as a plain dict (a copy)."""
        return dict(self.__dict__)

    def rejected_breakdown(self) -> int:
        """The sum of the rejection reasons (equals samples_rejected)."""
        return (self.samples_invalid + self.samples_duplicate + self.samples_block_rejected
                + self.samples_shed + self.samples_model_fault + self.samples_disabled)


def is_rate(x: Any) -> bool:
    """x is a real number (not a bool), finite and > 0 (a sample rate [Hz])."""
    if type(x) is float:
        return math.isfinite(x) and x > 0
    return (isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
            and math.isfinite(float(x)) and float(x) > 0)


def is_time(x: Any) -> bool:
    """x is a real number (not a bool) and finite (a stamp [s])."""
    if type(x) is float:
        return math.isfinite(x)
    return (isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
            and math.isfinite(float(x)))


def all_finite(x: np.ndarray) -> bool:
    """Every value of x is finite."""
    return _count(np.isfinite(x)) == x.size


def as_samples(raw: Any) -> tuple[np.ndarray | None, int]:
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


class InputChecks:
    """The checks and counters of the input channels (axial and angle).

    config: the monitor's settings; notes: where problems are written (the monitor's).
    """

    def __init__(self, config: MonitorConfig, notes: deque[str]) -> None:
        self.config = config
        self.notes = notes
        self.stats = {AXIAL: ChannelStats(), ANGLE: ChannelStats()}
        # per channel: (first stamp [s], samples, arrival clock [s]) of the recent blocks
        self.arrivals: dict[str, deque[tuple[float, int, float]]] = {
            ch: deque(maxlen=50) for ch in CHANNELS}
        self.prev_rejected = {ch: 0 for ch in CHANNELS}

    def channel(self, ch: str) -> ChannelConfig:
        """The configuration of channel ch."""
        return self.config.axial if ch == AXIAL else self.config.angle

    def convert(self, ch: str, raw: np.ndarray) -> np.ndarray:
        """Probe conversion: sign * scale * raw + offset (SI: m or rad)."""
        c = self.config.axial if ch == AXIAL else self.config.angle
        k = c.sign * c.scale
        with np.errstate(all="ignore"):
            if k == 1.0:  # 1.0 * x is x, bit for bit (NaN included)
                return raw + c.offset
            return k * raw + c.offset

    @staticmethod
    def valid(v: np.ndarray, max_abs: float) -> np.ndarray:
        """Finite and within +-max_abs (a NaN compares false, and so does inf while max_abs
        is finite)."""
        if max_abs < math.inf:
            return np.abs(v) <= max_abs
        return np.isfinite(v) & (np.abs(v) <= max_abs)

    def convert_valid(self, ch: str, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The converted samples and which are valid: ``convert`` and ``valid``.

        Without a conversion (sign * scale 1, offset +-0: the usual case) z = x + offset has
        the magnitudes of x, so the validity is read off x (comparisons raise no
        floating-point error, not even for a signalling NaN); and when every sample is
        valid, x + offset cannot raise one, so it needs no error-state context (costly per
        block)."""
        c = self.config.axial if ch == AXIAL else self.config.angle
        if c.sign * c.scale == 1.0 and c.offset == 0.0:
            valid = self.valid(raw, c.max_abs)
            if _count(valid) == valid.size:
                return raw + c.offset, valid  # as 1.0 * x + offset, bit for bit
            return self.convert(ch, raw), valid
        z = self.convert(ch, raw)
        return z, self.valid(z, c.max_abs)

    def block_problem(self, t0_s: Any, rate_hz: Any, x: np.ndarray | None, n: int) -> str:
        """Why a whole block is refused ("" if it is fine): samples not numbers, rate not
        finite, > 0 and plausible, stamp not finite, empty or oversize block."""
        if x is None:
            return "samples are not numbers"
        if not is_rate(rate_hz):
            return f"sample_rate_hz {rate_hz!r} is not finite and > 0"
        lo, hi = self.config.rate_range_hz
        if not lo <= float(rate_hz) <= hi:
            return f"sample_rate_hz {float(rate_hz):g} outside the plausible {lo:g}..{hi:g} Hz"
        if not is_time(t0_s):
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

    def arrival(self, ch: str, t0: Any, n: int, clock_s: float | None,
                rates: bool = True, fs: float = math.nan) -> None:
        """Count a block in; remember its arrival (for the measured rates and staleness).
        t0: its stamp [s]; clock_s: the caller's clock [s] at arrival; fs: its rate [Hz]."""
        st = self.stats[ch]
        st.blocks += 1
        st.samples_received += n
        arr = self.arrivals[ch]
        if not (rates and is_time(t0) and n > 0):
            return
        t0f = float(t0)
        ck = float(clock_s) if clock_s is not None and is_time(clock_s) else None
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

    def rate_seen(self, ch: str, rate_hz: float) -> None:
        """The stamped sample rate [Hz] of a good block: a change is counted and noted."""
        st = self.stats[ch]
        if math.isfinite(st.sample_rate_hz) and abs(rate_hz - st.sample_rate_hz) > (
                1e-6 * st.sample_rate_hz):
            st.rate_changes += 1
            st.last_problem = (f"sample rate changed {st.sample_rate_hz:g} -> {rate_hz:g} Hz")
            self.notes.append(f"{ch}: {st.last_problem}")
        st.sample_rate_hz = float(rate_hz)

    def rates(self, ch: str) -> tuple[float, float]:
        """Measured (sample rate from stamps, block rate from arrivals) [Hz]."""
        arr = self.arrivals[ch]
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
        """Per channel: the counters, measured and nominal rates, samples rejected since the
        last call with ``reset_window``, and whether the accounting adds up."""
        out: dict[str, dict[str, Any]] = {}
        for ch, st in self.stats.items():
            d = st.as_dict()
            c = self.channel(ch)
            fs, br = self.rates(ch)
            d["measured_sample_rate_hz"] = fs
            d["block_rate_hz"] = br
            d["nominal_sample_rate_hz"] = c.nominal_rate_hz
            d["nominal_block_rate_hz"] = c.nominal_block_rate_hz
            d["samples_rejected_window"] = st.samples_rejected - self.prev_rejected[ch]
            if reset_window:
                self.prev_rejected[ch] = st.samples_rejected
            d["accounted"] = (st.samples_processed + st.samples_rejected + st.samples_queued
                              == st.samples_received
                              and st.rejected_breakdown() == st.samples_rejected)
            out[ch] = d
        return out

    def commit_chunk(self, t: np.ndarray, n: int, n_proc: int, kept: int,
                idx: np.ndarray | None, n_miss: int, n_bad: int, n_fault: int) -> None:
        """Commit the counts of a chunk of n samples (n_proc processed, kept not
        overlapping, n_miss missing before it, n_bad invalid, n_fault the engine failed on)."""
        st = self.stats[AXIAL]
        if n_miss:
            st.samples_missing += n_miss
        st.samples_queued -= n
        st.samples_processed += n_proc
        st.samples_duplicate += n - kept
        st.samples_invalid += n_bad
        st.samples_model_fault += n_fault
        st.samples_rejected += n - n_proc
        if math.isnan(st.first_stamp_s):
            st.first_stamp_s = float(t[0])
        if kept:
            tl = float(t[-1] if idx is None else t[idx[-1]])
            st.last_stamp_s = tl if not math.isfinite(st.last_stamp_s) else max(
                st.last_stamp_s, tl)
