"""A live console for one or more seals (``seal-monitor watch``: :func:`run_watch`).

Two modes. On a terminal, a status screen redrawn in place (ANSI cursor home and clear, at
most 100 columns, at most four redraws a second): per seal the newest data time and its age,
gap min/mean/max, lift-off, margin to the contact line, the twin's status from /diagnostics
and the standing alarms; below, the newest alarm events. For pipes (``--plain``, chosen
when standard output is not a terminal), one line per event or period, each under 100
columns. What is shown is rendered by the pure functions of :mod:`.watch_screen`.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import sys
import threading
import time
from collections import deque
from typing import Any, TextIO

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from seal_monitor_msgs.msg import AlarmState, GapPrediction, SealAlarm

from ..twin.names import ALARMS_TOPIC, DIAG_TOPIC, GAP_TOPIC, NODE_NAME, STATE_TOPIC
from .alarm_client import full_name, namespace_error
from .qos import latched_profile, output_profile
from .watch_screen import (
    KIND_NAMES,
    SealView,
    format_alarm,
    plain_alarm_line,
    plain_gap_line,
    plain_model_line,
    plain_state_lines,
    plain_twin_line,
    render_screen,
    screen_frame,
    stamp_s,
)

__all__ = ["CONTACT_PENDING", "KIND_NAMES", "REDRAW_PERIOD_S", "WATCH_NODE_NAME", "SealView",
           "Watcher", "contact_line_for_model", "format_alarm", "run_watch", "stamp_s"]

#: The console's node name (``_<pid>`` appended by :func:`run_watch`).
WATCH_NODE_NAME = "seal_monitor_watch"
#: Shortest time between two redraws of the screen [s].
REDRAW_PERIOD_S = 0.25
_EVENTS_KEPT = 50
_HIDE_CURSOR, _SHOW_CURSOR = "\x1b[?25l", "\x1b[?25h"

_CONTACT_LINES: dict[str, tuple[float, str]] = {}
_CONTACT_LOCK = threading.Lock()
#: The note while the contact line of a model is being computed.
CONTACT_PENDING = "contact line being computed"


def _load_contact_line(model: str) -> None:
    preset = model.split(" (", 1)[0].strip()
    try:
        from ..twin.specs import contact_gap_m

        found = (contact_gap_m(preset, ""), "")
    except Exception as exc:
        why = f"no preset {preset!r}" if preset else "no model named"
        found = (math.nan, f"contact line unknown: {why}, {type(exc).__name__}")
    with _CONTACT_LOCK:
        _CONTACT_LINES[model] = found


def contact_line_for_model(model: str, wait: bool = False) -> tuple[float, str]:
    """(contact line [m], "") of the preset that GapPrediction.model names ("n370
    (three-mass)"), or (NaN, why) when no preset of that name loads (a seal file's model:
    GapPrediction does not carry the line). Loading a model takes about a second: the first
    call starts it in a thread and returns (NaN, :data:`CONTACT_PENDING`) unless ``wait``.
    Cached per model text."""
    with _CONTACT_LOCK:
        if model in _CONTACT_LINES:
            return _CONTACT_LINES[model]
        _CONTACT_LINES[model] = (math.nan, CONTACT_PENDING)
    if wait:
        _load_contact_line(model)
    else:
        threading.Thread(target=_load_contact_line, args=(model,), daemon=True,
                         name="watch-contact-line").start()
    with _CONTACT_LOCK:
        return _CONTACT_LINES[model]


class Watcher(Node):
    """Subscribes seal/gap, seal/alarms and seal/alarm_state of each namespace and
    /diagnostics, keeps a :class:`SealView` per seal and prints (screen or plain lines)."""

    def __init__(self, namespaces: list[str], out: TextIO | None = None,
                 period_s: float = 1.0, name: str = WATCH_NODE_NAME,
                 plain: bool = True) -> None:
        super().__init__(name)
        self.out = out or sys.stdout
        self.plain = plain
        self.period_s = period_s
        many = len(namespaces) > 1
        self.views = {ns: SealView(ns, label=ns if many or ns not in ("", "/") else "seal")
                      for ns in namespaces}
        self._twin_names = {f"{full_name(ns, NODE_NAME)}: twin": ns for ns in namespaces}
        self.events: deque[str] = deque(maxlen=_EVENTS_KEPT)
        self.pending: list[str] = []
        self._shown_model: dict[str, tuple[str, str]] = {}
        rel = output_profile()
        latched = latched_profile()
        for ns, view in self.views.items():
            self.create_subscription(GapPrediction, full_name(ns, GAP_TOPIC),
                                     lambda m, v=view: self._on_gap(v, m), rel)
            self.create_subscription(SealAlarm, full_name(ns, ALARMS_TOPIC),
                                     lambda m, v=view: self._on_alarm(v, m), rel)
            self.create_subscription(AlarmState, full_name(ns, STATE_TOPIC),
                                     lambda m, v=view: self._on_state(v, m), latched)
        self.create_subscription(DiagnosticArray, DIAG_TOPIC, self._on_diag, 10)
        self.started = False
        self.dirty = True
        self._last_roll = time.monotonic()
        self._last_draw = -math.inf
        tick = min(period_s, REDRAW_PERIOD_S) if not plain else period_s
        self._timer = self.create_timer(tick, self._on_tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def say(self, text: str) -> None:
        """Print one line on the console's output (plain mode; kept for the screen's
        pre-start messages)."""
        print(text, file=self.out, flush=True)

    def label(self, view: SealView) -> str:
        """How the seal is named in each line (its namespace; "seal" for a lone root one)."""
        return view.label

    # ---------------------------------------------------------------- discovery
    def found(self) -> list[str]:
        """Namespaces whose node publishes its alarm state."""
        return [ns for ns in self.views
                if self.count_publishers(full_name(ns, STATE_TOPIC)) > 0]

    def ready(self) -> bool:
        """Every seal found and its standing alarms received (the latched topic)."""
        return all(v.state is not None for v in self.views.values())

    def start(self) -> None:
        """Print the standing alarms of every seal (plain) or the first screen, then go
        live."""
        if self.plain:
            for view in self.views.values():
                for line in plain_state_lines(view):
                    self.say(line)
        else:
            self.out.write(_HIDE_CURSOR + "\x1b[2J")
        self.started = True
        self.draw()

    def stop(self) -> None:
        """Leave the terminal as it was (cursor shown, below the last screen)."""
        if self.started and not self.plain:
            self.draw(force=True)
            self.out.write(_SHOW_CURSOR + "\n")
            self.out.flush()

    # ---------------------------------------------------------------- callbacks
    def _on_state(self, view: SealView, msg: AlarmState) -> None:
        first = view.state is None
        view.on_state(msg)
        self.dirty = True
        if self.started and self.plain and first:
            for line in plain_state_lines(view):
                self.say(line)

    def _on_alarm(self, view: SealView, msg: SealAlarm) -> None:
        view.events += 1
        line = plain_alarm_line(view.label, msg)
        self.events.append(line)
        self.dirty = True
        if self.plain:
            if self.started:
                self.say(line)
            else:
                self.pending.append(line)

    def _on_gap(self, view: SealView, msg: GapPrediction) -> None:
        view.on_gap(msg, time.monotonic())
        self.dirty = True

    def _on_diag(self, msg: DiagnosticArray) -> None:
        by_id = {v.seal_id: v for v in self.views.values() if v.seal_id}
        now = time.monotonic()
        for s in msg.status:
            ns = self._twin_names.get(s.name)
            view = self.views[ns] if ns is not None else None
            if view is None and s.name.endswith(": twin"):
                view = by_id.get(s.hardware_id)
            if view is None:
                continue
            if view.on_twin_status(s.level, s.message, now):
                self.dirty = True
                if self.started and self.plain:
                    self.say(plain_twin_line(view))

    # ---------------------------------------------------------------- periodic
    def _resolve_models(self) -> None:
        for view in self.views.values():
            if not view.model:
                continue
            view.contact_line_m, view.contact_note = contact_line_for_model(view.model)
            # said when first seen, and again once the contact line is known
            key = (view.seal_id, view.model, view.contact_note == CONTACT_PENDING)
            if self._shown_model.get(view.ns) != key:
                self._shown_model[view.ns] = key
                if self.plain and self.started:
                    self.say(plain_model_line(view))

    def _on_tick(self) -> None:
        if not self.started:
            return
        now = time.monotonic()
        self._resolve_models()
        if self.plain:
            for line in self.pending:
                self.say(line)
            self.pending.clear()
            for view in self.views.values():
                self.say(plain_gap_line(view, view.roll(), now))
            return
        if now - self._last_roll >= self.period_s - 1e-3:
            self._last_roll = now
            for view in self.views.values():
                view.roll()  # an empty period keeps the last window on screen (age shows it)
            self.dirty = True
        self.draw()

    def draw(self, force: bool = False) -> None:
        """Redraw the screen (screen mode) when something changed, at most every
        REDRAW_PERIOD_S, and at least once a second (the data age)."""
        if self.plain or not self.started:
            return
        now = time.monotonic()
        due = self.dirty or now - self._last_draw >= 1.0
        if not force and (not due or now - self._last_draw < REDRAW_PERIOD_S - 1e-3):
            return
        size = shutil.get_terminal_size((100, 40))
        lines = render_screen(list(self.views.values()), now, list(self.events),
                              wall_s=time.time(), width=size.columns, height=size.lines - 1)
        self.out.write(screen_frame(lines))
        self.out.flush()
        self._last_draw = now
        self.dirty = False


def _use_plain(out: TextIO) -> bool:
    try:
        tty = out.isatty()
    except (AttributeError, ValueError):
        tty = False
    return not tty or os.environ.get("TERM", "") in ("", "dumb")


def run_watch(namespaces: list[str], *, timeout_s: float, duration_s: float, period_s: float,
              ros_args: list[str] | None = None, plain: bool | None = None) -> int:
    """Watch the seals' nodes in ``namespaces`` until SIGINT/SIGTERM or for ``duration_s``
    [s] (0: until stopped); gap statistics over every ``period_s`` [s]. ``plain``: scrolling
    lines (None: when standard output is not a terminal), else the status screen. Returns 1
    when a node was not found within ``timeout_s`` [s], 2 for a namespace that is not a ROS
    name, else 0."""
    bad = [err for err in map(namespace_error, namespaces) if err]
    if bad:  # before rclpy sees the names (it raises with a traceback)
        print(f"seal-monitor watch: {bad[0]}", file=sys.stderr)
        return 2
    stop: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)

    out = sys.stdout
    plain = _use_plain(out) if plain is None else plain
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=[WATCH_NODE_NAME, *(ros_args or [])],
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Watcher(namespaces, out=out, period_s=period_s,
                       name=f"{WATCH_NODE_NAME}_{os.getpid()}", plain=plain)
        deadline = time.monotonic() + timeout_s
        while not stop and not node.ready() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        missing = [ns for ns in namespaces if ns not in node.found()]
        if missing and not stop:
            print(f"seal-monitor watch: no seal_monitor node found in {', '.join(missing)} "
                  f"within {timeout_s:g} s (namespace, ROS_DOMAIN_ID?)", file=sys.stderr)
            return 1
        node.start()
        end = time.monotonic() + duration_s if duration_s > 0 else float("inf")
        try:
            while not stop and time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
        finally:
            node.stop()
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
