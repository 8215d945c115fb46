"""MonitorFeed: the order in which a sink gets outputs, events and state snapshots; snapshots
only on change; the measurement-time tick clock (a stand-in monitor: no engine needed)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from seal_monitor.twin.feed import MonitorFeed, NullSink, TickClock


@dataclass
class FakeOutput:
    name: str
    events: list = field(default_factory=list)


@dataclass
class FakeStanding:
    version: int


class FakeAlarms:
    def __init__(self) -> None:
        self.version = 0
        self.snapshots = 0

    def changed_since(self, version: int) -> bool:
        return self.version != version

    def standing(self) -> FakeStanding:
        self.snapshots += 1
        return FakeStanding(self.version)


class FakeMonitor:
    """Releases what the test queues in ``release`` on the next push/process/flush."""

    def __init__(self) -> None:
        self.alarms = FakeAlarms()
        self.release: list[FakeOutput] = []
        self.orphans: list[str] = []
        self.calls: list[tuple] = []
        self.tick_events: list[str] = []

    def _out(self) -> list[FakeOutput]:
        outs, self.release = self.release, []
        return outs

    def push_axial(self, t0, fs, x, frame_id="", *, clock_s=None, defer=False):
        self.calls.append(("axial", t0, frame_id, clock_s, defer))
        return [] if defer else self._out()

    def push_angle(self, t0, fs, x, *, clock_s=None, defer=False):
        self.calls.append(("angle", t0, clock_s, defer))
        return [] if defer else self._out()

    def process(self, max_wall_s=None):
        self.calls.append(("process", max_wall_s))
        return self._out()

    def flush(self):
        self.calls.append(("flush",))
        return self._out()

    def shed_stale_backlog(self):
        self.calls.append(("shed",))
        return 0

    def take_events(self):
        ev, self.orphans = self.orphans, []
        return ev

    def tick(self, t_s, clock_s=None):
        self.calls.append(("tick", t_s, clock_s))
        ev, self.tick_events = self.tick_events, []
        return ev


class Recorder(NullSink):
    def __init__(self) -> None:
        self.log: list[tuple] = []

    def on_output(self, out) -> None:
        self.log.append(("out", out.name))

    def on_events(self, events) -> None:
        assert events, "on_events is never called empty"
        self.log.append(("events", list(events)))

    def on_state(self, standing) -> None:
        self.log.append(("state", standing.version))

    def on_timer(self, t_s) -> None:
        self.log.append(("timer", round(t_s, 6)))

    def on_diagnostics(self, t_s) -> None:
        self.log.append(("diag", round(t_s, 6)))


def _feed() -> tuple[FakeMonitor, Recorder, MonitorFeed]:
    mon = FakeMonitor()
    sink = Recorder()
    return mon, sink, MonitorFeed(mon, sink)  # type: ignore[arg-type]


def test_outputs_then_their_events_then_orphans_then_state() -> None:
    mon, sink, feed = _feed()
    mon.release = [FakeOutput("a", ["a1", "a2"]), FakeOutput("b"), FakeOutput("c", ["c1"])]
    mon.orphans = ["o1"]
    mon.alarms.version = 3
    outs = feed.push("axial", 1.0, 100.0, [0.0], "probe", clock_s=5.0)
    assert [o.name for o in outs] == ["a", "b", "c"]
    assert mon.calls == [("axial", 1.0, "probe", 5.0, False)]
    assert sink.log == [("out", "a"), ("events", ["a1", "a2"]), ("out", "b"), ("out", "c"),
                        ("events", ["c1"]), ("events", ["o1"]), ("state", 3)]


def test_state_snapshot_only_when_its_version_changed() -> None:
    mon, sink, feed = _feed()
    feed.push("angle", 0.0, 100.0, [0.0])
    assert sink.log == [("state", 0)]  # the first snapshot always goes out
    feed.push("angle", 0.1, 100.0, [0.0])
    feed.flush()
    assert sink.log == [("state", 0)] and mon.alarms.snapshots == 1
    mon.alarms.version = 1
    feed.flush()
    assert sink.log[-1] == ("state", 1)
    assert feed.publish_state() is False
    assert feed.publish_state(force=True) is True
    assert sink.log == [("state", 0), ("state", 1), ("state", 1)]


def test_deferred_push_emits_nothing_until_process() -> None:
    mon, sink, feed = _feed()
    mon.release = [FakeOutput("a")]
    assert feed.push("axial", 0.0, 100.0, [0.0], clock_s=None, defer=True) == []
    assert sink.log == []
    feed.process(max_wall_s=0.05)
    assert mon.calls[-2:] == [("shed",), ("process", 0.05)]
    assert sink.log == [("out", "a"), ("state", 0)]
    feed.process(shed=False)
    assert mon.calls[-2:] == [("process", 0.05), ("process", None)]


def test_tick_emits_events_only() -> None:
    mon, sink, feed = _feed()
    mon.tick_events = ["stale"]
    mon.alarms.version = 2
    assert feed.tick(10.0, clock_s=11.0) == ["stale"]
    assert mon.calls == [("tick", 10.0, 11.0)]
    assert sink.log == [("events", ["stale"])]  # the state follows with the next emission


def test_offline_timers_tick_then_state_then_diagnostics() -> None:
    mon, sink, feed = _feed()
    assert feed.advance(0.95) == 0  # the schedule starts at the whole second before
    mon.tick_events = ["e"]
    assert feed.advance(1.05) == 1
    assert sink.log == [("timer", 1.0), ("events", ["e"]), ("state", 0), ("diag", 1.0)]
    sink.log.clear()
    assert feed.advance(1.25) == 2
    assert sink.log == [("timer", 1.1), ("timer", 1.2)]


def test_unknown_channel_is_refused() -> None:
    _, _, feed = _feed()
    with pytest.raises(ValueError, match="channel"):
        feed.push("radial", 0.0, 1.0, [])


def test_tick_clock_schedule() -> None:
    c = TickClock()
    assert c.until(3.05) == []
    due = c.until(4.02)
    assert [round(t, 6) for t, _ in due] == [3.1, 3.2, 3.3, 3.4, 3.5, 3.6, 3.7, 3.8, 3.9, 4.0]
    assert [d for _, d in due] == [False] * 9 + [True]
    assert c.until(4.05) == []  # each tick once
    # a jump back of more than a second restarts the schedule
    assert c.until(1.0) == []
    assert [(round(t, 6), d) for t, d in c.until(1.15)] == [(1.1, False)]
    # no restart for a small jump back
    assert c.until(0.9) == []
    assert [round(t, 6) for t, _ in c.until(1.25)] == [1.2]
