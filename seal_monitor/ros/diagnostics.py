"""The node's /diagnostics: the twin layer's composable tasks
(:mod:`seal_monitor.twin.diagnostics`, shared with the offline ``analyze``, which writes the
same array into its result bag) run once per period and wrapped into
``diagnostic_msgs/DiagnosticArray``.

As ``diagnostic_updater`` composes per-channel tasks into one status array, the node's array
is :func:`~seal_monitor.twin.diagnostics.standard_tasks`: a status per input channel and one
for the twin, into which this module's :meth:`NodeDiagnostics.values` (what only the node
knows: state file, QoS, executor load, CPU, uptime) go as the twin's extra task.

``cpu_s`` is the CPU time [s] of this seal's own executor callbacks (``time.thread_time()``
around each: the input blocks' queueing and the twin's processing in the subscription and
backlog callbacks, publishing the outputs, the staleness tick, the clock watchdog and
/diagnostics itself) since the previous array;
``cpu_percent`` is that over the wall time of the same window. It leaves out what runs
outside the callbacks: the executor's wait and dispatch, DDS's own threads (discovery,
receive), the deserialisation the executor does before calling a subscription, the alarm
services and parameter callbacks (short, operator-driven), and start-up.
With several seals in one process (``seal-monitor node --seals``) each seal's values are its
own, so the sum over the seals is the process's callback CPU.
"""

from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..twin.diagnostics import ERROR, CompositeTask, DiagnosticTask, compose, standard_tasks
from ..twin.monitor import SealMonitor
from .messages import fill

__all__ = ["diagnostic_status", "diagnostic_array", "NodeDiagnostics"]


def diagnostic_status(s: dict[str, Any]) -> DiagnosticStatus:
    """One ``DiagnosticStatus`` from its dict (level as one byte, values as key/value text)."""
    st = DiagnosticStatus(level=s["level"], name=s["name"], message=s["message"],
                          hardware_id=s["hardware_id"])
    st.values = [KeyValue(key=kv["key"], value=kv["value"]) for kv in s["values"]]
    return st


def diagnostic_array(d: dict[str, Any]) -> DiagnosticArray:
    """A ``DiagnosticArray`` from its dict (``header`` and ``status``)."""
    msg = DiagnosticArray()
    fill(msg.header, d["header"])
    msg.status = [diagnostic_status(s) for s in d["status"]]
    return msg


class NodeDiagnostics:
    """What the node adds to the twin's status, and the array once per period.

    ``t_wall0`` [s, monotonic] is when the node began to start (``uptime_s`` counts from
    it); ``callback_max_s`` [s] is the longest executor callback since the last array and
    ``cpu_s`` [s] the CPU time of the node's callbacks in that window (the node records both
    with :meth:`record_callback`).
    """

    def __init__(self, monitor: SealMonitor, node_name: str, qos_reliability: str,
                 t_wall0: float) -> None:
        self._monitor = monitor
        self._node_name = node_name
        self._qos_reliability = qos_reliability
        self._t_wall0 = t_wall0  # [s] monotonic clock when the node began to start
        self.callback_max_s = 0.0
        self.cpu_s = 0.0  # [s] thread CPU time of the callbacks in the current window
        self._window_t0 = time.monotonic()  # [s] when the current window began

    def record_callback(self, duration_s: float, cpu_s: float = 0.0) -> None:
        """An executor callback took ``duration_s`` [s] of wall time and ``cpu_s`` [s] of
        this thread's CPU time."""
        if duration_s > self.callback_max_s:
            self.callback_max_s = duration_s
        if cpu_s > 0.0:
            self.cpu_s += cpu_s

    def values(self, state_file: str, state_file_error: str) -> dict[str, Any]:
        """The node's own values in the twin's status; starts a new ``callback_max_s`` /
        ``cpu_s`` window."""
        now = time.monotonic()
        window_s = now - self._window_t0
        values = {
            "state_file": state_file or "none",
            "state_file_error": state_file_error,
            "qos_reliability": self._qos_reliability,
            "callback_max_s": self.callback_max_s,
            "cpu_s": self.cpu_s,
            "cpu_percent": 100.0 * self.cpu_s / window_s if window_s > 0.0 else 0.0,
            "uptime_s": now - self._t_wall0,
        }
        self.callback_max_s = 0.0
        self.cpu_s = 0.0
        self._window_t0 = now
        return values

    def tasks(self, state_file: str, state_file_error: str, clock_problem: str = ""
              ) -> list[DiagnosticTask]:
        """The tasks of one array: the twin layer's standard ones with the node's values
        (and, when the node clock has a problem, an ERROR in the twin's status)."""
        tasks = standard_tasks(self.values(state_file, state_file_error))
        for task in tasks:
            if isinstance(task, CompositeTask) and task.name == "twin":
                task.tasks.append(_ClockTask(clock_problem))
        return tasks

    def array(self, t_s: float, state_file: str, state_file_error: str,
              clock_problem: str = "") -> DiagnosticArray:
        """The DiagnosticArray stamped ``t_s`` [s, node clock]; starts a new window."""
        return diagnostic_array(compose(self._monitor, t_s, self._node_name,
                                        self.tasks(state_file, state_file_error,
                                                   clock_problem),
                                        reset_window=True))


class _ClockTask:
    """The node clock's health in the twin's status: ``clock_error`` ("" when fine); ERROR
    when there is one (sim time without /clock: nothing is judged)."""

    name = "clock"

    def __init__(self, problem: str) -> None:
        self.problem = problem

    def run(self, snap: Any, stat: Any) -> None:
        """The clock's value (and the ERROR)."""
        if self.problem:
            stat.merge_summary(ERROR, self.problem)
        stat.add("clock_error", self.problem)
