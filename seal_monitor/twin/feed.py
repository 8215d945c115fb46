"""The one feed loop: blocks in, the monitor's outputs, alarm events and standing-alarm
snapshots out to a sink, in the order the live node publishes them.

The live node (``seal_monitor.ros.node``), the offline analysis (``seal-monitor analyze``,
:mod:`seal_monitor.bags.analyze`) and the operating envelope (:mod:`seal_monitor.twin.envelope`)
all drive a :class:`~seal_monitor.twin.monitor.SealMonitor` through one :class:`MonitorFeed`;
what differs between them is only the :class:`Sink` (publishers, a result bag and
accumulators, plain lists) and who decides when time passes (the node's timers, or a
:class:`TickClock` in measurement time).

The contract (each driver's messages come out in this order, as before the loop was shared):

1. Every batch of outputs the monitor releases (by a non-deferred :meth:`MonitorFeed.push`, by
   :meth:`MonitorFeed.process` or :meth:`MonitorFeed.flush`) is emitted as: for each output in
   input order, ``on_output(out)`` then ``on_events(out.events)``; then ``on_events`` of the
   events produced outside a block (``SealMonitor.take_events``); then ``on_state`` when the
   standing alarms changed (:meth:`MonitorFeed.publish_state`).
2. A deferred push (``defer=True``) only queues: nothing is emitted until ``process``.
3. :meth:`MonitorFeed.tick` emits the tick's events only; the node follows it with
   ``process`` (whose emission ends with the state snapshot), an offline timer
   (:meth:`MonitorFeed.timer`) with ``publish_state`` and, when due, ``on_diagnostics``.
4. ``on_events`` is never called with an empty list; ``on_state`` gets a snapshot only when
   ``SealMonitor.alarms.version`` differs from the last one handed over (or when forced).

Times: ``t0_s`` / ``t_meas_s`` are measurement times [s] (header stamps, epoch seconds);
``clock_s`` is the driver's clock [s] (the node's, possibly sim time; ``None`` when unknown).
Nothing here imports rclpy or the bag tools.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

from .alarms import AlarmEvent, StandingAlarms
from .monitor import MonitorOutput, SealMonitor
from .names import DIAG_PERIOD_S, TICK_PERIOD_S

__all__ = ["MonitorFeed", "NullSink", "Sink", "TickClock"]

AXIAL = "axial"
ANGLE = "angle"


class Sink(Protocol):
    """Where a :class:`MonitorFeed` hands what the monitor produces (see the module's
    contract for the order)."""

    def on_output(self, out: MonitorOutput) -> None:
        """One output of an axial input block (processed, rejected or shed)."""

    def on_events(self, events: Sequence[AlarmEvent]) -> None:
        """Alarm events, in the order they happened (never empty)."""

    def on_state(self, standing: StandingAlarms) -> None:
        """The standing alarms, after they changed (``standing.version`` is new)."""

    def on_timer(self, t_s: float) -> None:
        """An offline timer fires at measurement time ``t_s`` [s] (before its tick)."""

    def on_diagnostics(self, t_s: float) -> None:
        """/diagnostics is due at measurement time ``t_s`` [s] (offline timers only)."""


class NullSink:
    """A sink that ignores everything: subclass it and override what you need."""

    def on_output(self, out: MonitorOutput) -> None:
        """Ignored."""

    def on_events(self, events: Sequence[AlarmEvent]) -> None:
        """Ignored."""

    def on_state(self, standing: StandingAlarms) -> None:
        """Ignored."""

    def on_timer(self, t_s: float) -> None:
        """Ignored."""

    def on_diagnostics(self, t_s: float) -> None:
        """Ignored."""


class TickClock:
    """The node's timers in measurement time, for offline drivers: a tick every
    ``tick_period_s`` [s] (staleness, shelving expiry) on the whole multiples of it, with
    /diagnostics due on every whole ``diag_period_s`` [s]."""

    def __init__(self, tick_period_s: float = TICK_PERIOD_S,
                 diag_period_s: float = DIAG_PERIOD_S) -> None:
        self.tick_period_s = float(tick_period_s)
        self.base: float | None = None
        self.k = 0
        self.per_diag = round(diag_period_s / tick_period_s)

    def until(self, t_s: float) -> list[tuple[float, bool]]:
        """The ticks due up to measurement time ``t_s`` [s] (each once), with whether
        /diagnostics is due at it; a jump back of more than a second restarts the schedule."""
        period = self.tick_period_s
        base = self.base
        if base is not None and base + (self.k - 1) * period - 1.0 <= t_s < base + self.k * period:
            return []  # nothing due yet (most blocks): the same test as below, done once
        if self.base is None or t_s < self.base + (self.k - 1) * period - 1.0:
            self.base = float(math.floor(t_s))
            self.k = int(math.floor((t_s - self.base) / period)) + 1
        out = []
        while self.base + self.k * period <= t_s:
            out.append((self.base + self.k * period, self.k % self.per_diag == 0))
            self.k += 1
        return out


class MonitorFeed:
    """Drives one :class:`SealMonitor` and hands what it produces to ``sink`` (the module's
    docstring has the order). ``tick_clock``: the offline timers of :meth:`advance` (a
    :class:`TickClock` with the node's periods when not given)."""

    def __init__(self, monitor: SealMonitor, sink: Sink,
                 tick_clock: TickClock | None = None) -> None:
        self.monitor = monitor
        self.sink = sink
        self.tick_clock = tick_clock if tick_clock is not None else TickClock()
        #: ``StandingAlarms.version`` of the last snapshot handed to the sink (-1: none yet).
        self.state_version = -1

    # ------------------------------------------------------------------ inputs
    def push(self, channel: str, t0_s: float, sample_rate_hz: float, samples: Any,
             frame_id: str = "", clock_s: float | None = None, defer: bool = False
             ) -> list[MonitorOutput]:
        """One input block of ``channel`` ("axial" [m] or "angle" [rad], before conversion)
        stamped at its first sample ``t0_s`` [s], arrived at driver clock ``clock_s`` [s].
        Without ``defer`` the outputs it releases are emitted (and returned); with it the
        block is only queued (:meth:`process` works the queue)."""
        mon = self.monitor
        if channel == AXIAL:
            outs = mon.push_axial(t0_s, sample_rate_hz, samples, frame_id, clock_s=clock_s,
                                  defer=defer)
        elif channel == ANGLE:
            outs = mon.push_angle(t0_s, sample_rate_hz, samples, clock_s=clock_s, defer=defer)
        else:
            raise ValueError(f"channel must be {AXIAL!r} or {ANGLE!r}, got {channel!r}")
        if not defer:
            self.emit(outs)
        return outs

    def process(self, max_wall_s: float | None = None, shed: bool = True
                ) -> list[MonitorOutput]:
        """The live work step: shed the blocks queued longer than the monitor's
        ``max_latency_s`` (wall clock; ``shed=False``: not), then work the queue for at most
        ``max_wall_s`` [s] of wall time (None: no limit) and emit what it released."""
        if shed:
            self.monitor.shed_stale_backlog()
        outs = self.monitor.process(max_wall_s=max_wall_s)
        self.emit(outs)
        return outs

    def flush(self) -> list[MonitorOutput]:
        """Process every queued axial block now, without waiting for angle (end of the
        input), and emit the outputs."""
        outs = self.monitor.flush()
        self.emit(outs)
        return outs

    # ------------------------------------------------------------------ time
    def tick(self, t_meas_s: float, clock_s: float | None = None) -> list[AlarmEvent]:
        """The periodic tick at measurement time ``t_meas_s`` [s] (staleness, shelving
        expiry; driver clock ``clock_s`` [s]): emits its events only (no state snapshot)."""
        events = self.monitor.tick(t_meas_s, clock_s=clock_s)
        self.emit_events(events)
        return events

    def timer(self, t_s: float, diagnostics: bool = False) -> None:
        """One offline timer at measurement time ``t_s`` [s]: ``on_timer``, the tick, the
        state snapshot when it changed, then ``on_diagnostics`` when ``diagnostics``."""
        self.sink.on_timer(t_s)
        self.tick(t_s)
        self.publish_state()
        if diagnostics:
            self.sink.on_diagnostics(t_s)

    def advance(self, t_meas_s: float) -> int:
        """Fire the offline timers (:attr:`tick_clock`) due up to measurement time
        ``t_meas_s`` [s], each once; returns how many fired. Call it before pushing a block
        that ends at ``t_meas_s``."""
        due = self.tick_clock.until(t_meas_s)
        for t_s, diag in due:
            self.timer(t_s, diag)
        return len(due)

    # ------------------------------------------------------------------ outputs
    def emit(self, outs: Sequence[MonitorOutput]) -> None:
        """Hand a batch of outputs to the sink: each with its events, then the events
        produced outside a block, then the standing alarms when they changed."""
        sink = self.sink
        for out in outs:
            sink.on_output(out)
            if out.events:
                sink.on_events(out.events)
        self.emit_events(self.monitor.take_events())
        self.publish_state()

    def emit_events(self, events: Sequence[AlarmEvent]) -> None:
        """Hand events (e.g. those of an alarm-management request) to the sink."""
        if events:
            self.sink.on_events(events)

    def publish_state(self, force: bool = False) -> bool:
        """Hand the standing alarms to the sink when they changed since the last snapshot
        (or always, with ``force``); True when a snapshot was handed over."""
        mgr = self.monitor.alarms
        if not force and not mgr.changed_since(self.state_version):
            return False
        st = mgr.standing()
        self.state_version = st.version
        self.sink.on_state(st)
        return True
