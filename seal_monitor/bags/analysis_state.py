"""What ``seal-monitor analyze`` accumulates of one bag: :class:`AnalysisState`, fed the
monitor's outputs and events, holding the bounded accumulators of
:mod:`seal_monitor.bags.accumulators` (envelopes, block table, spectra, zoom windows) plus the
alarm episodes and the gap/separation extremes.

Outputs are held back and accumulated :data:`BATCH_BLOCKS` at a time (:meth:`AnalysisState.
flush`, before every event and at the end): the per-block reductions then run on the stacked
blocks, and the result is the same, value for value, as block by block (docs/performance.md,
benchmark 5, session 4).

Times are s since the bag's start; SI units (m, rad, s, Hz).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..twin.alarms import AlarmEvent, AlarmKind, EventType, monitored_values
from ..twin.monitor import MonitorConfig, MonitorOutput, SealMonitor
from .accumulators import BlockTable, EnvelopeAcc, Welch, ZoomAcc, batch_runs, bin_plan
from .results import AlarmEpisode

__all__ = ["BATCH_BLOCKS", "AnalysisState"]

#: Outputs held back and accumulated together (:meth:`AnalysisState.flush`).
BATCH_BLOCKS = 64


@dataclass
class _Block:
    """One output as :class:`AnalysisState` accumulates it (times in s since the start)."""

    t_first: float  # of its first sample
    fs: float  # sample rate [Hz] (1 when not a positive number)
    gap: np.ndarray  # [m] per input sample
    sep: np.ndarray | None  # the separation [m] per sample (None: the model has none)
    raw: np.ndarray  # the converted axial input [m]
    rejected: int
    contact: float  # face contact fraction
    res: Any  # its BlockResult (None when nothing was predicted)
    mon: SealMonitor
    mon_state: tuple[str, float, float]  # model type, equilibrium gap, closing force then


def _regular(blocks: list[_Block]) -> bool:
    """Whether ``blocks`` can be accumulated together (:meth:`AnalysisState._add_batch`):
    one size and rate, finite start times, contiguous float64 arrays of that size."""
    b0 = blocks[0]
    n, fs, has_sep = b0.gap.size, b0.fs, b0.sep is not None
    for b in blocks:
        if (b.gap.size != n or b.fs != fs or not math.isfinite(b.t_first)
                or (b.sep is not None) != has_sep):
            return False
        for x in (b.gap, b.raw, b.sep):
            if x is not None and not (x.dtype == np.float64 and x.flags.c_contiguous
                                      and x.ndim == 1 and x.size == n):
                return False
    return True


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
        self._pending: list[_Block] = []  # outputs not yet accumulated (flush)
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
        """One output of the monitor: held back with up to :data:`BATCH_BLOCKS` others and
        accumulated together (:meth:`flush`; at once while an alarm episode is open)."""
        self.blocks += 1
        gap = o.gap_m
        n = gap.size
        if n == 0:
            return
        fs = o.sample_rate_hz if math.isfinite(o.sample_rate_hz) and o.sample_rate_hz > 0 else 1.0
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
            sep = None  # no separation in this model
        if res is not None and res.face_contact.size:
            face = res.face_contact
            # the mean of the flags: the count over the number (exact in float64)
            contact = (np.count_nonzero(face) / face.size if face.dtype == np.bool_
                       else float(np.mean(face)))
        else:
            contact = 0.0
        self._pending.append(_Block(
            o.stamp_s - origin, fs, gap, sep, self._input_for(o.stamp_s, n),
            o.samples_rejected, contact, res, mon,
            (mon.spec.model_type, mon.equilibrium_gap_m, mon.closing_force_n)))
        if self.open or len(self._pending) >= BATCH_BLOCKS:
            self.flush()

    def flush(self) -> None:
        """Accumulate the outputs held back (done before every event and at the end)."""
        pending = self._pending
        if not pending:
            return
        self._pending = []
        if len(pending) > 1 and _regular(pending):
            self._add_batch(pending)
        else:
            for blk in pending:
                self._add_block(blk)

    def _add_block(self, blk: _Block) -> None:
        """One output's block into every accumulator (the general way)."""
        gap = blk.gap
        n = gap.size
        t_first = blk.t_first
        t = t_first + self._times(n, blk.fs)
        sep = blk.sep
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
        sep_hi = math.nan if sep is None else self._sep_max_of(sep)
        raw = blk.raw
        plan = bin_plan(t, self.env_gap.bin_s) if math.isfinite(t_first) else None
        self.env_gap.add(t, gap, plan)
        if sep is not None:
            self.env_sep.add(t, sep, plan)
        self.env_z0.add(t, raw, plan)
        self.table.add_row(float(t[0]), n, blk.rejected, lo, hi, g_mean, sep_hi, blk.contact)
        self._track_extremes(blk, t)
        self._zoom((t, gap, raw, self._nans(n) if sep is None else sep), new_min)

    def _sep_max_of(self, sep: np.ndarray) -> float:
        """The largest finite separation of a block (NaN if none); the overall maximum."""
        # the largest finite value (with the min and max finite, every value is)
        sep_hi = float(sep.max()) if sep.size else math.nan
        if not (math.isfinite(sep_hi) and math.isfinite(float(sep.min()))
                and sep.flags.c_contiguous):
            sf = sep[np.isfinite(sep)]
            sep_hi = float(sf.max()) if sf.size else math.nan
        if math.isfinite(sep_hi):
            self.sep_max = max(self.sep_max, sep_hi)
        return sep_hi

    def _zoom(self, block: tuple[np.ndarray, ...], new_min: bool) -> None:
        self.zoom_alarm.add(block)
        self.zoom_min.add(block)
        if new_min:
            self.zoom_min.trigger(self.gap_min_t, "smallest gap")

    def _add_batch(self, blocks: list[_Block]) -> None:
        """Blocks of one size and rate with finite start times (:func:`_regular`), as
        :meth:`_add_block` one after the other would add them: the reductions per block run
        on the stacked blocks (a row's min, max and sum are those of the block alone), the
        running totals are folded block by block in order, and the envelopes get each run of
        samples in one bin *of one block* (the same sums), merged into a bin across blocks
        as :meth:`EnvelopeAcc.add` would (:meth:`EnvelopeAcc.extend_runs`)."""
        k_n = len(blocks)
        n = blocks[0].gap.size
        gaps = np.stack([b.gap for b in blocks])
        lo_a = gaps.min(axis=1)
        hi_a = gaps.max(axis=1)
        if not (np.isfinite(lo_a).all() and np.isfinite(hi_a).all()):
            for blk in blocks:  # a NaN or infinity in a gap: the general way
                self._add_block(blk)
            return
        t2 = np.array([b.t_first for b in blocks])[:, None] + self._times(n, blocks[0].fs)
        lo, hi, sums = lo_a.tolist(), hi_a.tolist(), gaps.sum(axis=1).tolist()
        seps = np.stack([b.sep for b in blocks]) if blocks[0].sep is not None else None
        if seps is not None:
            # a row's max is its largest finite value when its min and max are finite
            s_hi = seps.max(axis=1)
            ok = (np.isfinite(s_hi) & np.isfinite(seps.min(axis=1))).tolist()
            s_hi = s_hi.tolist()
        nans = None if seps is not None else self._nans(n)
        sep_hi = [math.nan] * k_n
        means = []
        for k, blk in enumerate(blocks):
            if seps is not None:
                if ok[k]:
                    sep_hi[k] = s_hi[k]
                    self.sep_max = max(self.sep_max, s_hi[k])
                else:
                    sep_hi[k] = self._sep_max_of(blk.sep)
            g_sum = sums[k]
            means.append(g_sum / n)  # as g.mean(): the sum over the count
            new_min = lo[k] < self.gap_min
            if new_min:
                i = int(np.argmin(gaps[k]))
                self.gap_min = float(gaps[k, i])
                self.gap_min_t = float(t2[k, i])
            self.gap_max = max(self.gap_max, hi[k])
            self.gap_sum += g_sum
            self.gap_n += n
            self._zoom((t2[k], blk.gap, blk.raw, nans if seps is None else seps[k]), new_min)
        runs = batch_runs(t2, self.env_gap.bin_s)
        raws = np.stack([b.raw for b in blocks])
        for env, vals in ((self.env_gap, gaps), (self.env_sep, seps), (self.env_z0, raws)):
            if vals is None:
                continue
            if env.bin_s != runs.bin_s or not env.extend_runs(runs, vals):
                for k in range(k_n):  # the general way (e.g. the envelope coarsens here)
                    t = t2[k]
                    env.add(t, vals[k], bin_plan(t, env.bin_s))
        self.table.add_rows(t2[:, 0].tolist(), [float(n)] * k_n,
                            [float(b.rejected) for b in blocks], lo, hi, means, sep_hi,
                            [float(b.contact) for b in blocks])
        self._track_extremes(blocks[-1], t2[-1])

    def _track_extremes(self, blk: _Block, t: np.ndarray) -> None:
        """Monitored values of this block (the same :func:`monitored_values` call the monitor
        makes), to follow the extreme of each open alarm episode between its events. They
        are computed only when needed: with an alarm episode open, or for an alarm raised
        before the next block (:meth:`_values`)."""
        res = blk.res
        self._last_vals = None
        self._vals_from = None
        if res is None or res.gap_m.size == 0:
            return
        self._vals_from = (*blk.mon_state, res, t, blk.gap)
        if self.open:
            vals = self._values()
            assert vals is not None
            for ep in self.open.values():
                self._extend(blk.mon, ep, vals[0], vals[1], -math.inf)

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
        """One alarm event (the outputs held back are accumulated first)."""
        self.flush()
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
        """The alarm episodes at the end (the outputs held back accumulated first)."""
        self.flush()
        standing = {r.alarm_id: r for r in mon.alarms.standing().alarms}
        for aid, ep in self.open.items():
            rec = standing.get(aid)
            if rec is not None:
                ep.first_out = rec.first_out
        return self.episodes
