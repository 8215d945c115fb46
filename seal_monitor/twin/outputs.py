"""Message contents as plain Python values, one definition for the live node and the result
bags of ``analyze`` (no rclpy here). Each function returns a dict keyed by the message's field
names (see msg/*.msg); nested messages are dicts, times are (sec, nanosec) dicts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .alarms import AlarmEvent, StandingAlarms, to_sec_nanosec
from .monitor import MonitorOutput, SealMonitor
from .names import NODE_NAME


def stamp(t_s: float) -> dict[str, int]:
    """builtin_interfaces/Time of a measurement time [s]."""
    sec, ns = to_sec_nanosec(t_s)
    return {"sec": sec, "nanosec": ns}


def header(t_s: float, frame_id: str = "") -> dict[str, Any]:
    """std_msgs/Header."""
    return {"stamp": stamp(t_s), "frame_id": frame_id}


def _f(x: float) -> float:
    return float(x) if math.isfinite(x) else float("nan")


def _nanmax(x: np.ndarray, default: float = 0.0) -> float:
    """The largest finite value of x (default if none)."""
    x = np.asarray(x, np.float64)
    if x.size:
        # NaN is skipped by fmax; a finite result means no +inf either, and -inf never
        # beats a finite value: then it is the largest finite one
        m = float(_FMAX(x))
        if math.isfinite(m):
            return m
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else default


_FMAX = np.fmax.reduce
_ANY = np.logical_or.reduce  # what ndarray.any() reduces with


def gap_prediction(mon: SealMonitor, out: MonitorOutput) -> dict[str, Any]:
    """seal_monitor_msgs/GapPrediction for one axial input block (processed, rejected or
    shed: gap_m is NaN where nothing was predicted, samples_rejected says how many)."""
    res = out.result
    model = mon.twin.cc
    if res is not None and res.face_contact.size:
        face = res.face_contact
        nface = face.size
        # any() and mean() of the flags: the count (a mean of 0/1 is the count over n)
        ncontact = int(np.count_nonzero(face))
        cf = res.contact_force_n
        # any(axis=0), over the rows of the transposed copy (much faster for n x few)
        iface = _ANY(np.ascontiguousarray(res.interface_contact.T), axis=1)
        ring_z = res.ring_z_m[-1] if res.ring_z_m.shape[0] else np.zeros(model.n_rings)
        sep = _nanmax(res.stator_separation_m)
    else:
        nface = ncontact = 0
        cf = np.zeros(0)
        iface = np.zeros(len(model.interface_names), bool)
        ring_z = np.full(model.n_rings, np.nan)
        sep = 0.0
    three = mon.spec.model_type == "three_mass"
    lift = out.liftoff_m if three else np.zeros(0)
    return {
        "header": header(out.stamp_s, out.frame_id),
        "seal_id": mon.config.seal_id,
        "model": mon.model_name,
        "sample_rate_hz": _f(out.sample_rate_hz),
        "gap_m": np.asarray(out.gap_m, np.float64),
        "gap_min_m": _f(out.gap_min_m),
        "gap_max_m": _f(out.gap_max_m),
        "gap_mean_m": _f(out.gap_mean_m),
        "gap_equilibrium_m": float(mon.equilibrium_gap_m),
        "rotor_ring_liftoff_m": np.asarray(lift, np.float64),
        "rotor_ring_liftoff_max_m": _nanmax(lift),
        "stator_ring_separation_max_m": sep,
        "face_contact": ncontact > 0 if nface else False,
        "face_contact_fraction": ncontact / nface if nface else 0.0,
        "contact_force_max_n": _nanmax(cf),
        "interface_names": list(model.interface_names),
        "interface_contact": [bool(b) for b in iface],
        "ring_names": list(model.ring_names),
        "ring_z_m": np.asarray(ring_z, np.float64),
        "angle_used": bool(out.angle_used),
        "samples_rejected": int(out.samples_rejected),
    }


def seal_alarm(ev: AlarmEvent) -> dict[str, Any]:
    """seal_monitor_msgs/SealAlarm of one alarm event or standing record."""
    return {
        "header": header(ev.t_s),
        "seal_id": ev.seal_id,
        "alarm_id": ev.alarm_id,
        "kind": int(ev.kind),
        "level": int(ev.level),
        "active": bool(ev.active),
        "value": _f(ev.value),
        "setpoint": _f(ev.setpoint),
        "unit": ev.unit,
        "text": ev.text,
        "acknowledged": bool(ev.acknowledged),
        "latched": bool(ev.latched),
        "shelved": bool(ev.shelved),
        "shelved_until": stamp(ev.shelved_until_s),
        "onset": stamp(ev.onset_s),
        "extreme_value": _f(ev.extreme_value),
        "first_out": bool(ev.first_out),
    }


def alarm_state(st: StandingAlarms, now_s: float | None = None) -> dict[str, Any]:
    """seal_monitor_msgs/AlarmState of the standing alarms. The stamp is the time of their
    last change; before any change (the snapshot a node publishes at start) it is ``now_s``
    [s] (the node's clock, or a bag's start offline), never 1970."""
    if math.isfinite(st.t_s):
        t_s = st.t_s
    else:
        t_s = now_s if now_s is not None and math.isfinite(now_s) else 0.0
    return {
        "header": header(t_s),
        "seal_id": st.seal_id,
        "alarms": [seal_alarm(a) for a in st.alarms],
        "first_out_alarm_id": st.first_out_id,
    }


def diagnostics(mon: SealMonitor, t_s: float, node_name: str = NODE_NAME,
                extra: dict[str, Any] | None = None, reset_window: bool = False
                ) -> dict[str, Any]:
    """diagnostic_msgs/DiagnosticArray: a status per input channel and one for the twin,
    hardware_id = seal_id, numbers as plain key/values (``extra`` goes into the twin's).
    ``reset_window`` starts a new window for the windowed values (once per period).
    The standard tasks of :mod:`seal_monitor.twin.diagnostics`."""
    from .diagnostics import compose, standard_tasks

    return compose(mon, t_s, node_name, standard_tasks(extra), reset_window=reset_window)
