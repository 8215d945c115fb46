"""/diagnostics of one seal monitor as composable tasks, without rclpy (after ROS's
``diagnostic_updater``: each task fills one status; a composite task merges several into one).

:func:`compose` runs a list of tasks over one snapshot of the monitor and returns
``diagnostic_msgs/DiagnosticArray`` as plain values (a dict keyed by the message's fields; the
node fills a message from it, ``analyze`` writes it into a result bag). The standard tasks
(:func:`standard_tasks`) give a status per input channel (:class:`ChannelTask`) and one for
the twin, composed of :class:`TwinTask` (mode, model faults, load shedding,
re-initialisations), :class:`AlarmsTask` (standing alarms, first-out, fault reasons) and
:class:`ExtraTask` (the driver's own values: the node's state file, QoS, callback times,
uptime; analyze's source; a ``state_file_error`` makes the status WARN).

Levels are those of ``diagnostic_msgs/DiagnosticStatus`` (:data:`OK` ... :data:`STALE`);
status names are ``"<node name>: <task name>"``, hardware_id the seal id.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Protocol

import numpy as np

from .monitor import SealMonitor
from .names import NODE_NAME
from .outputs import header

__all__ = [
    "CHANNEL_KEYS", "ERROR", "OK", "STALE", "WARN",
    "AlarmsTask", "ChannelTask", "CompositeTask", "DiagnosticTask", "ExtraTask", "Snapshot",
    "Status", "TwinTask", "compose", "standard_tasks",
]

OK, WARN, ERROR, STALE = 0, 1, 2, 3

#: Per-channel keys of /diagnostics, in this order (all plain numbers, booleans or text).
CHANNEL_KEYS = (
    "samples_received", "samples_processed", "samples_rejected", "samples_queued",
    "samples_missing", "samples_invalid", "samples_duplicate", "samples_block_rejected",
    "samples_shed", "samples_model_fault", "samples_disabled", "samples_rejected_window",
    "accounted", "blocks", "blocks_rejected", "sample_rate_hz", "measured_sample_rate_hz",
    "nominal_sample_rate_hz", "block_rate_hz", "nominal_block_rate_hz", "age_s", "stale",
    "flatlined", "rate_changes", "time_jumps_back", "time_jumps_forward", "first_stamp_s",
    "last_stamp_s", "last_problem",
)


class Snapshot:
    """What the tasks of one /diagnostics message look at: the monitor's counters taken
    once (``SealMonitor.diagnostics``, which starts a new window with ``reset_window``) and,
    on first use, its fault reasons."""

    def __init__(self, mon: SealMonitor, reset_window: bool = False) -> None:
        self.mon = mon
        self.diag: dict[str, dict[str, Any]] = mon.diagnostics(reset_window=reset_window)

    @cached_property
    def fault_reasons(self) -> dict[str, list[str]]:
        """``SealMonitor.fault_reasons()`` (taken once)."""
        return self.mon.fault_reasons()


@dataclass
class Status:
    """One ``diagnostic_msgs/DiagnosticStatus`` being filled (like diagnostic_updater's
    ``DiagnosticStatusWrapper``): a level, a message, values in insertion order."""

    name: str
    hardware_id: str
    level: int = OK
    message: str = ""
    values: dict[str, Any] = field(default_factory=dict)

    def summary(self, level: int, message: str) -> None:
        """Set the level and message."""
        self.level = level
        self.message = message

    def merge_summary(self, level: int, message: str) -> None:
        """The worse of the two levels; the message appended after ``"; "``."""
        self.level = max(self.level, level)
        self.message = f"{self.message}; {message}" if self.message else message

    def add(self, key: str, value: Any) -> None:
        """One key/value (a key already there keeps its place and takes the new value)."""
        self.values[key] = value

    def to_dict(self) -> dict[str, Any]:
        """The status as plain values (level as one byte, values as text key/values)."""
        return {"level": bytes([self.level]), "name": self.name, "message": self.message,
                "hardware_id": self.hardware_id, "values": key_values(self.values)}


class DiagnosticTask(Protocol):
    """One part of /diagnostics: ``name`` names its status (after the node's name)."""

    name: str

    def run(self, snap: Snapshot, stat: Status) -> None:
        """Fill ``stat`` from ``snap``."""


def _rate_problem(c: dict[str, Any]) -> str:
    nom = c.get("nominal_sample_rate_hz") or 0.0
    fs = c.get("sample_rate_hz", math.nan)
    if nom > 0 and math.isfinite(fs) and abs(fs - nom) > 0.01 * nom:
        return f"sample rate {fs:g} Hz, configured {nom:g} Hz"
    nb = c.get("nominal_block_rate_hz") or 0.0
    br = c.get("block_rate_hz", math.nan)
    if nb > 0 and math.isfinite(br) and abs(br - nb) > 0.2 * nb:
        return f"block rate {br:.3g} Hz, configured {nb:g} Hz"
    return ""


class ChannelTask:
    """One input channel ("axial" or "angle"): stale, flat-lined, no data, rejected
    samples, a sample or block rate off its configured value."""

    def __init__(self, channel: str) -> None:
        self.channel = channel
        self.name = f"{channel} input"

    def run(self, snap: Snapshot, stat: Status) -> None:
        """The channel's level, message and counters (:data:`CHANNEL_KEYS`)."""
        ch = self.channel
        d = snap.diag
        c = d[ch]
        rate = _rate_problem(c)
        if ch == "angle" and not c.get("enabled", True):
            level, msg = OK, "angle input disabled (use_angle false): twin runs axial-only"
        elif c["stale"] or c["flatlined"]:
            level = ERROR if ch == "axial" else WARN
            msg = c["last_problem"] or "stale"
            if ch == "angle":
                msg += ": twin runs axial-only"
        elif c["samples_received"] == 0:
            if ch == "angle":
                level, msg = OK, "no angle input: twin runs axial-only"
            elif d["angle"]["samples_received"]:
                level, msg = ERROR, "no axial data while the angle stream flows"
            else:
                level, msg = STALE, "no data received yet"
        elif c.get("samples_rejected_window") and c["last_problem"]:
            level, msg = WARN, c["last_problem"]
        elif rate:
            level, msg = WARN, rate
        else:
            level, msg = OK, "OK"
        stat.summary(level, msg)
        for k in CHANNEL_KEYS:
            stat.add(k, c.get(k, math.nan))
        if ch == "angle":
            stat.add("skew_s", c.get("skew_s", math.nan))


class TwinTask:
    """The twin: its mode and model; ERROR on a model fault, WARN while shedding load or
    after a re-initialisation in this window; its counters."""

    name = "twin"

    def run(self, snap: Snapshot, stat: Status) -> None:
        """The twin's level, message and counters."""
        tw = snap.diag["twin"]
        stat.summary(OK, f"{tw['mode']}, {tw['model']}")
        if (snap.mon.alarms.is_active("MODEL_FAULT.DANGER")
                or "MODEL_FAULT.DANGER" in snap.fault_reasons):
            stat.merge_summary(ERROR, "model fault: the twin could not advance")
        if tw["load_shedding"]:
            stat.merge_summary(WARN, f"load shedding: {tw['samples_shed_window']} samples shed")
        if tw["reinitialisations_window"]:
            stat.merge_summary(WARN, f"re-initialised: {tw['last_reinit_reason']}")
        for k, v in tw.items():
            stat.add(k, v)


class AlarmsTask:
    """The alarms: how many stand, the first-out, why the fault alarms stand (values only)."""

    name = "alarms"

    def run(self, snap: Snapshot, stat: Status) -> None:
        """The alarm values."""
        st = snap.mon.alarms.standing()
        stat.add("standing_alarms", len(st.alarms))
        stat.add("first_out", st.first_out_id)
        stat.add("fault_reasons", "; ".join(f"{k}: {','.join(v)}"
                                            for k, v in snap.fault_reasons.items()))


class ExtraTask:
    """The driver's own values, as given (the node: ``state_file``, ``state_file_error``,
    ``qos_reliability``, ``callback_max_s``, ``uptime_s``; analyze: ``source``). A non-empty
    ``state_file_error`` makes the status WARN: alarms would not survive a restart."""

    name = "extra"

    def __init__(self, values: dict[str, Any] | None) -> None:
        self.values = dict(values or {})

    def run(self, snap: Snapshot, stat: Status) -> None:
        """The values (and the state file's warning)."""
        err = self.values.get("state_file_error")
        if err:
            stat.merge_summary(WARN, f"{err} (alarms would not survive a restart)")
        for k, v in self.values.items():
            stat.add(k, v)


class CompositeTask:
    """Several tasks filling one status, in order (diagnostic_updater's
    ``CompositeDiagnosticTask``): the worst level, the messages joined by ``"; "``."""

    def __init__(self, name: str, tasks: Sequence[DiagnosticTask]) -> None:
        self.name = name
        self.tasks = list(tasks)

    def run(self, snap: Snapshot, stat: Status) -> None:
        """Each task in turn on the same status."""
        for task in self.tasks:
            task.run(snap, stat)


def standard_tasks(extra: dict[str, Any] | None = None) -> list[DiagnosticTask]:
    """The seal monitor's /diagnostics: axial input, angle input, then the twin (twin,
    alarms and ``extra`` composed into one status)."""
    return [ChannelTask("axial"), ChannelTask("angle"),
            CompositeTask("twin", [TwinTask(), AlarmsTask(), ExtraTask(extra)])]


def compose(mon: SealMonitor, t_s: float, node_name: str = NODE_NAME,
            tasks: Sequence[DiagnosticTask] | None = None, reset_window: bool = False
            ) -> dict[str, Any]:
    """``diagnostic_msgs/DiagnosticArray`` at measurement/clock time ``t_s`` [s]: one status
    per task (default :func:`standard_tasks`), named ``"<node_name>: <task name>"``,
    hardware_id = seal id. ``reset_window`` starts a new window for the windowed values
    (once per period)."""
    snap = Snapshot(mon, reset_window=reset_window)
    sid = mon.config.seal_id
    statuses = []
    for task in (tasks if tasks is not None else standard_tasks()):
        stat = Status(name=f"{node_name}: {task.name}", hardware_id=sid)
        task.run(snap, stat)
        statuses.append(stat.to_dict())
    return {"header": header(t_s), "status": statuses}


def key_values(d: dict[str, Any]) -> list[dict[str, str]]:
    """``diagnostic_msgs/KeyValue`` list of plain values (booleans "true"/"false", floats
    to 9 significant digits)."""
    out = []
    for k, v in d.items():
        if isinstance(v, (bool, np.bool_)):
            s = "true" if v else "false"
        elif isinstance(v, (float, np.floating)):
            s = f"{float(v):.9g}"
        else:
            s = str(v)
        out.append({"key": k, "value": s})
    return out
