"""The live digital-twin node: a thin rclpy adapter over
:class:`seal_monitor.twin.monitor.SealMonitor`.

Topics (relative, so a namespace per seal works): subscribes ``rotor/axial_displacement`` and
``rotor/angle`` (Waveform; reliable or best effort, parameter ``qos.reliability``); publishes
``seal/gap`` (GapPrediction, one per input block), ``seal/alarms`` (SealAlarm, reliable, deep),
``seal/alarm_state`` (AlarmState, reliable, transient-local, depth 1) and ``/diagnostics``
(once per ``diagnostics_period_s`` of the node clock, so it follows sim time). Services
``seal/alarm/acknowledge``, ``seal/alarm/reset``, ``seal/alarm/shelve``. All output stamps are
measurement times. docs/node.md has the whole reference.

The executor is never blocked for long: subscription callbacks only queue the block and work
the queue for at most ``WORK_BUDGET_S``; a steady-clock timer works the rest; queued blocks
older than ``max_latency_s`` are shed (counted, diagnosed, the twin re-initialised).
"""

from __future__ import annotations

import array
import gc
import math
import os
import re
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm, Waveform
from seal_monitor_msgs.srv import AcknowledgeAlarm, ResetAlarms, ShelveAlarm

from ..physics.presets import PresetError, list_presets
from ..twin import outputs
from ..twin.alarms import AlarmKind, AlarmLevel, StateFileError, make_alarm_id
from ..twin.monitor import ChannelConfig, MonitorConfig, SealMonitor, load_spec

NODE_NAME = "seal_monitor"
WORK_BUDGET_S = 0.05  # [s] wall time of processing per executor callback
WORK_PERIOD_S = 0.02  # [s] steady clock: the backlog timer
TICK_PERIOD_S = 0.1  # [s] node clock: staleness, shelving expiry, blocks waiting for angle
CHUNK_SAMPLES = 512  # largest processing chunk; under WORK_BUDGET_S the monitor sizes chunks
#: from its measured processing rate (at least monitor.MIN_CHUNK), so one chunk fits the budget
EXIT_BAD_CONFIG = 2
#: Environment variable (tests only): comma-separated measurement times [s] at which the
#: twin's state is made non-finite, to exercise MODEL_FAULT handling in a live node.
INJECT_ENV = "SEAL_MONITOR_INJECT_MODEL_FAULT_AT"
_SEAL_ID_RE = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")


class StartupError(RuntimeError):
    """The node cannot start with this configuration (the message says why)."""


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
    Param("preset", "n370", "Seal preset name (seal-monitor presets lists them); ignored "
          "when seal_file is set"),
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
          "as missing samples)", choices=("reliable", "best_effort")),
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
    Param("diagnostics_period_s", 1.0, "Period of /diagnostics, node clock [s]", 0.05, 60.0),
    Param("state_file", "", "File keeping latched and unacknowledged alarms across restarts "
          "(written atomically). Empty: $ROS_HOME/seal_monitor/<seal_id>.json (ROS_HOME "
          "defaults to ~/.ros; a temp dir if not writable); 'none': no state file"),
)
PARAM_BY_NAME = {p.name: p for p in PARAMS}
ALARM_FIELDS = (("setpoint", -1e9, 1e9), ("deadband", 0.0, 1e9), ("on_delay_s", 0.0, 3600.0),
                ("off_delay_s", 0.0, 3600.0))


def default_state_dir() -> Path:
    """Where state files go by default: $ROS_HOME/seal_monitor (ROS_HOME defaulting to
    ~/.ros), or a folder in the temp dir when that is not writable."""
    base = os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros")
    for cand in (Path(base) / "seal_monitor",
                 Path(tempfile.gettempdir()) / f"seal_monitor-{os.getuid()}"):
        try:
            cand.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(cand, os.W_OK | os.X_OK):
            return cand
    raise StartupError("no writable folder for the state file (set state_file)")


def resolve_state_file(value: str, seal_id: str) -> str:
    """The state file path of parameter ``state_file`` ("" default, "none" off -> "")."""
    if value.strip().lower() == "none":
        return ""
    if value:
        return os.path.abspath(os.path.expanduser(value))
    return str(default_state_dir() / f"{seal_id}.json")


def fill(msg: Any, values: dict[str, Any]) -> Any:
    """Set a ROS message's fields from a dict of plain values (nested dicts for messages)."""
    for k, v in values.items():
        if isinstance(v, dict):
            fill(getattr(msg, k), v)
        elif isinstance(v, np.ndarray):
            setattr(msg, k, array.array("d", np.ascontiguousarray(v, np.float64).tobytes()))
        else:
            setattr(msg, k, v)
    return msg


def _samples(msg: Waveform) -> np.ndarray:
    s = msg.samples
    if isinstance(s, array.array) and s.typecode == "d":
        return np.frombuffer(s, dtype=np.float64)
    return np.asarray(s, dtype=np.float64)


class SealMonitorNode(Node):
    """One seal's twin as a ROS 2 node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._started = False
        self._callback_max_s = 0.0
        self._t_wall0 = time.monotonic()
        self.add_on_set_parameters_callback(self._on_params)
        for prm in PARAMS:
            self.declare_parameter(prm.name, prm.default, prm.descriptor())
        gv = self._value
        seal_id = gv("seal_id")
        if not _SEAL_ID_RE.match(seal_id):
            raise StartupError(f"seal_id {seal_id!r}: use 1-64 letters, digits, _ or -")
        seal_file = gv("seal_file")
        preset = "" if seal_file else gv("preset")
        if preset and preset not in list_presets():
            raise StartupError(f"preset: unknown preset {preset!r}; known: "
                               f"{', '.join(list_presets())}")
        try:
            spec = load_spec(preset, seal_file)
        except PresetError as exc:
            raise StartupError(str(exc)) from None
        cfg = MonitorConfig(
            seal_id=seal_id, use_angle=bool(gv("use_angle")),
            axial=self._channel_config("axial"), angle=self._channel_config("angle"),
            reinit_gap_s=gv("reinit_gap_s"), channel_skew_s=gv("channel_skew_s"),
            stale_s=gv("stale_s"), max_block_samples=gv("max_block_samples"),
            max_latency_s=gv("max_latency_s"), chunk_samples=CHUNK_SAMPLES,
        )
        try:
            self.monitor = SealMonitor(spec, cfg)
        except PresetError as exc:
            raise StartupError(f"{'seal_file' if seal_file else 'preset'}: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - any failure to build is a bad seal file
            raise StartupError(f"seal model {spec.name!r} cannot be built: {exc!r}") from None
        self.monitor.warm_up()  # load/compile the engine now, not in the first callback
        inject = os.environ.get(INJECT_ENV, "").strip()
        if inject:
            self.monitor.inject_model_fault_at_s = sorted(float(x) for x in inject.split(","))
            self.get_logger().warning(f"TEST ONLY: model faults injected at {inject} s")
        self._declare_alarm_params()
        self._state_file = resolve_state_file(gv("state_file"), seal_id)
        self._state_error = ""
        if self._state_file:
            try:
                os.makedirs(os.path.dirname(self._state_file), exist_ok=True)
            except OSError as exc:
                self._state_error = f"cannot create the state file's folder: {exc}"
                self.get_logger().error(self._state_error)
        self._restore_state()
        rel = gv("qos.reliability")
        qin = QoSProfile(depth=int(gv("qos.depth")), history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT if rel == "best_effort"
                         else ReliabilityPolicy.RELIABLE)
        self.pub_gap = self.create_publisher(
            GapPrediction, "seal/gap", QoSProfile(depth=1000,
                                                  reliability=ReliabilityPolicy.RELIABLE))
        self.pub_alarm = self.create_publisher(
            SealAlarm, "seal/alarms", QoSProfile(depth=1000,
                                                 reliability=ReliabilityPolicy.RELIABLE))
        self.pub_state = self.create_publisher(
            AlarmState, "seal/alarm_state",
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.sub_axial = self.create_subscription(
            Waveform, "rotor/axial_displacement", lambda msg: self._on_block("axial", msg), qin)
        self.sub_angle = None
        if cfg.use_angle:
            self.sub_angle = self.create_subscription(
                Waveform, "rotor/angle", lambda msg: self._on_block("angle", msg), qin)
        self.create_service(AcknowledgeAlarm, "seal/alarm/acknowledge", self._srv_ack)
        self.create_service(ResetAlarms, "seal/alarm/reset", self._srv_reset)
        self.create_service(ShelveAlarm, "seal/alarm/shelve", self._srv_shelve)
        self._state_version = -1
        self._saved_version = self.monitor.alarms.version
        self.create_timer(float(gv("diagnostics_period_s")), self._on_diagnostics)
        self.create_timer(TICK_PERIOD_S, self._on_tick)
        self.create_timer(WORK_PERIOD_S, self._on_work, clock=Clock(
            clock_type=ClockType.STEADY_TIME))
        self._publish_state(force=True)
        self._started = True
        self.get_logger().info(
            f"seal_monitor: {self.monitor.model_name}, seal_id {seal_id}, equilibrium gap "
            f"{self.monitor.equilibrium_gap_m * 1e6:.3f} um, "
            f"{'axial+angle' if cfg.use_angle else 'axial-only'}, qos {rel}, state file "
            f"{self._state_file or 'none'}")

    # -------------------------------------------------------------- set-up
    def _value(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _channel_config(self, ch: str) -> ChannelConfig:
        gv = self._value
        return ChannelConfig(sign=gv(f"{ch}.sign"), scale=gv(f"{ch}.scale"),
                             offset=gv(f"{ch}.offset"), max_abs=gv(f"{ch}.max_abs"),
                             flatline_s=gv(f"{ch}.flatline_s"),
                             nominal_rate_hz=gv(f"{ch}.nominal_rate_hz"),
                             nominal_block_rate_hz=gv(f"{ch}.nominal_block_rate_hz"))

    def _declare_alarm_params(self) -> None:
        """Alarm setpoints as run-time parameters ``alarms.<KIND>.<LEVEL>.<field>``; values
        from a parameter file are applied together (ALERT/DANGER order does not matter)."""
        self._sp_params: dict[str, tuple[str, str]] = {}
        pending: list[tuple[str, str, Any]] = []
        for aid, sp in self.monitor.alarms.setpoints.items():
            state = sp.kind in (AlarmKind.SENSOR_FAULT, AlarmKind.MODEL_FAULT)
            for fld, lo, hi in ALARM_FIELDS:
                if state and fld in ("setpoint", "deadband"):
                    continue
                name = f"alarms.{aid}.{fld}"
                self._sp_params[name] = (aid, fld)
                desc = ParameterDescriptor(
                    description=f"{aid} {fld} [{'s' if 'delay' in fld else sp.unit or '-'}]: "
                                f"{sp.description} (run time)",
                    floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])
                v = self.declare_parameter(name, float(getattr(sp, fld)), desc).value
                if v != getattr(sp, fld):
                    pending.append((aid, fld, v))
            for fld in ("latching", "enabled"):
                name = f"alarms.{aid}.{fld}"
                self._sp_params[name] = (aid, fld)
                v = self.declare_parameter(name, bool(getattr(sp, fld)), ParameterDescriptor(
                    description=f"{aid} {fld} (run time)")).value
                if v != getattr(sp, fld):
                    pending.append((aid, fld, v))
        err = self._apply_alarm_changes(pending)
        if err:
            raise StartupError(err)

    def _apply_alarm_changes(self, changes: list[tuple[str, str, Any]]) -> str | None:
        """Apply setpoint changes, retrying in any order (a pair's check depends on the
        other); all or nothing. Returns the refusal reason, or None."""
        mgr = self.monitor.alarms
        before = mgr.setpoints
        todo = list(changes)
        done: list[tuple[str, str, Any]] = []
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

    def _restore_state(self) -> None:
        path = self._state_file
        if not path or not os.path.exists(path):
            return
        try:
            st = self.monitor.alarms.load_state(path)
            self.get_logger().info(f"alarm state restored from {path}: "
                                   f"{len(st.alarms)} standing alarms")
        except (StateFileError, OSError, ValueError) as exc:
            keep = f"{path}.bad-{int(time.time())}"
            try:
                os.replace(path, keep)
            except OSError:
                keep = path
            self.get_logger().error(f"state file {path} not used ({exc}); kept as {keep}")

    # -------------------------------------------------------------- inputs
    def _clock_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _meas_now(self) -> float:
        t = self.monitor.measurement_now(self._clock_s())
        return t if math.isfinite(t) else 0.0

    @staticmethod
    def _stamp_s(msg: Waveform) -> float:
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _timed(self, fn: Callable[[], None]) -> None:
        t0 = time.perf_counter()
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - a callback must never kill the node
            self.get_logger().error(f"callback failed: {exc!r}")
        self._callback_max_s = max(self._callback_max_s, time.perf_counter() - t0)

    def _ingest(self, channel: str, msg: Waveform) -> None:
        """Queue one block in the monitor (cheap: processing comes later, with a budget)."""
        clock: float | None = self._clock_s()
        if clock == 0.0:
            clock = None  # sim time before the first /clock: arrival time unknown yet
        if channel == "axial":
            self.monitor.push_axial(self._stamp_s(msg), msg.sample_rate_hz, _samples(msg),
                                    msg.header.frame_id, clock_s=clock, defer=True)
        else:
            self.monitor.push_angle(self._stamp_s(msg), msg.sample_rate_hz, _samples(msg),
                                    clock_s=clock, defer=True)

    def _drain(self, limit: int = 5000) -> int:
        """Take every block waiting in the subscriptions' queues now (the executor takes one
        per subscription and wait): nothing waits in DDS while the twin works, so a block
        is never late, lost or taken for stale because processing was busy."""
        n = 0
        for sub, channel in ((self.sub_axial, "axial"), (self.sub_angle, "angle")):
            while sub is not None and n < limit:
                try:
                    with sub.handle:
                        info = sub.handle.take_message(Waveform, False)
                except Exception:  # noqa: BLE001 - no drain: the executor delivers them
                    break
                if info is None:
                    break
                self._ingest(channel, info[0])
                n += 1
        return n

    def _on_block(self, channel: str, msg: Waveform) -> None:
        """A block arrived on ``channel`` ("axial" or "angle"): queue it with whatever else
        waits, then process."""
        def run() -> None:
            self._ingest(channel, msg)
            self._drain()
            self._work()
        self._timed(run)

    def _work(self) -> None:
        """Shed what waited too long, then process for at most WORK_BUDGET_S."""
        self.monitor.shed_stale_backlog()
        self._emit(self.monitor.process(max_wall_s=WORK_BUDGET_S))

    def _on_work(self) -> None:
        def run() -> None:
            self._drain()
            if self.monitor.queued_blocks:
                self._work()
        self._timed(run)

    def _emit(self, outs) -> None:
        for out in outs:
            self.pub_gap.publish(fill(GapPrediction(), outputs.gap_prediction(self.monitor,
                                                                              out)))
            self._publish_events(out.events)
        self._publish_events(self.monitor.take_events())
        self._publish_state()

    def _publish_events(self, events) -> None:
        for ev in events:
            self.pub_alarm.publish(fill(SealAlarm(), outputs.seal_alarm(ev)))

    def _publish_state(self, force: bool = False) -> None:
        mgr = self.monitor.alarms
        if not force and not mgr.changed_since(self._state_version):
            return
        st = mgr.standing()
        self._state_version = st.version
        if st.version != self._saved_version:
            self.save_state()  # persisted before it is announced: a kill loses nothing shown
        msg = AlarmState()
        d = outputs.alarm_state(st)
        alarms = d.pop("alarms")
        fill(msg, d)
        msg.alarms = [fill(SealAlarm(), a) for a in alarms]
        self.pub_state.publish(msg)

    def save_state(self) -> bool:
        """Write the state file (atomic); False (logged) when it cannot be written."""
        if not self._state_file:
            return True
        try:
            self.monitor.alarms.save_state(self._state_file)
            self._saved_version = self.monitor.alarms.version
            self._state_error = ""
            return True
        except (OSError, ValueError) as exc:
            if not self._state_error:
                self.get_logger().error(f"cannot write state file {self._state_file}: {exc}")
            self._state_error = f"cannot write state file: {exc}"
            return False

    # -------------------------------------------------------------- timers
    def _on_tick(self) -> None:
        def run() -> None:
            self._drain()  # judge staleness on what has arrived, not on what is still queued
            clock = self._clock_s()
            if clock == 0.0:  # sim time, no /clock yet: no time base to judge anything by
                self._work()
                return
            self._publish_events(self.monitor.tick(self.monitor.measurement_now(clock),
                                                   clock_s=clock))
            self._work()
        self._timed(run)

    def _on_diagnostics(self) -> None:
        def run() -> None:
            now = self._clock_s()
            extra = {
                "state_file": self._state_file or "none",
                "state_file_error": self._state_error,
                "qos_reliability": self._value("qos.reliability"),
                "callback_max_s": self._callback_max_s,
                "uptime_s": time.monotonic() - self._t_wall0,
            }
            self._callback_max_s = 0.0
            d = outputs.diagnostics(self.monitor, now, self.get_fully_qualified_name(),
                                    extra=extra, reset_window=True)
            msg = DiagnosticArray()
            fill(msg.header, d["header"])
            for s in d["status"]:
                st = DiagnosticStatus(level=s["level"], name=s["name"], message=s["message"],
                                      hardware_id=s["hardware_id"])
                st.values = [KeyValue(key=kv["key"], value=kv["value"]) for kv in s["values"]]
                msg.status.append(st)
            self.pub_diag.publish(msg)
        self._timed(run)

    # -------------------------------------------------------------- parameters
    def _on_params(self, params) -> SetParametersResult:
        alarm_changes: list[tuple[str, str, Any]] = []
        runtime: list[tuple[str, Any]] = []
        for prm in params:
            spec = PARAM_BY_NAME.get(prm.name)
            if spec is not None:
                why = spec.problem(prm.value)
                if why:
                    return SetParametersResult(successful=False, reason=why)
                if self._started and not spec.runtime:
                    return SetParametersResult(successful=False, reason=(
                        f"{prm.name} is a model parameter: it cannot be changed at run time; "
                        "restart the node with the new value"))
                runtime.append((prm.name, prm.value))
            elif prm.name in getattr(self, "_sp_params", {}):
                v = prm.value
                if isinstance(v, float) and not math.isfinite(v):
                    return SetParametersResult(successful=False,
                                               reason=f"{prm.name} must be finite")
                if self._started:
                    aid, fld = self._sp_params[prm.name]
                    alarm_changes.append((aid, fld, v))
        if not self._started:
            return SetParametersResult(successful=True)
        if alarm_changes:
            err = self._apply_alarm_changes(alarm_changes)
            if err:
                return SetParametersResult(successful=False, reason=err)
            self._publish_state()
        cfg = self.monitor.config
        for name, v in runtime:
            if name in ("stale_s", "reinit_gap_s", "channel_skew_s", "max_latency_s"):
                setattr(cfg, name, float(v))
            elif name.endswith(".nominal_rate_hz") or name.endswith(".nominal_block_rate_hz"):
                ch, fld = name.split(".")
                setattr(getattr(cfg, ch), "nominal_rate_hz" if fld == "nominal_rate_hz"
                        else "nominal_block_rate_hz", float(v))
        return SetParametersResult(successful=True)

    # -------------------------------------------------------------- services
    def _srv_result(self, res, response):
        response.success = bool(res.success)
        response.message = res.message
        response.alarm_ids = list(res.alarm_ids)
        self._publish_events(res.events)
        self._publish_state()
        return response

    def _service(self, request, response, call: Callable[[str, float, str], Any]):
        try:
            aid = str(request.alarm_id).strip()
            if not aid:
                response.success = False
                response.message = "alarm_id is empty (give an alarm id or 'all')"
                return response
            return self._srv_result(call(aid, self._meas_now(), request.operator_name),
                                    response)
        except Exception as exc:  # noqa: BLE001 - a bad request must not kill the node
            response.success = False
            response.message = f"request failed: {exc!r}"
            return response

    def _srv_ack(self, request, response):
        return self._service(request, response, self.monitor.alarms.acknowledge)

    def _srv_reset(self, request, response):
        return self._service(request, response, self.monitor.alarms.reset)

    def _srv_shelve(self, request, response):
        d = request.duration_s
        mgr = self.monitor.alarms
        if d == 0.0:
            return self._service(request, response, mgr.unshelve)
        return self._service(request, response,
                             lambda aid, t, op: mgr.shelve(aid, d, t, op))

    # -------------------------------------------------------------- shutdown
    def shutdown(self) -> None:
        """Write the alarm state (and try a last state message) before the node goes."""
        self.save_state()
        try:
            self._publish_state(force=True)
        except Exception:  # noqa: BLE001 - the context may already be shutting down
            pass


def alarm_id(kind: str, level: str) -> str:
    """Alarm id from kind and level names (for tools)."""
    return make_alarm_id(AlarmKind[kind], AlarmLevel[level])


class _StopDuringStartup(BaseException):
    """SIGINT/SIGTERM while the node is still being set up."""


def _startup_message(exc: BaseException) -> str:
    """One line naming the offending parameter and why it was refused."""
    text = str(exc)
    if isinstance(exc, ParameterException) and ": " in text:
        text, name = text.rsplit(": ", 1)
        if "Reason: " in text:
            text = text.split("Reason: ", 1)[1]
        if isinstance(exc, InvalidParameterTypeException):
            text += " (a double needs a decimal point, e.g. 1.0)"
        return f"parameter {name}: {text}"
    return text


def _freeze_startup_objects() -> None:
    """Move everything start-up created (rclpy, numpy, scipy, the compiled engine, the film
    model: some 10^5 objects) out of the cyclic garbage collector's reach (``gc.freeze``):
    a full collection then looks at what the node allocates while it runs, instead of
    pausing the executor for ~15-20 ms (measured here) whenever one comes due, a pause that
    lands on whichever block is being processed."""
    gc.collect()
    gc.freeze()


def main(ros_args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; writes the state file and exits 0. A bad
    configuration is reported in one line on stderr with exit status 2; a signal during
    start-up (the engine warm-up can take a while on a cold cache) ends it at once, exit 0."""
    stop: list[int] = []
    starting = [True]

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)
        if starting[0]:
            raise _StopDuringStartup()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    # A signal that lands while C code is calling back into Python (llvmlite loading the
    # cached engine does) raises inside the callback, where the exception cannot propagate:
    # Python reports it as "Exception ignored" with a traceback and start-up goes on. The
    # stop is recorded all the same (the main loop then ends at once): no report for it.
    default_hook = sys.unraisablehook

    def unraisable(info: Any) -> None:
        if not isinstance(info.exc_value, _StopDuringStartup):
            default_hook(info)

    sys.unraisablehook = unraisable
    holder: list[SealMonitorNode] = []
    try:
        return _run(ros_args or [], stop, starting, holder)
    except _StopDuringStartup:
        print(f"seal_monitor: stopped by {signal.Signals(stop[0]).name} while starting",
              file=sys.stderr)
        return 0
    finally:
        starting[0] = False
        if holder:
            holder[0].destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
        sys.unraisablehook = default_hook


def _run(ros_args: list[str], stop: list[int], starting: list[bool],
         holder: list[SealMonitorNode]) -> int:
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    try:
        rclpy.init(args=["seal_monitor_node", *ros_args],
                   signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - bad ROS arguments
        print(f"seal_monitor: cannot start: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    try:
        node = SealMonitorNode()
    except (StartupError, PresetError, ParameterException, InvalidParameterValueException,
            InvalidParameterTypeException, ValueError) as exc:
        print(f"seal_monitor: cannot start: {_startup_message(exc)}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    holder.append(node)
    starting[0] = False
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    _freeze_startup_objects()
    while not stop and rclpy.ok():
        try:
            executor.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            break
    node.get_logger().info(f"stopping on {signal.Signals(stop[0]).name if stop else 'shutdown'}")
    node.shutdown()
    return 0
