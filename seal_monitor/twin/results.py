"""What the monitor hands out per axial input block (:class:`MonitorOutput`), and the
block results of the twin put together (sliced, concatenated) with their gap statistics."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .alarms import AlarmEvent
from .inputs import _MAX, _MIN, _SUM, AXIAL
from .stream import BlockResult

if TYPE_CHECKING:
    from .monitor import SealMonitor
    from .queue import _Queued

__all__ = ["MonitorOutput", "OutputStats", "concat_results", "twin_diagnostics"]

_FLOAT_FIELDS = ("gap_m", "gap_axial_m", "rotor_ring_liftoff_m", "stator_separation_m",
                 "contact_force_n")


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
        """Smallest finite predicted gap of the block [m] (NaN if none)."""
        return self._stats()[0]

    @property
    def gap_max_m(self) -> float:
        """Largest finite predicted gap of the block [m] (NaN if none)."""
        return self._stats()[2]

    @property
    def gap_mean_m(self) -> float:
        """Mean of the finite predicted gaps of the block [m] (NaN if none)."""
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


class OutputStats:
    """The outputs of the queued blocks, and the statistics over them: the gap over the
    diagnostics window and of the last block [m], the latency [s] of the last block and the
    largest in the window."""

    def __init__(self) -> None:
        self.gap_window: list[float] = [math.inf, -math.inf, 0.0, 0.0]  # min, max, sum, n
        self.gap_last = (math.nan, math.nan, math.nan)
        self.last_latency_s = 0.0
        self.max_latency_s = 0.0  # since the last diagnostics(reset_window=True)

    def reset_window(self) -> None:
        """Start a new diagnostics window."""
        self.gap_window = [math.inf, -math.inf, 0.0, 0.0]
        self.max_latency_s = 0.0

    def rejected(self, q: _Queued, events: list[AlarmEvent], notes: list[str],
                 latency_s: float, max_block_samples: int) -> MonitorOutput:
        """The output of a block rejected or shed as a whole (NaN gap per sample; an
        oversize block gets no per-sample echo, it would be as large as the block)."""
        n = q.n
        m = 0 if n > max_block_samples else n
        gap = np.full(m, math.nan)
        out = MonitorOutput(q.t0, q.frame_id, q.fs, None, gap, np.full(m, math.nan), n, n,
                            False, events, notes, 0.0, latency_s, shed=q.shed)
        out._gap_stats = (gap, math.nan, math.nan, math.nan)
        return out

    def finished(self, q: _Queued, latency_s: float) -> MonitorOutput:
        """The output of a block processed to its end (its chunks put together), counted
        into the statistics."""
        if len(q.gap) == 1:  # the chunk's own arrays (nothing else holds them)
            gap, lift = q.gap[0], q.lift[0]
        else:
            gap = np.concatenate(q.gap) if q.gap else np.full(q.n, math.nan)
            lift = np.concatenate(q.lift) if q.lift else np.full(q.n, math.nan)
        self.last_latency_s = latency_s
        self.max_latency_s = max(self.max_latency_s, latency_s)
        lohi = q.lohi if len(q.gap) == 1 else None
        if lohi is not None and math.isfinite(lohi[0]) and math.isfinite(lohi[1]):
            s = float(_SUM(gap))  # all finite: as _finite_stats finds
            stats = (lohi[0], s / gap.size, lohi[1], int(gap.size), s)
        else:
            stats = _finite_stats(gap)
        if stats[3]:
            w = self.gap_window
            w[0] = min(w[0], stats[0])
            w[1] = max(w[1], stats[2])
            w[2] += stats[4]
            w[3] += stats[3]
            self.gap_last = stats[:3]
        out = MonitorOutput(q.t0, q.frame_id, q.fs, concat_results(q.results), gap, lift,
                            q.n, q.rejected, q.angle_used, q.events, q.notes, q.proc_s,
                            latency_s)
        out._gap_stats = (gap, *stats[:3])
        return out


def twin_diagnostics(mon: SealMonitor) -> dict[str, Any]:
    """The twin part of :meth:`SealMonitor.diagnostics` (gap [m], latency [s], counts)."""
    tw, drv, qu, os_ = mon.twin, mon.driver, mon.queue, mon.out_stats
    rtf = (mon.measurement_processed_s / mon.wall_processing_s
           if mon.wall_processing_s > 0 else math.nan)
    w = os_.gap_window
    has = w[3] > 0
    return {
        "model": mon.model_name,
        "mode": "axial+angle" if mon.angle_active else "axial-only",
        "equilibrium_gap_m": tw.equilibrium_gap_m,
        "gap_min_m": w[0] if has else math.nan,
        "gap_mean_m": w[2] / w[3] if has else math.nan,
        "gap_max_m": w[1] if has else math.nan,
        "last_block_gap_min_m": os_.gap_last[0],
        "last_block_gap_mean_m": os_.gap_last[1],
        "last_block_gap_max_m": os_.gap_last[2],
        "reinitialisations": drv.reinitialisations,
        "reinitialisations_window": drv.window_reinit,
        "last_reinit_reason": drv.last_reinit_reason,
        "model_faults": drv.model_faults,
        "internal_errors": mon.internal_errors,
        "steps": int(tw.stats[0]),
        "rejected_steps": int(tw.stats[1]),
        "events": int(tw.stats[2]),
        "real_time_factor": rtf,
        "processing_latency_s": os_.last_latency_s,
        "processing_latency_max_s": os_.max_latency_s,
        "queued_blocks": len(qu.items),
        "backlog_age_s": mon.backlog_age_s(),
        "blocks_shed": qu.blocks_shed,
        "samples_shed": mon.stats[AXIAL].samples_shed,
        "load_shedding": qu.window_shed > 0,
        "samples_shed_window": qu.window_shed,
    }
