"""Replay planning, free of rclpy: what ``seal-monitor replay`` publishes, under which names and
QoS, and when.

:func:`plan_replay` opens the bags (:class:`~.read.BagSource`, merged in receive-time order),
resolves the Waveform topics to play, maps each to its published name (remapping ``FROM:=TO``,
then a namespace prefix) and QoS (:func:`qos_from_recorded`: the offered profiles recorded in the
bag, else reliable, volatile, keep-last 100), and fixes the time window (start offset to the
bag's end). The pacing schedule is :meth:`ReplayPlan.wall_offset_s`: message k is due at
``wall_start + (log_time_k - origin) / rate``. :class:`ReplayReport` is what a replay did, with
the achieved timing error (:class:`Lateness`).

The publisher itself (rclpy) is :func:`seal_monitor.ros.replay.replay`.
"""

from __future__ import annotations

import array
import math
import random
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .info import BagMessage, read_recorded_qos
from .qos import QosProfile
from .read import BagSource
from .types import WAVEFORM

__all__ = [
    "DEFAULT_DEPTH",
    "Lateness",
    "ReplayOptions",
    "ReplayPlan",
    "ReplayReport",
    "check_options",
    "output_topic",
    "parse_remap",
    "plan_replay",
    "qos_from_recorded",
]

#: KEEP_LAST depth of a published topic whose bag recorded no QoS.
DEFAULT_DEPTH = 100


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


class Lateness:
    """Lateness [s] of the publications: mean and max exactly; the 99th percentile from a
    bounded reservoir sample of ``keep`` values."""

    def __init__(self, keep: int = 100_000) -> None:
        self.n = 0
        self.sum = 0.0
        self.max = -math.inf
        self.keep = keep
        self.sample = array.array("d")
        self._rng = random.Random(0)

    def add(self, x: float) -> None:
        """Count one publication ``x`` s late."""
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
        """Set the report's lateness figures (left NaN when nothing was published)."""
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


def check_options(opts: ReplayOptions) -> None:
    """Raise ValueError on a rate, start offset [s] or clock rate [Hz] that cannot be played."""
    if not (opts.rate > 0 and math.isfinite(opts.rate)):
        raise ValueError(f"rate must be > 0, got {opts.rate!r}")
    if not (opts.start_offset_s >= 0 and math.isfinite(opts.start_offset_s)):
        raise ValueError(f"start offset must be >= 0 s, got {opts.start_offset_s!r}")
    if opts.clock_hz is not None and not (opts.clock_hz > 0 and math.isfinite(opts.clock_hz)):
        raise ValueError(f"clock rate must be > 0 Hz, got {opts.clock_hz!r}")


@dataclass
class ReplayPlan:
    """What to publish, under which names and QoS, and when (times in ns of receive time).

    ``source`` is open; :meth:`close` closes it. ``topics``: the bag topics to play;
    ``outputs``: bag topic -> published topic; ``qos``: bag topic -> publisher profile;
    ``origin_ns``/``end_ns``: the window played (the start offset to the bag's end).
    """

    source: BagSource
    topics: list[str]
    outputs: dict[str, str]
    qos: dict[str, QosProfile]
    origin_ns: int
    end_ns: int
    rate: float

    def messages(self) -> Iterator[BagMessage]:
        """One pass over the window's Waveform messages in receive-time order (damage is
        recorded, see :attr:`damage`, and never stops the pass)."""
        return self.source.messages(self.topics, msgtype=WAVEFORM, start_ns=self.origin_ns,
                                    on_corrupt="record")

    def wall_offset_s(self, log_time_ns: int) -> float:
        """When a message received at ``log_time_ns`` is due [s after the pass's start]."""
        return (log_time_ns - self.origin_ns) / 1e9 / self.rate

    def play_time_ns(self, elapsed_s: float) -> int:
        """The playback (bag) time [ns] ``elapsed_s`` of wall time into a pass."""
        return self.origin_ns + round(elapsed_s * self.rate * 1e9)

    def span_s(self, loops: int) -> float:
        """Bag time [s] covered by ``loops`` passes."""
        return (self.end_ns - self.origin_ns) / 1e9 * loops

    @property
    def damage(self) -> str:
        """What the last pass could not read ("" when nothing was lost)."""
        return "" if self.source.corruption is None else str(self.source.corruption)

    def close(self) -> None:
        """Close the bags."""
        self.source.close()


def plan_replay(opts: ReplayOptions) -> ReplayPlan:
    """Check the options, open the bags and plan the replay (see the module docstring).

    Raises ValueError (bad options, a start offset beyond the bag's end, two topics published
    under one name) and :class:`~.errors.BagError` (bag problems, the topics asked for).
    """
    check_options(opts)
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
        outputs = {n: output_topic(n, opts.remaps, opts.namespace) for n in names}
        if len(set(outputs.values())) != len(outputs):
            raise ValueError(f"two topics would be published under one name: {outputs}")
        qos = {n: qos_from_recorded(read_recorded_qos(infos[n])) for n in names}
    except BaseException:
        src.close()
        raise
    return ReplayPlan(src, names, outputs, qos, origin_ns, end_ns, float(opts.rate))
