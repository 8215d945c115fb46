"""A live console for one or more seals: the standing alarms on start (latched topic), each
alarm event as it arrives, and a line a second of gap statistics per seal
(``seal-monitor watch``: :func:`run_watch`)."""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Any, TextIO

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm

from ..twin.alarms import AlarmKind
from ..twin.names import ALARMS_TOPIC, GAP_TOPIC, STATE_TOPIC
from .alarm_client import full_name
from .messages import stamp_s
from .qos import latched_profile, output_profile

__all__ = ["KIND_NAMES", "WATCH_NODE_NAME", "SealView", "Watcher", "format_alarm", "run_watch",
           "stamp_s"]

#: The console's node name (``_<pid>`` appended by :func:`run_watch`).
WATCH_NODE_NAME = "seal_monitor_watch"

#: SealAlarm.kind -> its name (the alarm manager's table, not a copy).
KIND_NAMES = {k.value: k.name for k in AlarmKind}


def _num(x: float, scale: float = 1.0, fmt: str = ".3f") -> str:
    return "nan" if not math.isfinite(x) else format(x * scale, fmt)


def format_alarm(a: SealAlarm) -> str:
    """One line for a SealAlarm (an event, or a standing record)."""
    flags = ["ACTIVE" if a.active else "returned"]
    flags.append("acked" if a.acknowledged else "UNACKED")
    if a.latched:
        flags.append("latched")
    if a.shelved:
        flags.append(f"shelved until {stamp_s(a.shelved_until):.3f} s")
    if a.first_out:
        flags.append("first-out")
    unit = f" {a.unit}" if a.unit else ""
    value = f" value {a.value:.6g}{unit} (setpoint {a.setpoint:.6g}{unit})" if a.unit else ""
    return (f"{stamp_s(a.header.stamp):.6f} s  {a.alarm_id:<32} {' '.join(flags)}{value}"
            f"  onset {stamp_s(a.onset):.6f} s  {a.text}")


@dataclass
class SealView:
    """What the console knows of one seal."""

    ns: str
    blocks: int = 0
    samples: int = 0
    rejected: int = 0
    gap_min_m: float = math.inf
    gap_max_m: float = -math.inf
    gap_sum_m: float = 0.0
    gap_n: int = 0
    last_stamp_s: float = math.nan
    equilibrium_m: float = math.nan
    model: str = ""
    angle_used: bool = False
    last_rx: float = math.nan  # wall clock (monotonic) of the last gap message
    state: AlarmState | None = None
    state_printed: bool = False
    events: int = 0
    lines: list[str] = field(default_factory=list)

    def reset_window(self) -> None:
        """Start a new statistics window."""
        self.blocks = self.samples = self.rejected = self.gap_n = 0
        self.gap_min_m, self.gap_max_m, self.gap_sum_m = math.inf, -math.inf, 0.0


class Watcher(Node):
    """Subscribes seal/gap, seal/alarms and seal/alarm_state of each namespace and prints."""

    def __init__(self, namespaces: list[str], out: TextIO | None = None,
                 period_s: float = 1.0, name: str = WATCH_NODE_NAME) -> None:
        super().__init__(name)
        self.out = out or sys.stdout
        self.views = {ns: SealView(ns) for ns in namespaces}
        rel = output_profile()
        latched = latched_profile()
        for ns, view in self.views.items():
            self.create_subscription(GapPrediction, full_name(ns, GAP_TOPIC),
                                     lambda m, v=view: self._on_gap(v, m), rel)
            self.create_subscription(SealAlarm, full_name(ns, ALARMS_TOPIC),
                                     lambda m, v=view: self._on_alarm(v, m), rel)
            self.create_subscription(AlarmState, full_name(ns, STATE_TOPIC),
                                     lambda m, v=view: self._on_state(v, m), latched)
        self.started = False
        self._timer = self.create_timer(period_s, self._on_period,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def say(self, text: str) -> None:
        """Print one line on the console's output."""
        print(text, file=self.out, flush=True)

    def label(self, view: SealView) -> str:
        """How the seal is named in each line (its namespace; "seal" for a lone root one)."""
        return view.ns if len(self.views) > 1 or view.ns not in ("", "/") else "seal"

    # ---------------------------------------------------------------- discovery
    def found(self) -> list[str]:
        """Namespaces whose node publishes its alarm state."""
        return [ns for ns in self.views
                if self.count_publishers(full_name(ns, STATE_TOPIC)) > 0]

    def ready(self) -> bool:
        """Every seal found and its standing alarms received (the latched topic)."""
        return all(v.state is not None for v in self.views.values())

    def start(self) -> None:
        """Print the standing alarms of every seal (once), then go live."""
        for view in self.views.values():
            self._print_state(view)
        self.started = True

    # ---------------------------------------------------------------- callbacks
    def _print_state(self, view: SealView) -> None:
        st = view.state
        if st is None or view.state_printed:
            return
        view.state_printed = True
        fo = f", first-out {st.first_out_alarm_id}" if st.first_out_alarm_id else ""
        self.say(f"[{self.label(view)}] seal {st.seal_id}: {len(st.alarms)} standing "
                 f"alarms{fo}")
        for a in st.alarms:
            self.say(f"[{self.label(view)}]   {format_alarm(a)}")

    def _on_state(self, view: SealView, msg: AlarmState) -> None:
        view.state = msg
        if self.started:
            self._print_state(view)

    def _on_alarm(self, view: SealView, msg: SealAlarm) -> None:
        view.events += 1
        if self.started:
            self.say(f"[{self.label(view)}] ALARM {format_alarm(msg)}")
        else:
            view.lines.append(f"[{self.label(view)}] ALARM {format_alarm(msg)}")

    def _on_gap(self, view: SealView, msg: GapPrediction) -> None:
        view.blocks += 1
        view.samples += len(msg.gap_m)
        view.rejected += msg.samples_rejected
        if math.isfinite(msg.gap_min_m):
            view.gap_min_m = min(view.gap_min_m, msg.gap_min_m)
            view.gap_max_m = max(view.gap_max_m, msg.gap_max_m)
            n = len(msg.gap_m) - msg.samples_rejected
            if n > 0 and math.isfinite(msg.gap_mean_m):
                view.gap_sum_m += msg.gap_mean_m * n
                view.gap_n += n
        view.last_stamp_s = stamp_s(msg.header.stamp)
        view.equilibrium_m = msg.gap_equilibrium_m
        view.model = msg.model
        view.angle_used = msg.angle_used
        view.last_rx = time.monotonic()

    def _on_period(self) -> None:
        if not self.started:
            return
        for view in self.views.values():
            for line in view.lines:
                self.say(line)
            view.lines.clear()
            lab = self.label(view)
            standing = len(view.state.alarms) if view.state is not None else 0
            if view.blocks == 0:
                since = ("never" if math.isnan(view.last_rx)
                         else f"for {time.monotonic() - view.last_rx:.1f} s")
                self.say(f"[{lab}] no gap data {since}; standing alarms {standing}")
                continue
            mean = view.gap_sum_m / view.gap_n if view.gap_n else math.nan
            mode = "axial+angle" if view.angle_used else "axial-only"
            self.say(
                f"[{lab}] t {view.last_stamp_s:.3f} s  gap min {_num(view.gap_min_m, 1e6)} "
                f"mean {_num(mean, 1e6)} max {_num(view.gap_max_m, 1e6)} um "
                f"(equilibrium {_num(view.equilibrium_m, 1e6)} um)  {view.blocks} blocks "
                f"{view.samples} samples, {view.rejected} rejected  {mode}  "
                f"standing alarms {standing}")
            view.reset_window()


def run_watch(namespaces: list[str], *, timeout_s: float, duration_s: float, period_s: float,
              ros_args: list[str] | None = None) -> int:
    """Watch the seals' nodes in ``namespaces`` until SIGINT/SIGTERM or for ``duration_s``
    [s] (0: until stopped); a line of gap statistics every ``period_s`` [s]. Returns 1 when a
    node was not found within ``timeout_s`` [s], else 0."""
    stop: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=[WATCH_NODE_NAME, *(ros_args or [])],
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Watcher(namespaces, period_s=period_s, name=f"{WATCH_NODE_NAME}_{os.getpid()}")
        deadline = time.monotonic() + timeout_s
        while not stop and not node.ready() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        missing = [ns for ns in namespaces if ns not in node.found()]
        if missing and not stop:
            print(f"seal-monitor watch: no seal_monitor node found in {', '.join(missing)} "
                  f"within {timeout_s:g} s (namespace, ROS_DOMAIN_ID?)", file=sys.stderr)
            return 1
        for view in node.views.values():
            if view.state is None:
                node.say(f"[{node.label(view)}] standing alarms not received yet")
        node.start()
        end = time.monotonic() + duration_s if duration_s > 0 else float("inf")
        while not stop and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
