"""The live digital-twin node: a thin rclpy adapter over :class:`seal_monitor.monitor.SealMonitor`.

Topics (relative, so a namespace per seal works): subscribes ``rotor/axial_displacement`` and
``rotor/angle`` (Waveform); publishes ``seal/gap`` (GapPrediction), ``seal/alarms``
(SealAlarm, reliable, deep), ``seal/alarm_state`` (AlarmState, reliable, transient-local,
depth 1) and ``/diagnostics``. Services ``seal/alarm/acknowledge``, ``seal/alarm/reset``,
``seal/alarm/shelve``. All stamps are measurement times.
"""

from __future__ import annotations

import array
import math
import os
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm, Waveform
from seal_monitor_msgs.srv import AcknowledgeAlarm, ResetAlarms, ShelveAlarm

from .. import outputs
from ..alarms import AlarmKind, AlarmLevel, StateFileError, make_alarm_id
from ..monitor import ChannelConfig, MonitorConfig, SealMonitor, load_spec

NODE_NAME = "seal_monitor"

# model parameters: fixed for the node's life (a change needs a restart)
MODEL_PARAMS = ("preset", "seal_file", "use_angle", "qos.depth", "qos.reliability",
                "seal_id", "state_file", "max_block_samples")


def _fdesc(text: str, lo: float, hi: float, step: float = 0.0) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi, step=step)])


def _idesc(text: str, lo: int, hi: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, integer_range=[
        IntegerRange(from_value=lo, to_value=hi, step=1)])


def _sdesc(text: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=text)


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


class SealMonitorNode(Node):
    """One seal's twin as a ROS 2 node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = self.declare_parameter
        p("preset", "n370", _sdesc("Seal preset name (seal-monitor presets lists them); "
                                   "model parameter: a change needs a restart"))
        p("seal_file", "", _sdesc("Seal data file (preset format); overrides preset"))
        p("seal_id", "seal", _sdesc("Seal id in every output and hardware_id"))
        p("use_angle", True, _sdesc("Subscribe rotor/angle and use it when present"))
        for ch, unit in (("axial", "m"), ("angle", "rad")):
            p(f"{ch}.sign", 1.0, _fdesc(f"{ch} probe sign (-1 for a probe mounted the other "
                                        "way round)", -1.0, 1.0, 2.0))
            p(f"{ch}.scale", 1.0, _fdesc(f"{ch} probe scale to SI ({unit} per unit, e.g. 1e-6 "
                                         "for a probe reporting um)", 1e-12, 1e6))
            p(f"{ch}.offset", 0.0, _fdesc(f"{ch} offset added after scaling [{unit}]",
                                          -1.0, 1.0))
            p(f"{ch}.max_abs", 5e-3 if ch == "axial" else 0.02,
              _fdesc(f"{ch} plausibility limit [{unit}]: larger samples are rejected",
                     1e-9, 1.0))
        p("qos.depth", 100, _idesc("Subscription queue depth", 1, 100000))
        p("qos.reliability", "reliable", _sdesc("reliable (default, nothing lost silently) "
                                                "or best_effort"))
        p("stale_s", 0.5, _fdesc("Input stale after this long without data [s]", 0.01, 3600.0))
        p("reinit_gap_s", 0.5, _fdesc("A gap in the stamps this long re-initialises the twin "
                                      "[s]", 1e-4, 3600.0))
        p("channel_skew_s", 0.1, _fdesc("How long an axial block waits for angle data [s]",
                                        0.0, 10.0))
        p("max_block_samples", 200000, _idesc("Larger blocks are rejected", 1, 10_000_000))
        p("diagnostics_period_s", 1.0, _fdesc("Period of /diagnostics [s], node clock",
                                              0.05, 60.0))
        p("state_file", "", _sdesc("File keeping latched and unacknowledged alarms across "
                                   "restarts (written atomically); empty: none"))
        gv = self.get_parameter
        spec = load_spec(gv("seal_file").value and "" or gv("preset").value,
                         gv("seal_file").value)
        cfg = MonitorConfig(
            seal_id=gv("seal_id").value, use_angle=bool(gv("use_angle").value),
            axial=ChannelConfig(gv("axial.sign").value, gv("axial.scale").value,
                                gv("axial.offset").value, gv("axial.max_abs").value),
            angle=ChannelConfig(gv("angle.sign").value, gv("angle.scale").value,
                                gv("angle.offset").value, gv("angle.max_abs").value),
            reinit_gap_s=gv("reinit_gap_s").value, channel_skew_s=gv("channel_skew_s").value,
            stale_s=gv("stale_s").value, max_block_samples=gv("max_block_samples").value,
        )
        self.monitor = SealMonitor(spec, cfg)
        # alarm setpoints as run-time parameters
        self._sp_params: dict[str, tuple[str, str]] = {}
        for aid, sp in self.monitor.alarms.setpoints.items():
            base = f"alarms.{aid}"
            for field, lo, hi in (("setpoint", -1e9, 1e9), ("deadband", 0.0, 1e9),
                                  ("on_delay_s", 0.0, 3600.0), ("off_delay_s", 0.0, 3600.0)):
                if sp.kind in (AlarmKind.SENSOR_FAULT, AlarmKind.MODEL_FAULT) and field in (
                        "setpoint", "deadband"):
                    continue
                name = f"{base}.{field}"
                p(name, float(getattr(sp, field)), _fdesc(
                    f"{aid} {field} ({sp.unit or 's'}): {sp.description}", lo, hi))
                self._sp_params[name] = (aid, field)
            for field in ("latching", "enabled"):
                name = f"{base}.{field}"
                p(name, bool(getattr(sp, field)), _sdesc(f"{aid} {field}"))
                self._sp_params[name] = (aid, field)
        self.add_on_set_parameters_callback(self._on_params)
        self._state_file = gv("state_file").value
        if self._state_file and os.path.exists(self._state_file):
            try:
                self.monitor.alarms.load_state(self._state_file)
                self.get_logger().info(f"alarm state restored from {self._state_file}")
            except (StateFileError, OSError) as exc:
                self.get_logger().error(f"state file {self._state_file} not used: {exc}")
        rel = gv("qos.reliability").value
        depth = int(gv("qos.depth").value)
        qin = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT if rel == "best_effort"
                         else ReliabilityPolicy.RELIABLE)
        self.pub_gap = self.create_publisher(GapPrediction, "seal/gap",
                                             QoSProfile(depth=100))
        self.pub_alarm = self.create_publisher(
            SealAlarm, "seal/alarms", QoSProfile(depth=1000,
                                                 reliability=ReliabilityPolicy.RELIABLE))
        self.pub_state = self.create_publisher(
            AlarmState, "seal/alarm_state",
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.sub_axial = self.create_subscription(Waveform, "rotor/axial_displacement",
                                                  self._on_axial, qin)
        self.sub_angle = None
        if cfg.use_angle:
            self.sub_angle = self.create_subscription(Waveform, "rotor/angle",
                                                      self._on_angle, qin)
        self.create_service(AcknowledgeAlarm, "seal/alarm/acknowledge", self._srv_ack)
        self.create_service(ResetAlarms, "seal/alarm/reset", self._srv_reset)
        self.create_service(ShelveAlarm, "seal/alarm/shelve", self._srv_shelve)
        self._state_version = -1
        self.create_timer(float(gv("diagnostics_period_s").value), self._on_timer)
        self._publish_state(force=True)
        self.get_logger().info(
            f"seal_monitor: {self.monitor.model_name}, seal_id {cfg.seal_id}, equilibrium "
            f"gap {self.monitor.equilibrium_gap_m * 1e6:.3f} um")

    # -------------------------------------------------------------- inputs
    def _stamp_s(self, msg: Waveform) -> float:
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _on_axial(self, msg: Waveform) -> None:
        x = np.frombuffer(msg.samples, dtype=np.float64) if isinstance(
            msg.samples, array.array) else np.asarray(msg.samples, float)
        outs = self.monitor.push_axial(self._stamp_s(msg), msg.sample_rate_hz, x,
                                       msg.header.frame_id)
        self._emit(outs)

    def _on_angle(self, msg: Waveform) -> None:
        x = np.frombuffer(msg.samples, dtype=np.float64) if isinstance(
            msg.samples, array.array) else np.asarray(msg.samples, float)
        self._emit(self.monitor.push_angle(self._stamp_s(msg), msg.sample_rate_hz, x))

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
        st = self.monitor.alarms.standing()
        if not force and st.version == self._state_version:
            return
        self._state_version = st.version
        msg = AlarmState()
        d = outputs.alarm_state(st)
        alarms = d.pop("alarms")
        fill(msg, d)
        msg.alarms = [fill(SealAlarm(), a) for a in alarms]
        self.pub_state.publish(msg)
        if self._state_file:
            try:
                self.monitor.alarms.save_state(self._state_file)
            except OSError as exc:
                self.get_logger().error(f"cannot write state file {self._state_file}: {exc}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_timer(self) -> None:
        now = self._now_s()
        self._publish_events(self.monitor.tick(now))
        self._publish_state()
        d = outputs.diagnostics(self.monitor, now, self.get_fully_qualified_name())
        msg = DiagnosticArray()
        fill(msg.header, d["header"])
        for s in d["status"]:
            st = DiagnosticStatus(level=s["level"], name=s["name"], message=s["message"],
                                  hardware_id=s["hardware_id"])
            st.values = [KeyValue(key=kv["key"], value=kv["value"]) for kv in s["values"]]
            msg.status.append(st)
        self.pub_diag.publish(msg)

    # -------------------------------------------------------------- parameters
    def _on_params(self, params) -> SetParametersResult:
        changes: list[tuple[str, str, Any]] = []
        for prm in params:
            if prm.name in MODEL_PARAMS or prm.name.split(".")[0] in ("axial", "angle"):
                return SetParametersResult(successful=False, reason=(
                    f"{prm.name} is a model parameter: it cannot be changed at run time, "
                    "restart the node with the new value"))
            if prm.name in self._sp_params:
                aid, field = self._sp_params[prm.name]
                v = prm.value
                if isinstance(v, float) and not math.isfinite(v):
                    return SetParametersResult(successful=False,
                                               reason=f"{prm.name} must be finite")
                changes.append((aid, field, v))
        for aid, field, v in changes:
            try:
                self.monitor.alarms.configure(aid, **{field: v})
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=f"{aid}: {exc}")
        return SetParametersResult(successful=True)

    # -------------------------------------------------------------- services
    def _srv_result(self, res, response):
        response.success = bool(res.success)
        response.message = res.message
        response.alarm_ids = list(res.alarm_ids)
        self._publish_events(res.events)
        self._publish_state()
        return response

    def _srv_ack(self, request, response):
        return self._srv_result(self.monitor.alarms.acknowledge(
            request.alarm_id, self._now_s(), request.operator_name), response)

    def _srv_reset(self, request, response):
        return self._srv_result(self.monitor.alarms.reset(
            request.alarm_id, self._now_s(), request.operator_name), response)

    def _srv_shelve(self, request, response):
        if request.duration_s == 0.0:
            res = self.monitor.alarms.unshelve(request.alarm_id, self._now_s(),
                                               request.operator_name)
        else:
            res = self.monitor.alarms.shelve(request.alarm_id, request.duration_s,
                                             self._now_s(), request.operator_name)
        return self._srv_result(res, response)


def alarm_id(kind: str, level: str) -> str:
    """Alarm id from kind and level names (for tools)."""
    return make_alarm_id(AlarmKind[kind], AlarmLevel[level])


def main(ros_args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; writes the state file and exits 0."""
    import signal

    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    # SIGTERM as SIGINT: a clean stop whenever it arrives, even before the executor exists
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    rclpy.init(args=["seal_monitor_node", *(ros_args or [])])
    executor = SingleThreadedExecutor()
    node = None
    try:
        node = SealMonitorNode()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            try:
                node._publish_state(force=True)
            except Exception:  # noqa: BLE001 - shutting down, context may be gone
                pass
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0
