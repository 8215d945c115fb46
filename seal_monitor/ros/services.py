"""The node's three alarm services: ``seal/alarm/acknowledge``, ``seal/alarm/reset`` and
``seal/alarm/shelve`` (names in :mod:`seal_monitor.twin.names`).

Each handler stamps the request with the current measurement time, lets the alarm manager
answer (success, message, alarm ids changed) and hands the events it produced to the node to
publish. A request never raises in the node: a bad one is answered with the reason.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from rclpy.node import Node
from seal_monitor_msgs.srv import AcknowledgeAlarm, ResetAlarms, ShelveAlarm

from ..twin.alarms import AlarmEvent, AlarmManager
from ..twin.names import ACK_SERVICE, RESET_SERVICE, SHELVE_SERVICE

__all__ = ["AlarmServices"]


class AlarmServices:
    """Creates the alarm services on ``node``, answered by ``alarms``.

    meas_now: the current measurement time [s]; publish: called with the events of every
    answered request (also none), to publish them and the new alarm state.
    """

    def __init__(self, node: Node, alarms: AlarmManager, meas_now: Callable[[], float],
                 publish: Callable[[Iterable[AlarmEvent]], None]) -> None:
        self._alarms = alarms
        self._meas_now = meas_now
        self._publish = publish
        self.services = [
            node.create_service(AcknowledgeAlarm, ACK_SERVICE, self.acknowledge),
            node.create_service(ResetAlarms, RESET_SERVICE, self.reset),
            node.create_service(ShelveAlarm, SHELVE_SERVICE, self.shelve),
        ]

    def _answer(self, res: Any, response: Any) -> Any:
        response.success = bool(res.success)
        response.message = res.message
        response.alarm_ids = list(res.alarm_ids)
        self._publish(res.events)
        return response

    def _call(self, request: Any, response: Any, call: Callable[[str, float, str], Any]) -> Any:
        try:
            aid = str(request.alarm_id).strip()
            if not aid:
                response.success = False
                response.message = "alarm_id is empty (give an alarm id or 'all')"
                return response
            return self._answer(call(aid, self._meas_now(), request.operator_name), response)
        except Exception as exc:  # a bad request must not kill the node
            response.success = False
            response.message = f"request failed: {exc!r}"
            return response

    def acknowledge(self, request: Any, response: Any) -> Any:
        """``seal/alarm/acknowledge``: ``alarm_id`` or "all", ``operator_name``."""
        return self._call(request, response, self._alarms.acknowledge)

    def reset(self, request: Any, response: Any) -> Any:
        """``seal/alarm/reset``: latched alarms whose condition returned."""
        return self._call(request, response, self._alarms.reset)

    def shelve(self, request: Any, response: Any) -> Any:
        """``seal/alarm/shelve``: for ``duration_s`` [s]; 0 unshelves."""
        d = request.duration_s
        mgr = self._alarms
        if d == 0.0:
            return self._call(request, response, mgr.unshelve)
        return self._call(request, response, lambda aid, t, op: mgr.shelve(aid, d, t, op))
