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
from itertools import pairwise
from typing import Any

import numpy as np

from .config import ChannelConfig, MonitorConfig

__all__ = ["ANGLE", "AXIAL", "CHANNELS", "MAX_STAMP_S", "ChannelStats", "InputChecks",
           "as_samples", "is_rate", "is_time"]

AXIAL = "axial"
ANGLE = "angle"
CHANNELS = (AXIAL, ANGLE)
#: [s] stamps from here on cannot be told apart from 1901 in a ROS stamp (int32 seconds)
MAX_STAMP_S = 2.0**31

_count = np.count_nonzero
# what ndarray.min(), .max() and .sum() reduce with (without their Python wrappers)
_MIN, _MAX, _SUM = np.minimum.reduce, np.maximum.reduce, np.add.reduce
_SOURCE_WINDOW = 20  # [blocks] looked at for two sources on one channel
_SOURCE_CONFLICTS = 3  # interleaved (partly overlapping) blocks in the window: two sources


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
        # per channel: the expected first stamp [s] after a block refused as far from the
        # time base (NaN: none); a block there confirms the new time base
        self.candidate = {ch: math.nan for ch in CHANNELS}
        # per channel: the sample rate [Hz] measured from consecutive blocks' stamps
        self.spacing: dict[str, deque[float]] = {ch: deque(maxlen=max(
            int(config.rate_blocks), 2)) for ch in CHANNELS}
        # per channel: (first stamp, last stamp [s], source) of the recent blocks accepted,
        # whether each overlapped an earlier one (not a plain duplicate), the frame_id seen
        # last, and the source (publisher id) the caller named for the next block
        self.recent: dict[str, deque[tuple[float, float, str]]] = {
            ch: deque(maxlen=_SOURCE_WINDOW) for ch in CHANNELS}
        self.conflicts: dict[str, deque[bool]] = {
            ch: deque(maxlen=_SOURCE_WINDOW) for ch in CHANNELS}
        self.frame_id = {ch: "" for ch in CHANNELS}
        self.frame_id_changes = {ch: 0 for ch in CHANNELS}
        self.next_source = {ch: "" for ch in CHANNELS}
        # per channel: the publication sequence number of the next block and of the last
        self.next_seq: dict[str, int | None] = {ch: None for ch in CHANNELS}
        self.last_seq: dict[str, int | None] = {ch: None for ch in CHANNELS}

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
        if end >= MAX_STAMP_S:
            return (f"stamp {float(t0_s):.3f} s (block end {end:.3f} s) reaches 2^31 s: "
                    "past the int32 seconds of a ROS stamp (it would read as 1901)")
        return ""

    @staticmethod
    def stamp_untrusted(why: str) -> bool:
        """A whole-block refusal for its stamp (not finite, past 2^31 s, far from the time
        base): the fault is stamped at the stream's own time instead."""
        return why.startswith("stamp ")

    def note_source(self, ch: str, source: str) -> None:
        """The publisher (e.g. its GID as text) of the next block of channel ch."""
        self.next_source[ch] = str(source)

    def note_sequence(self, ch: str, seq: int) -> None:
        """The publisher's sequence number of the next block of channel ch (DDS message
        info): numbers that go back again and again are two publishers interleaving."""
        self.next_seq[ch] = int(seq)

    def stamp_problem(self, ch: str, t0: float, fs: float, n: int,
                      clock_s: float | None) -> str:
        """Why a block stamped t0 [s] (n samples at fs [Hz], arrived at the caller's clock
        clock_s [s]) is refused as far from its channel's own time base ("" if it is not):
        more than ``max_stamp_jump_s`` from where the last block accepted ended, carried on
        by the clock time since it arrived when the clock is known. A block that continues
        a refused one (within ``reinit_gap_s``) is a new time base and accepted."""
        st = self.stats[ch]
        base = st.arrival_end_s
        cand = self.candidate[ch]
        self.candidate[ch] = math.nan
        if not math.isfinite(base):
            return ""
        lim = self.config.max_stamp_jump_s
        dist = t0 - (base + 1.0 / fs)
        if abs(dist) <= lim:
            return ""
        if (clock_s is not None and is_time(clock_s)
                and math.isfinite(st.last_arrival_clock_s)
                and abs(dist - (float(clock_s) - st.last_arrival_clock_s)) <= lim):
            return ""  # the clock moved on as far: the stream paused, it did not jump
        if math.isfinite(cand) and abs(t0 - cand) <= self.config.reinit_gap_s:
            self.notes.append(f"{ch}: new time base at {t0:.6f} s ({dist:+.3f} s from the "
                              "old one), confirmed by a second block")
            return ""
        self.candidate[ch] = t0 + n / fs
        return (f"stamp {t0:.6f} s is {dist:+.3f} s from the stream's time base "
                f"(more than max_stamp_jump_s {lim:g} s): refused")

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
                self.spacing[ch].clear()
            else:
                self.spacing[ch].append(last[1] / (t0f - last[0]))
        arr.append((t0f, n, t0f if ck is None else ck))

    def sources(self, ch: str, t0: float, end: float, frame_id: str) -> str:
        """Two sources on one channel ("" if not): blocks of different publishers (the
        source the caller named with :meth:`note_source`, else the frame_id) alternating in
        the recent blocks, or blocks interleaving with earlier ones (a stamp inside an earlier
        block's span that is not a plain duplicate of it, or a publication sequence number
        given with :meth:`note_sequence` going back). A frame_id that changes once is
        noted only. Called for every block accepted (first stamp t0, last end [s])."""
        src = self.next_source[ch] or frame_id
        self.next_source[ch] = ""
        last_fid = self.frame_id[ch]
        if frame_id != last_fid:
            if last_fid:
                self.frame_id_changes[ch] += 1
                self.notes.append(f"{ch}: frame_id changed {last_fid!r} -> {frame_id!r}")
            self.frame_id[ch] = frame_id
        rec = self.recent[ch]
        conflict = False
        for a0, a1, _ in list(rec)[-4:]:
            # a stamp inside an earlier block's span, or a block spanning an earlier start
            if a0 != t0 and (a0 <= t0 <= a1 or t0 < a0 <= end):
                conflict = True
                break
        seq = self.next_seq[ch]
        self.next_seq[ch] = None
        if seq is not None:
            last_seq = self.last_seq[ch]
            conflict = conflict or (last_seq is not None and seq <= last_seq)
            self.last_seq[ch] = seq
        self.conflicts[ch].append(conflict)
        rec.append((t0, end, src))
        switches = sum(1 for a, b in pairwise(rec) if a[2] != b[2])
        if switches >= 2:
            names = sorted({r[2] for r in rec})
            return (f"two sources on one channel: blocks from {', '.join(map(repr, names))} "
                    "alternate")
        # (only over as many blocks as the rate check takes: a mislabelled sample rate
        # also makes every block overlap the one before, and is told first)
        if (sum(self.conflicts[ch]) >= _SOURCE_CONFLICTS
                and len(rec) > self.spacing[ch].maxlen):
            return ("two sources on one channel: blocks interleave with earlier ones "
                    f"({sum(self.conflicts[ch])} of the last {len(rec)} overlap them)")
        return ""

    def rate_mismatch(self, ch: str) -> str:
        """The stamped sample rate differs persistently from the one the stamps show: the
        median over the last ``rate_blocks`` pairs of consecutive blocks (samples of a block
        over the time to the next one's stamp [Hz]) off by more than ``rate_tolerance``
        ("" if not, or not measured yet), the stamps advancing steadily at the measured rate
        (three quarters of the pairs within the tolerance). Lost blocks now and then do not
        move a median."""
        sp = self.spacing[ch]
        fs = self.stats[ch].sample_rate_hz
        if len(sp) < sp.maxlen or not math.isfinite(fs):
            return ""
        # checked every block on the hot path: a median of a few floats in plain Python
        # (np.median's call overhead was ~10 % of the monitor's per-block cost; same value)
        rates = sorted(sp)
        mid = len(rates) // 2
        measured = rates[mid] if len(rates) % 2 else (rates[mid - 1] + rates[mid]) / 2.0
        tol = self.config.rate_tolerance
        if abs(measured - fs) <= tol * fs:
            return ""
        steady = sum(1 for r in rates if abs(r - measured) <= tol * measured)
        if steady < 0.75 * len(rates):
            return ""  # no steady rate (blocks of two sources interleaving): not this

        return (f"stamped sample rate {fs:g} Hz, but the stamps advance at {measured:.6g} Hz "
                "(mislabelled sample rate)")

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
