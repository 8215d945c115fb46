"""The node's parameters: declared here (descriptors, ranges), validated in the
``on_set_parameters`` callback and applied in the ``post_set_parameters`` callback.

As in the ROS 2 demos (``demo_nodes_py``'s parameter callbacks), the validation callback
has no side effects: it only answers accepted or refused (with the reason). What an accepted
change does (new alarm setpoints, new run-time limits of the monitor) happens in the
post-set callback, after rclpy has stored the values. Alarm setpoint changes are checked as a
whole by the alarm manager: the validation tries them on a scratch manager holding the same
setpoints, so the real one is changed only once rclpy has accepted the set.

Model parameters (``runtime=False``) are read once at start; a change at run time is refused.
So is, unless ``allow_runtime_weakening`` was true at start, a run-time change that weakens
protection (:func:`weakening_problem`): taking an alarm out of service, moving a DANGER
setpoint to the less severe side, lengthening a DANGER's on-delay, un-latching a DANGER, and
switching the clock (``use_sim_time``). Every change requested after start is logged with
what it carried (values cut short) and the answer. docs/node.md has the table.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node

from ..twin.alarms import AlarmKind, AlarmLevel, AlarmManager
from ..twin.alarms.manage import clip_text
from ..twin.monitor import ChannelConfig, SealMonitor
from ..twin.names import DEFAULT_PRESET, DIAG_PERIOD_S
from .errors import StartupError
from .qos import RELIABILITY_CHOICES

__all__ = ["Param", "PARAMS", "PARAM_BY_NAME", "ALARM_FIELDS", "SEAL_ID_RE",
           "NodeParameters", "apply_alarm_changes", "weakening_problem", "WEAKENING_PARAM",
           "USE_SIM_TIME", "checked_value"]

#: A valid ``seal_id``.
SEAL_ID_RE = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")
#: Numeric fields of an alarm setpoint parameter ``alarms.<KIND>.<LEVEL>.<field>``: (field,
#: lower bound, upper bound) of its descriptor.
ALARM_FIELDS = (("setpoint", -1e9, 1e9), ("deadband", 0.0, 1e9), ("on_delay_s", 0.0, 3600.0),
                ("off_delay_s", 0.0, 3600.0))
#: Boolean fields of an alarm setpoint parameter.
ALARM_FLAGS = ("latching", "enabled")
#: Run-time parameters that are fields of :class:`MonitorConfig` of the same name [s].
_CONFIG_FIELDS = ("stale_s", "reinit_gap_s", "channel_skew_s", "max_latency_s")
#: The start-up parameter that lets run-time changes weaken protection.
WEAKENING_PARAM = "allow_runtime_weakening"
#: rclpy's clock parameter.
USE_SIM_TIME = "use_sim_time"


@dataclass(frozen=True)
class Param:
    """One node parameter: default, description, range and whether it may change at run
    time (model parameters need a restart)."""

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    step: float = 0.0
    runtime: bool = False
    choices: tuple[str, ...] = ()

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor: type, description, range (rclpy checks these too)."""
        text = self.description + ("" if self.runtime else
                                   " (model parameter: a change needs a restart)")
        d = ParameterDescriptor(description=text)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        if isinstance(self.default, bool):
            d.type = ParameterType.PARAMETER_BOOL
        elif isinstance(self.default, int):
            d.type = ParameterType.PARAMETER_INTEGER
            if self.lo is not None and self.hi is not None:
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi),
                                                step=1)]
        elif isinstance(self.default, float):
            d.type = ParameterType.PARAMETER_DOUBLE
            if self.lo is not None and self.hi is not None:
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(self.lo), to_value=float(self.hi), step=self.step)]
        else:
            d.type = ParameterType.PARAMETER_STRING
        return d

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is refused, or None (type and range are checked by rclpy too)."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be finite, got {value!r}"
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {'|'.join(self.choices)}, got {value!r}"
        if isinstance(value, (int, float)) and not isinstance(value, bool) and (
                self.lo is not None and self.hi is not None):
            if not self.lo <= value <= self.hi:
                return f"{self.name} must be in [{self.lo:g}, {self.hi:g}], got {value!r}"
            if self.step and value not in (self.lo, self.hi):
                return f"{self.name} must be {self.lo:g} or {self.hi:g}, got {value!r}"
        return None


def _channel_params(ch: str, unit: str, max_abs: float) -> list[Param]:
    example = "1e-6 for a probe reporting um" if ch == "axial" else (
        "1e-3 for a probe reporting mrad")
    return [
        Param(f"{ch}.sign", 1.0, f"{ch} probe sign: 1.0, or -1.0 for a probe mounted the other "
              "way round", -1.0, 1.0, 2.0),
        Param(f"{ch}.scale", 1.0, f"{ch} probe scale to SI ({unit} per probe unit, e.g. "
              f"{example}); > 0", 1e-12, 1e6),
        Param(f"{ch}.offset", 0.0, f"{ch} offset added after scaling [{unit}]", -1.0, 1.0),
        Param(f"{ch}.max_abs", max_abs, f"{ch} plausibility limit [{unit}] after conversion: "
              "larger samples are rejected (SENSOR_FAULT)", 1e-9, 1.0),
        Param(f"{ch}.flatline_s", 1.0, f"{ch} probe flat-lined (identical samples) for this "
              "long is a SENSOR_FAULT [s]", 0.01, 3600.0),
        Param(f"{ch}.nominal_rate_hz", 0.0, f"configured {ch} sample rate [Hz], compared "
              "with the measured one in /diagnostics; 0: not checked", 0.0, 1e7, runtime=True),
        Param(f"{ch}.nominal_block_rate_hz", 0.0, f"configured {ch} blocks per second [Hz], "
              "compared with the measured one in /diagnostics; 0: not checked", 0.0, 1e5,
              runtime=True),
    ]


PARAMS: tuple[Param, ...] = (
    Param("preset", DEFAULT_PRESET, "Seal preset name (seal-monitor presets lists them); "
          "ignored when seal_file is set"),
    Param("seal_file", "", "Seal data file (preset format, loaded safely); overrides preset"),
    Param("seal_id", "seal", "Seal id in every output, hardware_id of /diagnostics and name "
          "of the state file (letters, digits, _ and -)"),
    Param("use_angle", True, "Subscribe rotor/angle and use the tilt when it is present; "
          "false: axial-only"),
    *_channel_params("axial", "m", 5e-3),
    *_channel_params("angle", "rad", 0.02),
    Param("qos.depth", 100, "Subscription queue depth (KEEP_LAST)", 1, 100000),
    Param("qos.reliability", "reliable", "Subscription reliability: reliable (nothing lost "
          "silently) or best_effort (for publishers that offer only that; a lost block shows "
          "as missing samples)", choices=RELIABILITY_CHOICES),
    Param("stale_s", 0.5, "An input is stale (SENSOR_FAULT) after this long without data, "
          "node clock [s]", 0.01, 3600.0, runtime=True),
    Param("reinit_gap_s", 0.5, "A gap in the stamps this long, or a jump back, "
          "re-initialises the twin [s]", 1e-4, 3600.0, runtime=True),
    Param("channel_skew_s", 0.1, "How long an axial block waits for angle data, measurement "
          "time [s]", 0.0, 10.0, runtime=True),
    Param("max_block_samples", 200000, "Blocks with more samples are rejected (counted)", 1,
          10_000_000),
    Param("max_latency_s", 2.0, "Load shedding: blocks queued longer than this (wall clock) "
          "are dropped, counted and diagnosed [s]", 0.05, 3600.0, runtime=True),
    Param("diagnostics_period_s", DIAG_PERIOD_S, "Period of /diagnostics, node clock [s]",
          0.05, 60.0),
    Param("state_file", "", "File keeping latched and unacknowledged alarms across restarts "
          "(written atomically, locked, HMAC-keyed). Empty: $ROS_HOME/seal_monitor/<namespace>/"
          "<seal_id>.json (ROS_HOME defaults to ~/.ros; a temp dir if not writable); a folder: "
          "<folder>/<seal_id>.json; 'none': no state file"),
    Param("clock_timeout_s", 10.0, "With use_sim_time: no /clock for this long (steady "
          "clock) is a SENSOR_FAULT DANGER on channel 'clock', and /diagnostics says so [s]",
          0.1, 3600.0),
    Param(WEAKENING_PARAM, False, "Allow run-time changes that weaken protection (disable an "
          "alarm, a less severe DANGER setpoint, a longer DANGER on-delay, an unlatched "
          "DANGER, shelving a DANGER, switching use_sim_time); false refuses them"),
)
PARAM_BY_NAME = {p.name: p for p in PARAMS}

def checked_value(name: str, value: Any) -> Any:
    """``value`` (as a YAML file gives it) as parameter ``name`` takes it: an integer where a
    double is wanted becomes a float; refused (:class:`StartupError` naming the parameter and
    why) when its type is wrong or its own checks (:meth:`Param.problem`, the finite alarm
    setpoints) refuse it. Alarm setpoint names are checked against the seal's setpoints only
    when the node is built; any other name not in :data:`PARAMS` is refused."""
    prm = PARAM_BY_NAME.get(name)
    if name == USE_SIM_TIME:
        want: type = bool
    elif prm is not None:
        want = type(prm.default)
    else:
        parts = name.split(".")
        if len(parts) != 4 or parts[0] != "alarms":
            raise StartupError(f"parameter {name}: not a parameter of the node")
        if parts[3] in ALARM_FLAGS:
            want = bool
        elif parts[3] in (f for f, _, _ in ALARM_FIELDS):
            want = float
        else:
            raise StartupError(f"parameter {name}: an alarm setpoint has no field "
                               f"{parts[3]!r} (fields: "
                               f"{', '.join([f for f, _, _ in ALARM_FIELDS] + list(ALARM_FLAGS))})")
    if want is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, want) or (want is int and isinstance(value, bool)):
        raise StartupError(f"parameter {name}: expected a {want.__name__}, got {value!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise StartupError(f"parameter {name}: must be finite, got {value!r}")
    why = prm.problem(value) if prm is not None else None
    if why:  # (it names the parameter)
        raise StartupError(f"parameter {why}")
    return value


#: One alarm setpoint change: (setpoint id, field, value).
AlarmChange = tuple[str, str, Any]


def apply_alarm_changes(mgr: AlarmManager, changes: list[AlarmChange]) -> str | None:
    """Apply setpoint changes to ``mgr``, retrying in any order (a pair's check depends on
    the other); all or nothing. Returns the refusal reason, or None."""
    before = mgr.setpoints
    todo = list(changes)
    done: list[AlarmChange] = []
    last_err = ""
    while todo:
        progress = False
        for ch in list(todo):
            aid, fld, v = ch
            res = mgr.configure(aid, **{fld: v})
            if res.success:
                todo.remove(ch)
                done.append(ch)
                progress = True
            else:
                last_err = f"alarms.{aid}.{fld} = {v!r} refused: {res.message}"
        if not progress:
            for aid, fld, _ in reversed(done):  # roll back
                mgr.configure(aid, **{fld: getattr(before[aid], fld)})
            return last_err
    return None


def alarm_change_problem(mgr: AlarmManager, changes: list[AlarmChange]) -> str | None:
    """Why :func:`apply_alarm_changes` would refuse ``changes`` on ``mgr``, or None; ``mgr``
    is not touched (the changes are tried on a scratch manager with the same setpoints)."""
    if not changes:
        return None
    return apply_alarm_changes(AlarmManager(mgr.seal_id, mgr.setpoints), changes)


def _refused(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def weakening_problem(mgr: AlarmManager, changes: list[AlarmChange]) -> str | None:
    """Why these setpoint changes weaken protection, or None: an alarm taken out of service,
    a DANGER setpoint moved to the less severe side (higher for a high alarm, lower for
    LOW_GAP), a longer DANGER on-delay, a DANGER no longer latching."""
    sps = mgr.setpoints
    for aid, fld, v in changes:
        sp = sps.get(aid)
        if sp is None:
            continue
        old = getattr(sp, fld, None)
        why = ""
        if fld == "enabled" and old and not v:
            why = "takes the alarm out of service"
        elif sp.level == AlarmLevel.DANGER:
            if fld == "setpoint" and sp.direction in ("high", "low") and (
                    (v > old) if sp.direction == "high" else (v < old)):
                why = f"moves the DANGER setpoint to the less severe side ({old!r} -> {v!r})"
            elif fld == "on_delay_s" and v > old:
                why = f"lengthens the DANGER on-delay ({old!r} -> {v!r} s)"
            elif fld == "latching" and old and not v:
                why = "un-latches a DANGER"
        if why:
            return (f"alarms.{aid}.{fld}: refused: the change {why}, which weakens "
                    f"protection; start the node with {WEAKENING_PARAM}:=true to allow it")
    return None


def _carried(params: list[Any]) -> str:
    return ", ".join(f"{clip_text(p.name, 64)}={clip_text(p.value)}" for p in params)


class NodeParameters:
    """The node's parameters: declares them on ``node`` and installs the validation
    (``on_set``) and application (``post_set``) callbacks.

    Until :meth:`start` every value is accepted that passes its own checks (the node reads
    them while it builds the monitor); after it, model parameters are refused and run-time
    ones are applied to the monitor.
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._monitor: SealMonitor | None = None
        self.allow_weakening = False
        self._on_alarms_changed: Callable[[], None] = lambda: None
        self.started = False
        #: alarm parameter name -> (setpoint id, field)
        self.setpoint_params: dict[str, tuple[str, str]] = {}
        node.add_on_set_parameters_callback(self.validate)
        node.add_post_set_parameters_callback(self.apply)
        for prm in PARAMS:
            node.declare_parameter(prm.name, prm.default, prm.descriptor())

    def value(self, name: str) -> Any:
        """The parameter's current value."""
        return self._node.get_parameter(name).value

    def channel_config(self, ch: str) -> ChannelConfig:
        """Probe conversion and checks of channel ``ch`` ("axial" or "angle")."""
        gv = self.value
        return ChannelConfig(sign=gv(f"{ch}.sign"), scale=gv(f"{ch}.scale"),
                             offset=gv(f"{ch}.offset"), max_abs=gv(f"{ch}.max_abs"),
                             flatline_s=gv(f"{ch}.flatline_s"),
                             nominal_rate_hz=gv(f"{ch}.nominal_rate_hz"),
                             nominal_block_rate_hz=gv(f"{ch}.nominal_block_rate_hz"))

    def declare_alarms(self, monitor: SealMonitor) -> None:
        """Alarm setpoints as run-time parameters ``alarms.<KIND>.<LEVEL>.<field>``; values
        from a parameter file are applied together (ALERT/DANGER order does not matter).
        Raises :class:`StartupError` when the alarm manager refuses them."""
        self._monitor = monitor
        node = self._node
        pending: list[AlarmChange] = []
        for aid, sp in monitor.alarms.setpoints.items():
            state = sp.kind in (AlarmKind.SENSOR_FAULT, AlarmKind.MODEL_FAULT)
            for fld, lo, hi in ALARM_FIELDS:
                if state and fld in ("setpoint", "deadband"):
                    continue
                name = f"alarms.{aid}.{fld}"
                self.setpoint_params[name] = (aid, fld)
                desc = ParameterDescriptor(
                    description=f"{aid} {fld} [{'s' if 'delay' in fld else sp.unit or '-'}]: "
                                f"{sp.description} (run time)",
                    floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])
                v = node.declare_parameter(name, float(getattr(sp, fld)), desc).value
                if v != getattr(sp, fld):
                    pending.append((aid, fld, v))
            for fld in ALARM_FLAGS:
                name = f"alarms.{aid}.{fld}"
                self.setpoint_params[name] = (aid, fld)
                v = node.declare_parameter(name, bool(getattr(sp, fld)), ParameterDescriptor(
                    description=f"{aid} {fld} (run time)")).value
                if v != getattr(sp, fld):
                    pending.append((aid, fld, v))
        err = apply_alarm_changes(monitor.alarms, pending)
        if err:
            raise StartupError(err)

    def start(self, on_alarms_changed: Callable[[], None]) -> None:
        """From now on refuse model parameters and apply run-time ones;
        ``on_alarms_changed`` runs after a setpoint change was applied."""
        self._on_alarms_changed = on_alarms_changed
        self.allow_weakening = bool(self.value(WEAKENING_PARAM))
        self.started = True

    def _split(self, params: list[Any]) -> tuple[list[AlarmChange], list[tuple[str, Any]]]:
        alarm_changes: list[AlarmChange] = []
        runtime: list[tuple[str, Any]] = []
        for prm in params:
            if prm.name in PARAM_BY_NAME:
                runtime.append((prm.name, prm.value))
            elif prm.name in self.setpoint_params:
                aid, fld = self.setpoint_params[prm.name]
                alarm_changes.append((aid, fld, prm.value))
        return alarm_changes, runtime

    # ------------------------------------------------------------ callbacks
    def validate(self, params: list[Any]) -> SetParametersResult:
        """``on_set_parameters`` callback: accept or refuse (with the reason); no effect
        beyond a log line of what was asked and the answer (after start)."""
        res = self._validate(params)
        if self.started:
            log = self._node.get_logger()
            if res.successful:
                log.info(f"parameter change: {_carried(params)}: accepted")
            else:
                log.warning(f"parameter change: {_carried(params)}: refused: {res.reason}")
        return res

    def _validate(self, params: list[Any]) -> SetParametersResult:
        for prm in params:
            if (prm.name == USE_SIM_TIME and self.started and not self.allow_weakening
                    and prm.value != self.value(USE_SIM_TIME)):
                return _refused(
                    f"{USE_SIM_TIME} cannot be switched at run time (the clock would stop: "
                    "no staleness watchdog, no /diagnostics); restart the node with the new "
                    f"value, or start it with {WEAKENING_PARAM}:=true")
            spec = PARAM_BY_NAME.get(prm.name)
            if spec is not None:
                why = spec.problem(prm.value)
                if why:
                    return _refused(why)
                if self.started and not spec.runtime:
                    return _refused(
                        f"{prm.name} is a model parameter: it cannot be changed at run time; "
                        "restart the node with the new value")
            elif prm.name in self.setpoint_params:
                v = prm.value
                if isinstance(v, float) and not math.isfinite(v):
                    return _refused(f"{prm.name} must be finite")
        if self.started and self._monitor is not None:
            changes = self._split(params)[0]
            if not self.allow_weakening:
                err = weakening_problem(self._monitor.alarms, changes)
                if err:
                    return _refused(err)
            err = alarm_change_problem(self._monitor.alarms, changes)
            if err:
                return _refused(err)
        return SetParametersResult(successful=True)

    def apply(self, params: list[Any]) -> None:
        """``post_set_parameters`` callback: put accepted run-time values into effect."""
        if not self.started or self._monitor is None:
            return  # start-up: the node reads the values itself
        alarm_changes, runtime = self._split(params)
        if alarm_changes:
            err = apply_alarm_changes(self._monitor.alarms, alarm_changes)
            if err:  # validated on the same setpoints: cannot happen
                self._node.get_logger().error(f"accepted alarm setpoints not applied: {err}")
            self._on_alarms_changed()
        cfg = self._monitor.config
        for name, v in runtime:
            if name in _CONFIG_FIELDS:
                setattr(cfg, name, float(v))
            elif name.endswith(".nominal_rate_hz") or name.endswith(".nominal_block_rate_hz"):
                ch, fld = name.split(".")
                setattr(getattr(cfg, ch), fld, float(v))
