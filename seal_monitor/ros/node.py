"""The live digital-twin node: a thin rclpy adapter over
:class:`seal_monitor.twin.monitor.SealMonitor`.

Topics (relative, so a namespace per seal works; names in :mod:`seal_monitor.twin.names`):
subscribes ``rotor/axial_displacement`` and ``rotor/angle`` (Waveform; reliable or best effort,
parameter ``qos.reliability``); publishes ``seal/gap`` (GapPrediction, one per input block),
``seal/alarms`` (SealAlarm, reliable, deep), ``seal/alarm_state`` (AlarmState, reliable,
transient-local, depth 1) and ``/diagnostics`` (once per ``diagnostics_period_s`` of the node
clock, so it follows sim time). Services ``seal/alarm/acknowledge``, ``seal/alarm/reset``,
``seal/alarm/shelve``. All output stamps are measurement times. docs/node.md has the whole
reference.

The node's collaborators: :mod:`.params` (declare, validate in on_set, apply in post_set),
:mod:`.qos` (the profiles, chosen once here), :mod:`.services` (the alarm services),
:mod:`.diagnostics` (the DiagnosticArray) and :mod:`.state_file`.

The executor is never blocked for long: subscription callbacks only queue the block and work
the queue for at most ``WORK_BUDGET_S``; a steady-clock timer works the rest; queued blocks
older than ``max_latency_s`` are shed (counted, diagnosed, the twin re-initialised).
"""

from __future__ import annotations

import gc
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.node import Node
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm, Waveform

from ..physics.presets import PresetError, list_presets
from ..twin import outputs
from ..twin.alarms import AlarmEvent, AlarmKind, AlarmLevel, StandingAlarms
from ..twin.feed import MonitorFeed
from ..twin.monitor import MonitorConfig, MonitorOutput, SealMonitor, load_spec
from ..twin.names import (
    ALARMS_TOPIC,
    ANGLE_TOPIC,
    AXIAL_TOPIC,
    DIAG_TOPIC,
    EXECUTABLE,
    GAP_TOPIC,
    NODE_NAME,
    STATE_TOPIC,
    TICK_PERIOD_S,
)
from .diagnostics import NodeDiagnostics
from .errors import StartupError
from .messages import fill, samples, stamp_s
from .params import SEAL_ID_RE, USE_SIM_TIME, WEAKENING_PARAM, NodeParameters
from .qos import node_profiles
from .services import AlarmServices
from .state_file import AlarmStateFile, resolve_state_file

__all__ = ["SealMonitorNode", "StartupError", "main", "run_nodes", "startup_message",
           "STARTUP_ERRORS", "NodeBuilder", "WORK_BUDGET_S", "WORK_PERIOD_S", "CHUNK_SAMPLES",
           "EXIT_BAD_CONFIG", "INJECT_ENV"]

WORK_BUDGET_S = 0.05  # [s] wall time of processing per executor callback
WORK_PERIOD_S = 0.02  # [s] steady clock: the backlog timer
CHUNK_SAMPLES = 512  # largest processing chunk; under WORK_BUDGET_S the monitor sizes chunks
#: from its measured processing rate (at least monitor.MIN_CHUNK), so one chunk fits the budget
EXIT_BAD_CONFIG = 2
#: Environment variable (tests only): comma-separated measurement times [s] at which the
#: twin's state is made non-finite, to exercise MODEL_FAULT handling in a live node.
INJECT_ENV = "SEAL_MONITOR_INJECT_MODEL_FAULT_AT"
CLOCK_WATCH_PERIOD_S = 0.25  # [s] steady clock: the sim-time watchdog
#: The alarm of a node on sim time that has no /clock: it has no time to judge anything by.
CLOCK_FAULT = (AlarmKind.SENSOR_FAULT, AlarmLevel.DANGER, "clock")


class SealMonitorNode(Node):
    """One seal's twin as a ROS 2 node: drives a :class:`MonitorFeed` from its callbacks and
    timers and is the feed's sink (``on_output``, ``on_events``, ``on_state`` publish)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        t_wall0 = time.monotonic()
        self._params = NodeParameters(self)
        gv = self._params.value
        seal_id = gv("seal_id")
        if not SEAL_ID_RE.match(seal_id):
            raise StartupError(f"seal_id {seal_id!r}: use 1-64 letters, digits, _ or -")
        cfg = MonitorConfig(
            seal_id=seal_id, use_angle=bool(gv("use_angle")),
            axial=self._params.channel_config("axial"),
            angle=self._params.channel_config("angle"),
            reinit_gap_s=gv("reinit_gap_s"), channel_skew_s=gv("channel_skew_s"),
            stale_s=gv("stale_s"), max_block_samples=gv("max_block_samples"),
            max_latency_s=gv("max_latency_s"), chunk_samples=CHUNK_SAMPLES,
        )
        self.monitor = self._build_monitor(gv("preset"), gv("seal_file"), cfg)
        self._params.declare_alarms(self.monitor)
        self._state_file = resolve_state_file(gv("state_file"), seal_id, self.get_namespace())
        self._store = AlarmStateFile(self._state_file, self.monitor.alarms, self.get_logger(),
                                     owner=self.get_fully_qualified_name())
        try:
            lost = self._store.restore(self._clock_s() or time.time())
        except BaseException:
            self._store.release()
            raise
        self.feed = MonitorFeed(self.monitor, self)
        rel = gv("qos.reliability")
        qos = node_profiles(gv("qos.depth"), rel)
        self.pub_gap = self.create_publisher(GapPrediction, GAP_TOPIC, qos.gap)
        self.pub_alarm = self.create_publisher(SealAlarm, ALARMS_TOPIC, qos.alarms)
        self.pub_state = self.create_publisher(AlarmState, STATE_TOPIC, qos.state)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAG_TOPIC, qos.diagnostics)
        self.sub_axial = self.create_subscription(
            Waveform, AXIAL_TOPIC, lambda msg, info: self._on_block("axial", msg, info),
            qos.inputs)
        self.sub_angle = None
        if cfg.use_angle:
            self.sub_angle = self.create_subscription(
                Waveform, ANGLE_TOPIC, lambda msg, info: self._on_block("angle", msg, info),
                qos.inputs)
        self._alarm_services = AlarmServices(self, self.monitor.alarms, self._meas_now,
                                             self._publish_answer,
                                             allow_weakening=bool(gv(WEAKENING_PARAM)))
        self._diag = NodeDiagnostics(self.monitor, self.get_fully_qualified_name(), rel,
                                     t_wall0)
        self.create_timer(float(gv("diagnostics_period_s")), self._on_diagnostics)
        self.create_timer(TICK_PERIOD_S, self._on_tick)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(WORK_PERIOD_S, self._on_work, clock=steady)
        self._clock_timeout_s = float(gv("clock_timeout_s"))
        self._diag_period_s = float(gv("diagnostics_period_s"))
        self._clock_zero_since: float | None = None  # [s, monotonic] sim time reads 0 since
        self._clock_fault = False
        self._steady_diag_at = 0.0  # [s, monotonic] last /diagnostics from the watchdog
        self.create_timer(CLOCK_WATCH_PERIOD_S, self._on_clock_watch, clock=steady)
        self.feed.emit_events(lost)
        self.feed.publish_state(force=True)
        self._params.start(self.feed.publish_state)
        self.get_logger().info(
            f"seal_monitor: {self.monitor.model_name}, seal_id {seal_id}, equilibrium gap "
            f"{self.monitor.equilibrium_gap_m * 1e6:.3f} um, "
            f"{'axial+angle' if cfg.use_angle else 'axial-only'}, qos {rel}, state file "
            f"{self._state_file or 'none'}")

    # -------------------------------------------------------------- set-up
    def _build_monitor(self, preset: str, seal_file: str, cfg: MonitorConfig) -> SealMonitor:
        """The monitor of the seal named by parameters ``preset`` / ``seal_file``, its engine
        loaded (or compiled) now rather than in the first callback."""
        preset = "" if seal_file else preset
        if preset and preset not in list_presets():
            raise StartupError(f"preset: unknown preset {preset!r}; known: "
                               f"{', '.join(list_presets())}")
        try:
            spec = load_spec(preset, seal_file)
        except PresetError as exc:
            raise StartupError(str(exc)) from None
        try:
            monitor = SealMonitor(spec, cfg)
        except PresetError as exc:
            raise StartupError(f"{'seal_file' if seal_file else 'preset'}: {exc}") from None
        except Exception as exc:  # any failure to build is a bad seal file
            raise StartupError(f"seal model {spec.name!r} cannot be built: {exc!r}") from None
        monitor.warm_up()
        inject = os.environ.get(INJECT_ENV, "").strip()
        if inject:
            monitor.inject_model_fault_at_s = sorted(float(x) for x in inject.split(","))
            self.get_logger().warning(f"TEST ONLY: model faults injected at {inject} s")
        return monitor

    # -------------------------------------------------------------- inputs
    def _clock_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _meas_now(self) -> float:
        t = self.monitor.measurement_now(self._clock_s())
        return t if math.isfinite(t) else 0.0

    def _timed(self, fn: Callable[[], None]) -> None:
        """Run one callback's work: never raises; its wall time and this thread's CPU time
        go to /diagnostics (``callback_max_s``, ``cpu_s``)."""
        t0 = time.perf_counter()
        c0 = time.thread_time()
        try:
            fn()
        except Exception as exc:  # a callback must never kill the node
            self.get_logger().error(f"callback failed: {exc!r}")
        self._diag.record_callback(time.perf_counter() - t0, time.thread_time() - c0)

    def _ingest(self, channel: str, msg: Waveform, info: Any = None) -> None:
        """Queue one block in the monitor (cheap: processing comes later, with a budget);
        info: its DDS message info (the publication sequence number tells two publishers)."""
        seq = info.get("publication_sequence_number") if isinstance(info, dict) else None
        if isinstance(seq, int) and 0 < seq < 2**63:  # (unknown: 0 or the max)
            self.monitor.note_sequence(channel, seq)
        clock: float | None = self._clock_s()
        if clock == 0.0:
            clock = None  # sim time before the first /clock: arrival time unknown yet
        self.feed.push(channel, stamp_s(msg.header.stamp), msg.sample_rate_hz, samples(msg),
                       msg.header.frame_id, clock_s=clock, defer=True)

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
                except Exception:  # no drain: the executor delivers them
                    break
                if info is None:
                    break
                self._ingest(channel, info[0], info[1])
                n += 1
        return n

    def _on_block(self, channel: str, msg: Waveform, info: Any = None) -> None:
        """A block arrived on ``channel`` ("axial" or "angle") with its message info: queue
        it with whatever else waits, then process."""
        def run() -> None:
            self._ingest(channel, msg, info)
            self._drain()
            self._work()
        self._timed(run)

    def _work(self) -> None:
        """Shed what waited too long, then process for at most WORK_BUDGET_S."""
        self.feed.process(max_wall_s=WORK_BUDGET_S)

    def _on_work(self) -> None:
        def run() -> None:
            self._drain()
            if self.monitor.queued_blocks:
                self._work()
        self._timed(run)

    # -------------------------------------------------------------- the feed's sink
    def on_output(self, out: MonitorOutput) -> None:
        """One axial block's output: its GapPrediction."""
        self.pub_gap.publish(fill(GapPrediction(), outputs.gap_prediction(self.monitor, out)))

    def on_events(self, events: Iterable[AlarmEvent]) -> None:
        """Alarm events: a SealAlarm each."""
        for ev in events:
            self.pub_alarm.publish(fill(SealAlarm(), outputs.seal_alarm(ev)))

    def on_state(self, st: StandingAlarms) -> None:
        """The standing alarms changed: persisted before it is announced (a kill loses
        nothing shown), then the latched AlarmState."""
        if st.version != self._store.saved_version:
            self.save_state()
        msg = AlarmState()
        d = outputs.alarm_state(st, now_s=self._clock_s())
        alarms = d.pop("alarms")
        fill(msg, d)
        msg.alarms = [fill(SealAlarm(), a) for a in alarms]
        self.pub_state.publish(msg)

    def on_timer(self, t_s: float) -> None:
        """Offline timers only (the node has its own): nothing."""

    def on_diagnostics(self, t_s: float) -> None:
        """Offline timers only (the node's /diagnostics timer publishes): nothing."""

    def _publish_answer(self, events: Iterable[AlarmEvent]) -> None:
        """After an operator request: its events, then the new alarm state."""
        self.feed.emit_events(list(events))
        self.feed.publish_state()

    def save_state(self) -> bool:
        """Write the state file (atomic); False (logged) when it cannot be written."""
        return self._store.save()

    # -------------------------------------------------------------- timers
    def _on_tick(self) -> None:
        def run() -> None:
            self._drain()  # judge staleness on what has arrived, not on what is still queued
            clock = self._clock_s()
            if clock == 0.0:  # sim time, no /clock yet: no time base to judge anything by
                self._work()
                return
            self.feed.tick(self.monitor.measurement_now(clock), clock_s=clock)
            self._work()
        self._timed(run)

    def _on_diagnostics(self) -> None:
        def run() -> None:
            self.pub_diag.publish(self._diag.array(self._clock_s(), self._state_file,
                                                   self._store.error, self._clock_problem()))
        self._timed(run)

    def _clock_problem(self) -> str:
        """What is wrong with the node clock ("" when fine)."""
        if not self._clock_fault:
            return ""
        return (f"{USE_SIM_TIME} is true but no /clock for {self._clock_timeout_s:g} s: the "
                "node has no time (staleness is not judged, shelving does not expire)")

    def _on_clock_watch(self) -> None:
        """Steady clock: on sim time with no /clock (the ROS clock reads 0) for
        ``clock_timeout_s``, raise SENSOR_FAULT.DANGER.clock and publish /diagnostics from
        here (the node-clock timer does not run); /clock coming clears it."""
        def run() -> None:
            sim = bool(self.get_parameter(USE_SIM_TIME).value)
            zero = sim and self._clock_s() == 0.0
            now = time.monotonic()
            if not zero:
                self._clock_zero_since = None
                if self._clock_fault:
                    self._set_clock_fault(False, "/clock received")
                return
            if self._clock_zero_since is None:
                self._clock_zero_since = now
            if not self._clock_fault and now - self._clock_zero_since >= self._clock_timeout_s:
                self._set_clock_fault(True, self._clock_problem_text())
            if self._clock_fault and now - self._steady_diag_at >= self._diag_period_s:
                self._steady_diag_at = now
                self._on_diagnostics()
        self._timed(run)

    def _clock_problem_text(self) -> str:
        self._clock_fault = True
        return f"clock: {self._clock_problem()}"

    def _set_clock_fault(self, active: bool, text: str) -> None:
        self._clock_fault = active
        alarms = self.monitor.alarms
        t = self._meas_now() if not active else (
            alarms.now_s if math.isfinite(alarms.now_s) else 0.0)
        kind, level, channel = CLOCK_FAULT
        if active:  # (rclpy refuses two severities from one call site)
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)
        events = alarms.set_state(kind, level, active, t, text, channel=channel)
        self.feed.emit_events(events)
        self.feed.publish_state()

    # -------------------------------------------------------------- shutdown
    def shutdown(self) -> None:
        """Write the alarm state (and try a last state message) before the node goes."""
        self.save_state()
        try:
            self.feed.publish_state(force=True)
        except Exception:  # the context may already be shutting down
            pass
        self._store.release()

    def destroy_node(self) -> None:
        """Destroy the node and give its state file's lock up."""
        store = getattr(self, "_store", None)
        if store is not None:
            store.release()
        super().destroy_node()


#: What a node's constructor raises for a bad configuration (reported in one line, exit 2).
STARTUP_ERRORS = (StartupError, PresetError, ParameterException,
                  InvalidParameterValueException, InvalidParameterTypeException, ValueError)


class _StopDuringStartup(BaseException):
    """SIGINT/SIGTERM while the node is still being set up."""


def startup_message(exc: BaseException) -> str:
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
    return run_nodes(ros_args or [], lambda nodes: nodes.append(SealMonitorNode()))


#: Builds the process's nodes into the list it is given (so the ones built before a failure
#: are destroyed); raises :class:`StartupError` (or a parameter error) when one cannot start.
NodeBuilder = Callable[[list["SealMonitorNode"]], None]


def run_nodes(ros_args: list[str], build: NodeBuilder) -> int:
    """Initialise rclpy with ``ros_args``, build the nodes (``build``) and spin them in one
    executor until SIGINT/SIGTERM; then each writes its state file; exit 0. A bad
    configuration: one line on stderr, exit 2. A signal during start-up: exit 0 at once.
    (:func:`main` runs one node; :mod:`.plant` runs several.)"""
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
        return _run(ros_args, stop, starting, holder, build)
    except _StopDuringStartup:
        print(f"seal_monitor: stopped by {signal.Signals(stop[0]).name} while starting",
              file=sys.stderr)
        return 0
    finally:
        starting[0] = False
        for node in holder:
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
        sys.unraisablehook = default_hook


def _run(ros_args: list[str], stop: list[int], starting: list[bool],
         holder: list[SealMonitorNode], build: NodeBuilder) -> int:
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    try:
        rclpy.init(args=[EXECUTABLE, *ros_args],
                   signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # bad ROS arguments
        print(f"seal_monitor: cannot start: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    try:
        build(holder)
    except STARTUP_ERRORS as exc:
        print(f"seal_monitor: cannot start: {startup_message(exc)}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    starting[0] = False
    executor = SingleThreadedExecutor()
    for node in holder:
        executor.add_node(node)
    _freeze_startup_objects()
    while not stop and rclpy.ok():
        try:
            executor.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            break
    for node in holder:  # each writes its state file, whatever another one does
        try:
            node.get_logger().info(
                f"stopping on {signal.Signals(stop[0]).name if stop else 'shutdown'}")
            node.shutdown()
        except Exception as exc:
            print(f"seal_monitor: {node.get_fully_qualified_name()}: shutdown failed: "
                  f"{exc!r}", file=sys.stderr)
    return 0
