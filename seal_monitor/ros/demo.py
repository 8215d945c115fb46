"""The ROS side of ``seal-monitor demo``: a node of its own (own context and executor) that
watches the live node's outputs while the command replays the shipped bags into it.

:class:`DemoGraph` is the demo's view of the graph; :class:`GapWatch` prints the predicted gap
a line per second of measurement time and each alarm event as it arrives, and counts them for
the summary.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from seal_monitor_msgs.msg import GapPrediction, SealAlarm

from ..twin.alarms import AlarmKind, AlarmLevel
from ..twin.names import ALARMS_TOPIC, AXIAL_TOPIC, GAP_TOPIC
from .alarm_client import full_name
from .messages import stamp_s
from .qos import output_profile

__all__ = ["DEMO_NODE_NAME", "DemoGraph", "GapWatch"]

#: The demo's own node name.
DEMO_NODE_NAME = "seal_monitor_demo"


def _out(text: str) -> None:
    print(text, flush=True)


def _um(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x * 1e6:.3f} um"


class GapWatch:
    """The demo's own subscriber: gap statistics per second, alarm events as they come."""

    def __init__(self, node: Node, t0_s: float) -> None:
        self.t0 = t0_s
        self.blocks = 0
        self.samples = 0
        self.gap_min = math.inf
        self.gap_max = -math.inf
        self.alarms: Counter[str] = Counter()
        self.events: list[str] = []
        self._sec: int | None = None
        self._acc = [math.inf, -math.inf, 0.0, 0, 0]  # min, max, sum, n, blocks
        deep = output_profile()
        self.subs = [node.create_subscription(GapPrediction, full_name("/", GAP_TOPIC),
                                              self._on_gap, deep),
                     node.create_subscription(SealAlarm, full_name("/", ALARMS_TOPIC),
                                              self._on_alarm, deep)]
        self.last_rx = time.monotonic()

    def _flush_second(self) -> None:
        if self._sec is None or self._acc[4] == 0:
            return
        mn, mx, sm, n, nb = self._acc
        if n:
            _out(f"  t={self._sec:3d}-{self._sec + 1:<3d}s  gap min {_um(mn)}  mean "
                 f"{_um(sm / n)}  max {_um(mx)}  ({nb} blocks)")
        else:
            _out(f"  t={self._sec:3d}-{self._sec + 1:<3d}s  no gap predicted ({nb} blocks)")
        self._acc = [math.inf, -math.inf, 0.0, 0, 0]

    def _on_gap(self, msg: Any) -> None:
        self.last_rx = time.monotonic()
        g = np.frombuffer(msg.gap_m, np.float64) if not isinstance(msg.gap_m, list) \
            else np.asarray(msg.gap_m, float)
        self.blocks += 1
        self.samples += g.size
        sec = int(math.floor(stamp_s(msg.header.stamp) - self.t0 + 1e-9))
        if self._sec is not None and sec != self._sec:
            self._flush_second()
        self._sec = sec
        f = g[np.isfinite(g)]
        if f.size:
            a = self._acc
            a[0] = min(a[0], float(f.min()))
            a[1] = max(a[1], float(f.max()))
            a[2] += float(f.sum())
            a[3] += int(f.size)
            self.gap_min = min(self.gap_min, float(f.min()))
            self.gap_max = max(self.gap_max, float(f.max()))
        self._acc[4] += 1

    def _on_alarm(self, msg: Any) -> None:
        self.last_rx = time.monotonic()
        kind = AlarmKind(msg.kind).name
        level = AlarmLevel(msg.level).name
        what = "RAISED " if msg.active else "CLEARED"
        if msg.active:
            self.alarms[f"{kind} {level}"] += 1
        t = stamp_s(msg.header.stamp) - self.t0
        line = (f"  ALARM {what} t={t:.4f} s  {kind} {level}  value "
                f"{msg.value:.4g} {msg.unit}".rstrip() + f"  ({msg.text})")
        self.events.append(line)
        _out(line)

    def finish(self) -> None:
        """Print the last second's line."""
        self._flush_second()


class DemoGraph:
    """The demo's node, in a context and executor of its own; :meth:`close` ends them."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(args=[DEMO_NODE_NAME], context=self.context)
        self.node = rclpy.create_node(DEMO_NODE_NAME, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_once(self, timeout_s: float = 0.05) -> None:
        """Run the callbacks that are due, waiting at most ``timeout_s`` [s]."""
        self.executor.spin_once(timeout_sec=timeout_s)

    def node_is_up(self, watch: GapWatch) -> bool:
        """The live node (root namespace) publishes the gap, subscribes the axial input and
        ``watch`` is matched to it."""
        node = self.node
        return (node.count_publishers(full_name("/", GAP_TOPIC)) >= 1
                and node.count_subscribers(full_name("/", AXIAL_TOPIC)) >= 1
                and all(s.get_publisher_count() >= 1 for s in watch.subs[:1]))

    def watch(self, t0_s: float) -> GapWatch:
        """Start watching the live node's outputs; ``t0_s`` [s] is the bag's start."""
        return GapWatch(self.node, t0_s)

    def unwatch(self, watch: GapWatch) -> None:
        """Stop ``watch``'s subscriptions."""
        for s in watch.subs:
            self.node.destroy_subscription(s)

    def close(self) -> None:
        """End the executor, the node and the context."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
