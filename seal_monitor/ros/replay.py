"""Replay recorded ``Waveform`` topics into a live ROS 2 graph, as ``ros2 bag play`` would.

The plan (bags merged in receive-time order, topics, remapping, namespace, QoS from the
recorded offered profiles, the pacing schedule) is made without rclpy by
:func:`seal_monitor.bags.replay.plan_replay`; this module publishes it (``seal-monitor replay``
composes the two: the ROS layer does not import the bag layer). Each message's serialized
bytes are published unchanged (CDR; other serializations are re-encoded) at the pace of the
bag's receive timestamps:

- pacing: message k is published at ``wall_start + (log_time_k - start) / rate``; the lateness
  of each publication (actual minus planned wall time) is measured and reported at the end
  (mean, 99th percentile, maximum): the achieved timing error;
- ``/clock`` (rosgraph_msgs/Clock, best effort depth 1 like rosbag2's) at ``clock_hz`` with
  the playback time, and just before every message with its receive time, so a node with
  ``use_sim_time:=true`` never sees data from its future;
- QoS: the offered profiles recorded in the bag (reliable if all recorded profiles are,
  transient-local if all are, the largest depth), else reliable, volatile, keep-last 100;
- topic selection, remapping (``FROM:=TO``), a namespace prefix for every published topic;
- ``wait_subscribers``: publication starts only once every topic has that many subscribers
  (``wait_timeout_s``), so a consumer never misses the first blocks; at the end, reliable
  publishers wait until every subscriber acknowledged what was sent;
- loop, start offset, rate; SIGINT/SIGTERM stop cleanly (summary printed, exit 0).
"""

from __future__ import annotations

import array
import math
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..twin.names import REPLAY_NODE_NAME
from .errors import RosError

__all__ = ["NoSubscribers", "publish"]


class NoSubscribers(RosError, RuntimeError):
    """``wait_subscribers`` was not reached within ``wait_timeout_s``."""


def _rclpy_qos(p: Any) -> Any:
    """rclpy's QoSProfile for a recorded profile (``bags.qos.QosProfile``)."""
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if p.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=max(int(p.depth), 1),
        reliability=ReliabilityPolicy.BEST_EFFORT if p.reliability == "best_effort"
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if p.durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


def _waveform_bytes(m: Any, waveform_cls: Any) -> Any:
    """What to publish for a bag message: its CDR bytes, or a rebuilt message."""
    if m.serialization == "cdr" and m.raw is not None:
        return bytes(m.raw)
    msg = waveform_cls()
    ns = int(m.msg.header.stamp.sec) * 1_000_000_000 + int(m.msg.header.stamp.nanosec)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.header.frame_id = str(m.msg.header.frame_id)
    msg.sample_rate_hz = float(m.msg.sample_rate_hz)
    msg.samples = array.array("d", np.ascontiguousarray(m.msg.samples, np.float64).tobytes())
    return msg


def publish(plan: Any, opts: Any, rep: Any, lateness: Any, *,
            log: Callable[[str], None] = print, stop: threading.Event | None = None) -> None:
    """Publish a replay plan live (see the module docstring), filling the report ``rep``.

    ``plan``: a :class:`seal_monitor.bags.replay.ReplayPlan` (from ``plan_replay(opts)``);
    ``opts``: its ``ReplayOptions``; ``rep``: a ``ReplayReport``; ``lateness``: a
    ``Lateness`` accumulator (timing errors of the publications [s]). The ROS layer does not
    import the bag layer: ``seal-monitor replay`` (commands/replay.py) composes the two.
    Raises :class:`NoSubscribers`. The caller closes the plan.
    """
    stop = stop or threading.Event()
    info = (lambda s: None) if opts.quiet else log
    rep.topics = dict(plan.outputs)
    _run(opts, plan, rep, stop, info, lateness)


def _run(opts: Any, plan: Any, rep: Any, stop: threading.Event,
         info: Callable[[str], None], lateness: Any) -> None:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock
    from seal_monitor_msgs.msg import Waveform

    previous = {}
    if threading.current_thread() is threading.main_thread():
        def on_signal(signum: int, frame: Any) -> None:
            stop.set()

        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)
    context = rclpy.Context()
    rclpy.init(args=[REPLAY_NODE_NAME, *opts.ros_args], context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(REPLAY_NODE_NAME, context=context)
    try:
        pubs = {}
        for n in plan.topics:
            qos = plan.qos[n]
            pubs[n] = node.create_publisher(Waveform, plan.outputs[n], _rclpy_qos(qos))
            info(f"{n} -> {pubs[n].topic_name} ({qos.reliability}, {qos.durability}, "
                 f"{qos.history} {qos.depth})")
        clock_pub = None
        if opts.clock_hz is not None:
            clock_pub = node.create_publisher(
                Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        if opts.wait_subscribers > 0:
            _wait_subscribers(pubs, opts, stop, info)
        wall_all = time.monotonic()
        period = 1.0 / opts.clock_hz if opts.clock_hz else math.inf
        clock_msg = Clock()
        last_clock_ns = -1

        def publish_clock(t_ns: int) -> None:
            nonlocal last_clock_ns
            if clock_pub is None:
                return
            t_ns = max(t_ns, last_clock_ns)  # monotonic within a loop (a new loop jumps back)
            clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
            clock_pub.publish(clock_msg)
            last_clock_ns = t_ns
            rep.clock_messages += 1

        while not stop.is_set():
            rep.loops += 1
            last_clock_ns = -1
            wall0 = time.monotonic()
            next_clock = wall0
            publish_clock(plan.origin_ns)
            for m in plan.messages():
                data = _waveform_bytes(m, Waveform)
                target = wall0 + plan.wall_offset_s(m.log_time_ns)
                while not stop.is_set():
                    now = time.monotonic()
                    if now >= target:
                        break
                    if now >= next_clock:
                        publish_clock(min(plan.play_time_ns(now - wall0), m.log_time_ns))
                        next_clock += period
                        if next_clock < now:
                            next_clock = now + period
                    stop.wait(min(target, next_clock) - now)
                if stop.is_set():
                    break
                publish_clock(m.log_time_ns)
                pubs[m.topic].publish(data)
                lateness.add(time.monotonic() - target)
                rep.messages += 1
                rep.per_topic[m.topic] = rep.per_topic.get(m.topic, 0) + 1
            if plan.damage:
                rep.damage = plan.damage
            if not opts.loop:
                break
            info(f"loop {rep.loops} done: restarting")
        rep.interrupted = stop.is_set()
        rep.wall_s = time.monotonic() - wall_all
        rep.bag_span_s = plan.span_s(rep.loops)
        for n, p in pubs.items():
            if p.qos_profile.reliability == ReliabilityPolicy.RELIABLE and rep.messages:
                if not p.wait_for_all_acked(Duration(seconds=10.0 if not rep.interrupted
                                                     else 1.0)):
                    rep.unacknowledged.append(n)
    finally:
        lateness.fill(rep)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _wait_subscribers(pubs: dict[str, Any], opts: Any, stop: threading.Event,
                      info: Callable[[str], None]) -> None:
    want = opts.wait_subscribers
    deadline = time.monotonic() + opts.wait_timeout_s
    info(f"waiting for {want} subscriber(s) on {', '.join(p.topic_name for p in pubs.values())}"
         f" (up to {opts.wait_timeout_s:g} s)")
    while True:
        counts = {p.topic_name: p.get_subscription_count() for p in pubs.values()}
        if all(c >= want for c in counts.values()):
            return
        if stop.is_set():
            return
        if time.monotonic() > deadline:
            have = ", ".join(f"{t}: {c}" for t, c in counts.items())
            raise NoSubscribers(f"not every topic had {want} subscriber(s) after "
                                f"{opts.wait_timeout_s:g} s ({have}); nothing was published")
        stop.wait(0.02)
