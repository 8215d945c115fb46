"""The ROS side of the OPC UA server: subscribes the seals' outputs, calls their alarm
services, and runs the rclpy executor and the asyncio loop of the server each in a thread.

Per seal namespace (``opcua.seals`` of the configuration) the bridge subscribes ``seal/gap``
(reliable), ``seal/alarm_state`` (reliable, transient local: the standing alarms arrive at
once), ``seal/alarms`` and ``/diagnostics``, turns each message into a plain record of
:mod:`seal_monitor.opcua.records` in the executor's thread and hands it to the asyncio loop
with ``loop.call_soon_threadsafe``. The A&C methods, running in the loop, call
:meth:`OpcUaBridge.acknowledge` / :meth:`OpcUaBridge.shelve`: the request is queued, a guard
condition wakes the executor, which calls the service; the answer resolves a
``concurrent.futures.Future`` the loop awaits. Neither thread ever blocks on the other.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import math
import os
import queue
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm
from seal_monitor_msgs.srv import AcknowledgeAlarm, ShelveAlarm

from ..opcua import (
    AlarmEventNote,
    AlarmRecord,
    DiagUpdate,
    GapUpdate,
    OpcUaConfig,
    OpcUaError,
    SealEntry,
    SealOpcUaServer,
    ServiceAnswer,
    StateUpdate,
)
from ..twin.alarms import AlarmKind, AlarmLevel
from ..twin.names import (
    ACK_SERVICE,
    ALARMS_TOPIC,
    DIAG_TOPIC,
    GAP_TOPIC,
    NODE_NAME,
    SHELVE_SERVICE,
    STATE_TOPIC,
)
from .alarm_client import full_name

__all__ = ["OpcUaBridge", "contact_line_m", "run", "BRIDGE_NODE_NAME"]

#: The bridge's ROS node name.
BRIDGE_NODE_NAME = "seal_monitor_opcua"
_START_TIMEOUT_S = 60.0
_STOP_TIMEOUT_S = 10.0


def _t(stamp: Any) -> float:
    """builtin_interfaces/Time in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def contact_line_m(preset: str = "", seal_file: str = "") -> float:
    """The contact line of a seal [m]: the gap at which asperity contact sets in (4 sigma of
    the combined roughness; 0 for a contact seal), from its preset or seal file."""
    from ..twin.specs import contact_gap_m

    return contact_gap_m(preset, seal_file)


def _name(enum: Any, value: int) -> str:
    try:
        return str(enum(int(value)).name)
    except ValueError:
        return str(value)


def _record(a: SealAlarm) -> AlarmRecord:
    """The plain record of one SealAlarm."""
    return AlarmRecord(
        alarm_id=a.alarm_id, kind=_name(AlarmKind, a.kind), level=_name(AlarmLevel, a.level),
        active=bool(a.active),
        acknowledged=bool(a.acknowledged), latched=bool(a.latched), shelved=bool(a.shelved),
        shelved_until_s=_t(a.shelved_until), text=a.text, value=float(a.value),
        setpoint=float(a.setpoint), unit=a.unit, stamp_s=_t(a.header.stamp),
        onset_s=_t(a.onset), extreme_value=float(a.extreme_value),
        first_out=bool(a.first_out))


@dataclass
class _Window:
    """seal/gap blocks of one seal over one update period."""

    blocks: int = 0
    rejected: int = 0
    gap_min_m: float = math.inf
    liftoff_max_m: float = -math.inf
    last: GapPrediction | None = None

    def add(self, m: GapPrediction) -> None:
        self.blocks += 1
        self.rejected += int(m.samples_rejected)
        if math.isfinite(m.gap_min_m):
            self.gap_min_m = min(self.gap_min_m, m.gap_min_m)
        if math.isfinite(m.rotor_ring_liftoff_max_m):
            self.liftoff_max_m = max(self.liftoff_max_m, m.rotor_ring_liftoff_max_m)
        self.last = m


class OpcUaBridge(Node):
    """Subscribes each seal's outputs, hands records to ``sink`` (thread-safe, returns at
    once), and calls the seals' alarm services for the OPC UA methods."""

    def __init__(self, cfg: OpcUaConfig, sink: Callable[[object], None],
                 contact_lines: dict[str, float] | None = None,
                 name: str = BRIDGE_NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.cfg = cfg
        self.sink = sink
        self.contact_lines: dict[str, float] = dict(contact_lines or {})
        self._windows = {s.ns: _Window() for s in cfg.seals}
        self._seal_ids: dict[str, str] = {}
        self._twin_names = {f"{full_name(s.ns, NODE_NAME)}: twin": s.ns for s in cfg.seals}
        self._ack: dict[str, Any] = {}
        self._shelve: dict[str, Any] = {}
        deep = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for seal in cfg.seals:
            ns = seal.ns
            self.create_subscription(GapPrediction, full_name(ns, GAP_TOPIC),
                                     lambda m, ns=ns: self._on_gap(ns, m), deep)
            self.create_subscription(AlarmState, full_name(ns, STATE_TOPIC),
                                     lambda m, ns=ns: self._on_state(ns, m), latched)
            self.create_subscription(SealAlarm, full_name(ns, ALARMS_TOPIC),
                                     lambda m, ns=ns: self._on_alarm(ns, m), deep)
            self._ack[ns] = self.create_client(AcknowledgeAlarm, full_name(ns, ACK_SERVICE))
            self._shelve[ns] = self.create_client(ShelveAlarm, full_name(ns, SHELVE_SERVICE))
        self.create_subscription(DiagnosticArray, DIAG_TOPIC, self._on_diag, 100)
        self._requests: queue.SimpleQueue[tuple[Any, ...]] = queue.SimpleQueue()
        self._guard = self.create_guard_condition(self._on_requests)
        self._timer = self.create_timer(cfg.update_period_s, self._flush,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---------------------------------------------------------------- subscriptions
    def _on_gap(self, ns: str, m: GapPrediction) -> None:
        self._windows[ns].add(m)
        self._seal_ids[ns] = m.seal_id

    def _contact_line(self, ns: str, model: str) -> float:
        if ns not in self.contact_lines:  # from the preset the node names ("n370 (...)")
            preset = model.split(" (", 1)[0].strip()
            try:
                self.contact_lines[ns] = contact_line_m(preset=preset)
            except Exception as exc:  # an unknown preset: no margin, said once
                self.get_logger().warning(
                    f"{ns}: no contact line for model {model!r} ({exc}); Margin_m stays "
                    "NaN (set contact_gap_m, preset or seal_file in the configuration)")
                self.contact_lines[ns] = math.nan
        return self.contact_lines[ns]

    def _flush(self) -> None:
        for ns, w in self._windows.items():
            if w.last is None:
                continue
            m = w.last
            self.sink(GapUpdate(
                ns=ns, t_s=_t(m.header.stamp),
                gap_min_m=w.gap_min_m if math.isfinite(w.gap_min_m) else math.nan,
                liftoff_max_m=w.liftoff_max_m if math.isfinite(w.liftoff_max_m) else math.nan,
                gap_equilibrium_m=float(m.gap_equilibrium_m),
                contact_gap_m=self._contact_line(ns, m.model), seal_id=m.seal_id,
                model=m.model, blocks=w.blocks, samples_rejected=w.rejected))
            self._windows[ns] = _Window()

    def _on_state(self, ns: str, m: AlarmState) -> None:
        self.sink(StateUpdate(ns=ns, t_s=_t(m.header.stamp), seal_id=m.seal_id,
                              alarms=tuple(_record(a) for a in m.alarms),
                              first_out_alarm_id=m.first_out_alarm_id))

    def _on_alarm(self, ns: str, m: SealAlarm) -> None:
        self.sink(AlarmEventNote(ns=ns, t_s=_t(m.header.stamp), alarm_id=m.alarm_id,
                                 text=m.text))

    def _on_diag(self, m: DiagnosticArray) -> None:
        by_id = {sid: ns for ns, sid in self._seal_ids.items()}
        for s in m.status:
            ns = self._twin_names.get(s.name)
            if ns is None and s.name.endswith(": twin"):
                ns = by_id.get(s.hardware_id)
            if ns is None:
                continue
            level = s.level[0] if isinstance(s.level, (bytes, bytearray)) else int(s.level)
            self.sink(DiagUpdate(ns=ns, t_s=_t(m.header.stamp), level=int(level),
                                 message=s.message))

    # ---------------------------------------------------------------- services
    def acknowledge(self, ns: str, alarm_id: str, operator: str
                    ) -> concurrent.futures.Future[ServiceAnswer]:
        """Acknowledge ``alarm_id`` of seal ``ns`` (any thread; returns at once)."""
        return self._request("ack", ns, alarm_id, operator, 0.0)

    def shelve(self, ns: str, alarm_id: str, duration_s: float, operator: str
               ) -> concurrent.futures.Future[ServiceAnswer]:
        """Shelve ``alarm_id`` of seal ``ns`` for ``duration_s`` [s] (0 unshelves)."""
        return self._request("shelve", ns, alarm_id, operator, duration_s)

    def _request(self, action: str, ns: str, alarm_id: str, operator: str,
                 duration_s: float) -> concurrent.futures.Future[ServiceAnswer]:
        fut: concurrent.futures.Future[ServiceAnswer] = concurrent.futures.Future()
        self._requests.put((action, ns, alarm_id, operator, duration_s, fut))
        self._guard.trigger()
        return fut

    def _on_requests(self) -> None:
        while True:
            try:
                action, ns, alarm_id, operator, duration_s, fut = self._requests.get_nowait()
            except queue.Empty:
                return
            client = (self._ack if action == "ack" else self._shelve).get(ns)
            if client is None or not client.service_is_ready():
                name = full_name(ns, ACK_SERVICE if action == "ack" else SHELVE_SERVICE)
                fut.set_result(ServiceAnswer(False, "", error=f"no node offers {name}"))
                continue
            req = client.srv_type.Request()
            req.alarm_id = alarm_id
            req.operator_name = operator
            if action == "shelve":
                req.duration_s = float(duration_s)
            rfut = client.call_async(req)
            rfut.add_done_callback(lambda f, fut=fut: self._answered(f, fut))

    @staticmethod
    def _answered(rfut: Any, fut: concurrent.futures.Future[ServiceAnswer]) -> None:
        if fut.done():
            return
        res = rfut.result()
        if res is None:
            fut.set_result(ServiceAnswer(False, "", error="the service call failed"))
        else:
            fut.set_result(ServiceAnswer(bool(res.success), str(res.message),
                                         list(res.alarm_ids)))


def _configured_contact_lines(seals: tuple[SealEntry, ...]) -> dict[str, float]:
    out: dict[str, float] = {}
    for s in seals:
        if s.contact_gap_m is not None:
            out[s.ns] = s.contact_gap_m
        elif s.preset or s.seal_file:
            out[s.ns] = contact_line_m(s.preset, s.seal_file)
    return out


def run(cfg: OpcUaConfig, ros_args: list[str] | None = None) -> int:
    """Serve ``cfg`` until SIGINT/SIGTERM: 0 after a clean stop, 1 when the server could not
    start. The asyncio loop and the rclpy executor each run in a thread of their own; this
    (main) thread waits for the signal and stops both."""
    stop = threading.Event()
    got: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        got.append(signum)
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            contact = _configured_contact_lines(cfg.seals)
        except Exception as exc:  # a bad preset or seal file in the configuration
            print(f"seal-monitor opcua: contact line: {exc}", file=sys.stderr)
            return 1
        loop = asyncio.new_event_loop()
        loop_thread = threading.Thread(target=loop.run_forever, name="opcua-asyncio",
                                       daemon=True)
        loop_thread.start()
        server = SealOpcUaServer(cfg)
        try:
            asyncio.run_coroutine_threadsafe(server.start(), loop).result(_START_TIMEOUT_S)
        except (OpcUaError, OSError) as exc:
            print(f"seal-monitor opcua: {exc}", file=sys.stderr)
            loop.call_soon_threadsafe(loop.stop)
            loop_thread.join(_STOP_TIMEOUT_S)
            return 1
        rclpy.init(args=[BRIDGE_NODE_NAME, *(ros_args or [])],
                   signal_handler_options=SignalHandlerOptions.NO)
        executor = SingleThreadedExecutor()
        bridge = OpcUaBridge(cfg, lambda rec: loop.call_soon_threadsafe(server.post, rec),
                             contact, name=f"{BRIDGE_NODE_NAME}")
        server.backend = bridge
        executor.add_node(bridge)

        def spin() -> None:
            try:
                executor.spin()
            except ExternalShutdownException:
                pass

        ros_thread = threading.Thread(target=spin, name="opcua-rclpy", daemon=True)
        ros_thread.start()
        print(f"seal-monitor opcua: serving {len(cfg.seals)} seal(s) "
              f"({', '.join(s.ns for s in cfg.seals)}) on {cfg.endpoint} "
              f"(pid {os.getpid()})", flush=True)
        while not stop.wait(0.2):
            if not (ros_thread.is_alive() and loop_thread.is_alive()):
                print("seal-monitor opcua: a worker thread ended; stopping", file=sys.stderr)
                break
        try:
            asyncio.run_coroutine_threadsafe(server.stop(), loop).result(_STOP_TIMEOUT_S)
        except (concurrent.futures.TimeoutError, OpcUaError, OSError) as exc:
            print(f"seal-monitor opcua: server stop: {exc!r}", file=sys.stderr)
        loop.call_soon_threadsafe(loop.stop)
        loop_thread.join(_STOP_TIMEOUT_S)
        executor.shutdown(timeout_sec=_STOP_TIMEOUT_S)
        ros_thread.join(_STOP_TIMEOUT_S)
        bridge.destroy_node()
        rclpy.try_shutdown()
        if not loop.is_running():
            loop.close()
        print(f"seal-monitor opcua: stopped ({signal.Signals(got[0]).name if got else 'ended'})",
              flush=True)
        return 0
    finally:
        for s, h in old.items():
            signal.signal(s, h)
