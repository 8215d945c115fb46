"""Driving the twin over checked axial samples: an engine failure at a sample (status not
OK, a non-finite state or output, an exception) is a MODEL_FAULT DANGER there and the twin is
re-initialised at the next sample (MODEL_FAULT ALERT); the pieces that did advance are put
together into one result per chunk (NaN where nothing was predicted)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .alarms import AlarmEvent, AlarmKind
from .faults import ALERT, DANGER, Faults
from .inputs import _MAX, _MIN, all_finite
from .results import _FLOAT_FIELDS, _slice_result
from .stream import BlockResult, StreamingTwin

__all__ = ["TwinDriver"]

_MAX_FAULT_RETRIES = 3  # engine failures tolerated within one chunk before giving it up
_all_finite = all_finite


def _lohi_finite(x: np.ndarray, out: list) -> bool:
    """All of x finite, by its extremes (a NaN propagates into them): out[1:] = min, max
    (NaN for no samples)."""
    if not x.size:
        out[1] = out[2] = math.nan
        return True
    out[1], out[2] = float(_MIN(x)), float(_MAX(x))
    return math.isfinite(out[1]) and math.isfinite(out[2])


class TwinDriver:
    """The streaming twin of one monitor with its failure handling and counts.

    twin: the streaming twin; faults: the monitor's fault reasons; notes: its notes.
    """

    def __init__(self, twin: StreamingTwin, faults: Faults, notes: deque[str]) -> None:
        self.twin = twin
        self.faults = faults
        self.notes = notes
        self.reinitialisations = 0
        self.window_reinit = 0  # since the last diagnostics window reset
        self.last_reinit_reason = ""
        self.model_faults = 0
        # the gap of the last advance result in one piece, with its min and max
        self.adv_lohi: list = [None, math.nan, math.nan]

    def advance(self, t: np.ndarray, fs: float, z: np.ndarray, a: np.ndarray | None,
                inject: list[float]
                ) -> tuple[BlockResult, np.ndarray | None, list[AlarmEvent]]:
        """Advance the twin over samples; an engine failure at a sample (status, non-finite
        state or output, exception) is a MODEL_FAULT there, the twin re-initialised at the
        next sample. inject: the test hook's fault times [s]. Returns the result (NaN at
        failed samples), the failure mask (None when nothing failed), events."""
        n = z.size
        events: list[AlarmEvent] = []
        fault: np.ndarray | None = None
        pieces: list[tuple[int, BlockResult]] = []
        self.adv_lohi[0] = None
        k0 = 0
        tries = 0
        t0 = float(t[0])
        while k0 < n:
            inj = inject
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
                elif not (_lohi_finite(r.gap_m, self.adv_lohi) and _all_finite(r.gap_axial_m)
                          and (self.twin.y is None or _all_finite(self.twin.y))):
                    fin = np.isfinite(r.gap_m) & np.isfinite(r.gap_axial_m)
                    done = int(np.argmin(fin)) if not fin.all() else n - k0 - 1
                    status = "non-finite twin state or output"
            except Exception as exc:  # numerical trouble in the engine
                done = 0
                r = None
                status = f"engine raised {exc!r}"
            if status == "OK" and r is not None:
                pieces.append((k0, r))
                if k0 == 0:  # the result is this one: its gap's extremes are known
                    self.adv_lohi[0] = r.gap_m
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
            events += self.faults.set(AlarmKind.MODEL_FAULT, DANGER, "", "engine", True,
                                  t0 + kf / fs, why)
            events += self.reinit(None, 0.0, t0 + kf / fs, f"model fault: {status}")
            k0 = kf + 1
            tries += 1
            if tries >= _MAX_FAULT_RETRIES and k0 < n:
                fault[k0:] = True
                self.notes.append(f"engine failed {tries} times in one chunk: rest of the "
                                  "chunk not predicted")
                break
        return self.assemble(t, pieces, n, fault), fault, events

    def assemble(self, t: np.ndarray, pieces: list[tuple[int, BlockResult]], n: int,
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

    def reinit(self, z0: float | None, a0: float, t_s: float, why: str) -> list[AlarmEvent]:
        """Re-initialise the twin at equilibrium (at z0, or at the next sample if None)."""
        try:
            if z0 is None:
                self.twin.y = None
            else:
                self.twin.reset(z0, a0)
        except Exception as exc:  # equilibrium failed: init at next sample
            self.twin.y = None
            self.notes.append(f"equilibrium at re-init failed: {exc!r}")
        self.reinitialisations += 1
        self.window_reinit += 1
        self.last_reinit_reason = why
        self.notes.append(f"twin re-initialised at t={t_s:.6f} s: {why}")
        return self.faults.set(AlarmKind.MODEL_FAULT, ALERT, "", "reinit", True, t_s,
                           f"twin re-initialised: {why}")
