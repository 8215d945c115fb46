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


def stamp(t_s: float) -> dict[str, int]:
    """builtin_interfaces/Time of a measurement time [s]."""
    sec, ns = to_sec_nanosec(t_s)
    return {"sec": sec, "nanosec": ns}


def header(t_s: float, frame_id: str = "") -> dict[str, Any]:
    """std_msgs/Header."""
    return {"stamp": stamp(t_s), "frame_id": frame_id}


def _f(x: float) -> float:
    return float(x) if math.isfinite(x) else float("nan")


def gap_prediction(mon: SealMonitor, out: MonitorOutput) -> dict[str, Any]:
    """seal_monitor_msgs/GapPrediction for one processed axial block."""
    res = out.result
    model = mon.twin.cc
    if res is not None:
        face = res.face_contact
        nface = face.size
        cf = res.contact_force_n
        iface = res.interface_contact.any(axis=0)
        ring_z = res.ring_z_m[-1] if res.ring_z_m.shape[0] else np.zeros(model.n_rings)
        sep = float(np.max(res.stator_separation_m)) if res.stator_separation_m.size else 0.0
    else:
        face = np.zeros(0, bool)
        nface = 0
        cf = np.zeros(0)
        iface = np.zeros(len(model.interface_names), bool)
        ring_z = np.full(model.n_rings, np.nan)
        sep = 0.0
    three = mon.spec.model_type == "three_mass"
    lift = out.liftoff_m if three else np.zeros(0)
    lf = lift[np.isfinite(lift)]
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
        "rotor_ring_liftoff_max_m": float(lf.max()) if lf.size else 0.0,
        "stator_ring_separation_max_m": sep,
        "face_contact": bool(face.any()) if nface else False,
        "face_contact_fraction": float(face.mean()) if nface else 0.0,
        "contact_force_max_n": float(cf.max()) if cf.size else 0.0,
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


def alarm_state(st: StandingAlarms) -> dict[str, Any]:
    """seal_monitor_msgs/AlarmState of the standing alarms."""
    return {
        "header": header(st.t_s if math.isfinite(st.t_s) else 0.0),
        "seal_id": st.seal_id,
        "alarms": [seal_alarm(a) for a in st.alarms],
        "first_out_alarm_id": st.first_out_id,
    }


OK, WARN, ERROR, STALE = 0, 1, 2, 3


def diagnostics(mon: SealMonitor, t_s: float, node_name: str = "seal_monitor"
                ) -> dict[str, Any]:
    """diagnostic_msgs/DiagnosticArray: a status per input channel and one for the twin,
    hardware_id = seal_id, numbers as plain key/values."""
    d = mon.diagnostics()
    sid = mon.config.seal_id
    statuses = []
    for ch in ("axial", "angle"):
        c = d[ch]
        if c["stale"] or c["flatlined"]:
            level, msg = (ERROR if ch == "axial" else WARN), c["last_problem"] or "stale"
        elif c["samples_received"] == 0:
            if ch == "angle":
                level, msg = OK, "no angle input: twin runs axial-only"
            else:
                level, msg = STALE, "no data received yet"
        elif c["samples_rejected"] and c["last_problem"]:
            level, msg = WARN, c["last_problem"]
        else:
            level, msg = OK, "OK"
        statuses.append({
            "level": bytes([level]), "name": f"{node_name}: {ch} input", "message": msg,
            "hardware_id": sid, "values": _kv(c),
        })
    tw = d["twin"]
    level = OK
    msg = f"{tw['mode']}, {tw['model']}"
    if tw["model_faults"]:
        level, msg = WARN, f"{msg}; {tw['model_faults']} model faults"
    if mon.notes:
        msg = f"{msg}; last: {mon.notes[-1]}"
    st = mon.alarms.standing()
    tvals = dict(tw)
    tvals["standing_alarms"] = len(st.alarms)
    tvals["first_out"] = st.first_out_id
    statuses.append({"level": bytes([level]), "name": f"{node_name}: twin", "message": msg,
                     "hardware_id": sid, "values": _kv(tvals)})
    return {"header": header(t_s), "status": statuses}


def _kv(d: dict[str, Any]) -> list[dict[str, str]]:
    out = []
    for k, v in d.items():
        if isinstance(v, bool):
            s = "true" if v else "false"
        elif isinstance(v, float):
            s = f"{v:.9g}"
        else:
            s = str(v)
        out.append({"key": k, "value": s})
    return out
