"""The twin over one chunk of checked axial samples: the last good value held over invalid
samples, the angle aligned, a bridged gap advanced first, the engine's failures masked, the
gap and lift-off per input sample, then the alarms on the monitored values; and the
re-initialisation of the twin at a chunk's first usable sample."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .advance import TwinDriver
from .alarms import AlarmEvent, AlarmKind, AlarmManager, monitored_values
from .align import AngleAlignment
from .faults import ALERT, DANGER, MODEL_FAULTS, Faults
from .inputs import ChannelStats
from .queue import _Queued
from .stream import BlockResult
from .timeline import Continuity, Timeline

__all__ = ["Predictor"]

_count = np.count_nonzero
_MF = AlarmKind.MODEL_FAULT


class Predictor:
    """Runs the twin over the chunks of one monitor (its collaborators given), and counts
    the measurement time processed [s]."""

    def __init__(self, timeline: Timeline, align: AngleAlignment, driver: TwinDriver,
                 faults: Faults, alarms: AlarmManager, notes: deque[str], model_type: str,
                 closing_force_n: float) -> None:
        self.timeline = timeline
        self.align = align
        self.driver = driver
        self.twin = driver.twin
        self.faults = faults
        self.alarms = alarms
        self.notes = notes
        self.closing_force_n = closing_force_n
        self._three = model_type == "three_mass"  # monitored: rotor ring lift-off
        self._contact = model_type == "contact_single"  # stator ring separation
        self.measurement_processed_s = 0.0

    def reinit_at(self, c: Continuity, t: np.ndarray, z: np.ndarray, use: np.ndarray,
                   n_use: int, events: list[AlarmEvent], notes: list[str]) -> None:
        """Re-initialise the twin at the chunk's first usable sample (or at the next chunk
        with one); the time base starts afresh there."""
        tl = self.timeline
        if n_use:
            k = int(np.argmax(use))
            a0 = (float(self.align.buffer.sample(t[k:k + 1])[0]) if self.align.active
                  else 0.0)
            events += self.driver.reinit(float(z[k]), a0, float(t[k]), c.reinit_why)
            tl.force_reinit = ""
            notes.append(f"re-initialised: {c.reinit_why}")
        else:
            tl.force_reinit = c.reinit_why  # at the next chunk with good data
            if c.jump_back:
                self.twin.y = None
        tl.forget()
        c.bridge_t = c.bridge_z = None

    def predict(self, q: _Queued, i0: int, t: np.ndarray, tt: np.ndarray, vk: np.ndarray,
                 z: np.ndarray, idx: np.ndarray | None, n: int, n_bad: int, c: Continuity,
                 events: list[AlarmEvent], inject: list[float]
                 ) -> tuple[BlockResult, np.ndarray, np.ndarray, int]:
        """The twin over the kept samples (times tt [s], validity vk): the last good value
        held over invalid ones, the angle aligned, a bridged gap first; then the alarms.
        inject: the test hook's fault times [s]. Returns the result, the gap and lift-off
        per input sample [m] (NaN where nothing was predicted), and the samples the engine
        failed on."""
        tl = self.timeline
        fs = q.fs
        dt = 1.0 / fs
        # the twin only reads its input: the chunk's own converted samples will do
        zz = z if idx is None else z[idx]
        bad = None
        if n_bad:  # hold the last good value (no information, not zero)
            bad = ~vk
            first_good = tl.last_z if tl.last_z is not None else zz[~bad][0]
            pos = np.where(~bad, np.arange(zz.size), -1)
            pos = np.maximum.accumulate(pos)
            zz = np.where(pos >= 0, zz[np.maximum(pos, 0)], first_good)
        aa = None
        if self.align.active:
            aa = self.align.angle_at(tt, (q.t0, fs) if i0 == 0 and idx is None else None,
                                     events)
        drv = self.driver
        if c.bridge_z is not None and c.bridge_t is not None and c.bridge_t.size:
            bt = c.bridge_t
            ab = self.align.buffer.sample(bt) if aa is not None else None
            bfs = 1.0 / (bt[1] - bt[0]) if bt.size > 1 else fs
            events += drv.advance(bt, bfs, c.bridge_z, ab, inject)[2]
        res, fault, ev = drv.advance(tt, fs, zz, aa, inject)
        events += ev
        n_fault = 0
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
            if none is None and i0 == 0 and drv.adv_lohi[0] is res.gap_m:
                q.lohi = (drv.adv_lohi[1], drv.adv_lohi[2])  # the block's gap
        else:
            gap = np.full(n, math.nan)
            lift = np.full(n, math.nan)
            gap[idx] = g_m
            lift[idx] = lo_m
        tl.last_t = float(tt[-1])
        tl.last_dt = dt
        tl.last_z = float(zz[-1])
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
        if advancing and not self.faults.quiet(MODEL_FAULTS):
            fs_ = self.faults.set
            events += fs_(_MF, DANGER, "", "engine", False, t_ok, "twin advancing again")
            events += fs_(_MF, DANGER, "", "internal", False, t_ok, "twin advancing again")
            events += fs_(_MF, ALERT, "", "reinit", False, t_ok,
                          "twin running after re-initialisation")
        self.measurement_processed_s += n * dt
        return res, gap, lift, n_fault

    def give_up(self, q: _Queued, i0: int, i1: int, why: str, st: ChannelStats) -> None:
        """Count a chunk that could not be processed at all as rejected (model fault)."""
        n = i1 - i0
        st.samples_queued -= n
        st.samples_rejected += n
        st.samples_model_fault += n
        q.rejected += n
        q.gap.append(np.full(n, math.nan))
        q.lift.append(np.full(n, math.nan))
        q.notes.append(why)
        self.twin.y = None  # re-initialise at the next sample
        self.timeline.forget()
