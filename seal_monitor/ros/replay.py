"""Replay recorded ``Waveform`` topics into a live ROS 2 graph, as ``ros2 bag play`` would.

:func:`replay` reads one or several bags through :class:`seal_monitor.bags.BagSource` (merged in
receive-time order) and publishes each message's serialized bytes unchanged (CDR; other
serializations are re-encoded) at the pace of the bag's receive timestamps:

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
import random
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..bags import (
    WAVEFORM,
    BagSource,
    QosProfile,
    read_recorded_qos,
    stamp_to_ns,
)

__all__ = ["ReplayOptions", "ReplayReport", "NoSubscribers", "replay", "parse_remap",
           "output_topic", "qos_from_recorded"]

NODE_NAME = "seal_monitor_replay"
DEFAULT_DEPTH = 100


class NoSubscribers(RuntimeError):
    """``wait_subscribers`` was not reached within ``wait_timeout_s``."""


@dataclass
class ReplayOptions:
    """What to replay and how (times in s, rates in Hz)."""

    bags: Sequence[str | Path]
    rate: float = 1.0
    loop: bool = False
    start_offset_s: float = 0.0
    topics: Sequence[str] | None = None  # bag topics (as recorded or relative); None: all Waveform
    remaps: dict[str, str] = field(default_factory=dict)  # bag topic -> published topic
    clock_hz: float | None = None  # publish /clock at this rate (None: no /clock)
    namespace: str = ""
    wait_subscribers: int = 0
    wait_timeout_s: float = 30.0
    quiet: bool = False
    ros_args: Sequence[str] = ()


@dataclass
class ReplayReport:
    """What a replay did; lateness figures in s (publication wall time minus planned)."""

    messages: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    loops: int = 0
    wall_s: float = 0.0
    bag_span_s: float = 0.0
    lateness_mean_s: float = math.nan
    lateness_p99_s: float = math.nan
    lateness_max_s: float = math.nan
    interrupted: bool = False
    clock_messages: int = 0
    topics: dict[str, str] = field(default_factory=dict)  # bag topic -> published topic
    damage: str = ""
    unacknowledged: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """One line with the achieved timing error."""
        def ms(x: float) -> str:
            return "-" if not math.isfinite(x) else f"{x * 1e3:.2f} ms"

        status = "interrupted" if self.interrupted else "done"
        loops = f", {self.loops} loops" if self.loops > 1 else ""
        return (f"replay {status}: {self.messages} messages on {len(self.per_topic)} topic(s)"
                f"{loops} in {self.wall_s:.2f} s wall ({self.bag_span_s:.2f} s of bag); "
                f"timing error (lateness) mean {ms(self.lateness_mean_s)}, "
                f"p99 {ms(self.lateness_p99_s)}, max {ms(self.lateness_max_s)}; "
                f"/clock messages {self.clock_messages}")


class _Lateness:
    """Mean and max exactly; the 99th percentile from a bounded reservoir sample."""

    def __init__(self, keep: int = 100_000) -> None:
        self.n = 0
        self.sum = 0.0
        self.max = -math.inf
        self.keep = keep
        self.sample = array.array("d")
        self._rng = random.Random(0)

    def add(self, x: float) -> None:
        self.n += 1
        self.sum += x
        self.max = max(self.max, x)
        if len(self.sample) < self.keep:
            self.sample.append(x)
        else:
            j = self._rng.randrange(self.n)
            if j < self.keep:
                self.sample[j] = x

    def fill(self, rep: ReplayReport) -> None:
        if self.n:
            rep.lateness_mean_s = self.sum / self.n
            rep.lateness_max_s = self.max
            rep.lateness_p99_s = float(np.percentile(np.frombuffer(self.sample), 99))


def parse_remap(text: str) -> tuple[str, str]:
    """``FROM:=TO`` -> (FROM, TO); ValueError otherwise."""
    if ":=" not in text:
        raise ValueError(f"remap {text!r}: expected FROM:=TO")
    a, b = text.split(":=", 1)
    if not a or not b:
        raise ValueError(f"remap {text!r}: expected FROM:=TO with both names")
    return a, b


def output_topic(bag_topic: str, remaps: dict[str, str], namespace: str) -> str:
    """The published name of ``bag_topic``: remapped (FROM given as recorded or without its
    leading /), then put under ``namespace``."""
    name = bag_topic
    for src, dst in remaps.items():
        if src in (bag_topic, bag_topic.lstrip("/")) or "/" + src.lstrip("/") == bag_topic:
            name = dst
            break
    if not name.startswith("/"):
        name = "/" + name
    ns = namespace.strip("/")
    return f"/{ns}{name}" if ns else name


def qos_from_recorded(profiles: Sequence[QosProfile]) -> QosProfile:
    """One publisher profile for the offered profiles recorded for a topic (rosbag2's rule:
    reliable/transient-local only when every recorded publisher offered it)."""
    if not profiles:
        return QosProfile(depth=DEFAULT_DEPTH)
    rel = "reliable" if all(p.reliability == "reliable" for p in profiles) else "best_effort"
    dur = ("transient_local" if all(p.durability == "transient_local" for p in profiles)
           else "volatile")
    keep_all = any(p.history == "keep_all" for p in profiles)
    depth = max([p.depth for p in profiles if p.depth > 0] or [DEFAULT_DEPTH])
    return QosProfile(history="keep_all" if keep_all else "keep_last", depth=depth,
                      reliability=rel, durability=dur)


def _rclpy_qos(p: QosProfile) -> Any:
    from rclpy.qos import (  # noqa: PLC0415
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
    ns = stamp_to_ns(m.msg.header.stamp)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.header.frame_id = str(m.msg.header.frame_id)
    msg.sample_rate_hz = float(m.msg.sample_rate_hz)
    msg.samples = array.array("d", np.ascontiguousarray(m.msg.samples, np.float64).tobytes())
    return msg


def replay(opts: ReplayOptions, *, log: Callable[[str], None] = print,
           stop: threading.Event | None = None) -> ReplayReport:
    """Publish the bags' Waveform topics live (see the module docstring).

    Raises :class:`seal_monitor.bags.BagError` (bag problems, before anything is
    published), :class:`NoSubscribers`, ``ValueError`` (bad options). A bag damaged part-way
    is played as far as it can be read; the report's ``damage`` says what was lost.
    """
    if not (opts.rate > 0 and math.isfinite(opts.rate)):
        raise ValueError(f"rate must be > 0, got {opts.rate!r}")
    if not (opts.start_offset_s >= 0 and math.isfinite(opts.start_offset_s)):
        raise ValueError(f"start offset must be >= 0 s, got {opts.start_offset_s!r}")
    if opts.clock_hz is not None and not (opts.clock_hz > 0 and math.isfinite(opts.clock_hz)):
        raise ValueError(f"clock rate must be > 0 Hz, got {opts.clock_hz!r}")
    stop = stop or threading.Event()
    info = (lambda s: None) if opts.quiet else log
    rep = ReplayReport()
    src = BagSource(list(opts.bags))
    src.open()
    try:
        names = src.check_topics(opts.topics or None, msgtype=WAVEFORM)
        desc = src.describe()
        start_ns = desc.start_ns or 0
        end_ns = desc.end_ns or start_ns
        origin_ns = start_ns + round(opts.start_offset_s * 1e9)
        if origin_ns > end_ns:
            raise ValueError(f"start offset {opts.start_offset_s} s is beyond the bag's end "
                             f"({(end_ns - start_ns) / 1e9:.3f} s)")
        infos = src.topics
        rep.topics = {n: output_topic(n, opts.remaps, opts.namespace) for n in names}
        if len(set(rep.topics.values())) != len(rep.topics):
            raise ValueError(f"two topics would be published under one name: {rep.topics}")
        _run(opts, src, names, infos, origin_ns, end_ns, rep, stop, info)
    finally:
        src.close()
    return rep


def _run(opts: ReplayOptions, src: BagSource, names: list[str], infos: dict[str, Any],
         origin_ns: int, end_ns: int, rep: ReplayReport, stop: threading.Event,
         info: Callable[[str], None]) -> None:
    import rclpy  # noqa: PLC0415
    from rclpy.duration import Duration  # noqa: PLC0415
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415
    from rosgraph_msgs.msg import Clock  # noqa: PLC0415
    from seal_monitor_msgs.msg import Waveform  # noqa: PLC0415

    previous = {}
    if threading.current_thread() is threading.main_thread():
        def on_signal(signum: int, frame: Any) -> None:
            stop.set()

        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)
    context = rclpy.Context()
    rclpy.init(args=[NODE_NAME, *opts.ros_args], context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(NODE_NAME, context=context)
    lateness = _Lateness()
    try:
        pubs = {}
        for n in names:
            qos = qos_from_recorded(read_recorded_qos(infos[n]))
            pubs[n] = node.create_publisher(Waveform, rep.topics[n], _rclpy_qos(qos))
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
            publish_clock(origin_ns)
            it = src.messages(names, msgtype=WAVEFORM, start_ns=origin_ns, on_corrupt="record")
            for m in it:
                data = _waveform_bytes(m, Waveform)
                target = wall0 + (m.log_time_ns - origin_ns) / 1e9 / opts.rate
                while not stop.is_set():
                    now = time.monotonic()
                    if now >= target:
                        break
                    if now >= next_clock:
                        play_ns = origin_ns + round((now - wall0) * opts.rate * 1e9)
                        publish_clock(min(play_ns, m.log_time_ns))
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
            if src.corruption is not None:
                rep.damage = str(src.corruption)
            if not opts.loop:
                break
            info(f"loop {rep.loops} done: restarting")
        rep.interrupted = stop.is_set()
        rep.wall_s = time.monotonic() - wall_all
        rep.bag_span_s = (end_ns - origin_ns) / 1e9 * rep.loops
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


def _wait_subscribers(pubs: dict[str, Any], opts: ReplayOptions, stop: threading.Event,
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
