"""The node's three alarm services: ``seal/alarm/acknowledge``, ``seal/alarm/reset`` and
``seal/alarm/shelve`` (names in :mod:`seal_monitor.twin.names`).

Each handler stamps the request with the current measurement time, lets the alarm manager
answer (success, message, alarm ids changed) and hands the events it produced to the node to
publish. A request never raises in the node: a bad one is answered with the reason. Every
request is logged with what it carried and the answer; whatever a request carried is cut to
:data:`~seal_monitor.twin.alarms.manage.MAX_ECHO_CHARS` characters before it is echoed (in
the answer or the log). Shelving a DANGER is refused unless the node was started with
``allow_runtime_weakening:=true``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from rclpy.node import Node
from seal_monitor_msgs.srv import AcknowledgeAlarm, ResetAlarms, ShelveAlarm

from ..twin.alarms import AlarmEvent, AlarmLevel, AlarmManager, ManagementResult
from ..twin.alarms.manage import clip_text
from ..twin.names import ACK_SERVICE, RESET_SERVICE, SHELVE_SERVICE

#: The longest answer message sent back [characters] (it may list the known alarm ids).
MAX_MESSAGE_CHARS = 4096

__all__ = ["AlarmServices"]


class AlarmServices:
    """Creates the alarm services on ``node``, answered by ``alarms``.

    meas_now: the current measurement time [s]; publish: called with the events of every
    answered request (also none), to publish them and the new alarm state;
    allow_weakening: shelving a DANGER is allowed.
    """

    def __init__(self, node: Node, alarms: AlarmManager, meas_now: Callable[[], float],
                 publish: Callable[[Iterable[AlarmEvent]], None],
                 allow_weakening: bool = False) -> None:
        self._alarms = alarms
        self._meas_now = meas_now
        self._publish = publish
        self._log = node.get_logger()
        self.allow_weakening = allow_weakening
        self.services = [
            node.create_service(AcknowledgeAlarm, ACK_SERVICE, self.acknowledge),
            node.create_service(ResetAlarms, RESET_SERVICE, self.reset),
            node.create_service(ShelveAlarm, SHELVE_SERVICE, self.shelve),
        ]

    def _answer(self, res: Any, response: Any) -> Any:
        response.success = bool(res.success)
        response.message = _cut(res.message)
        response.alarm_ids = list(res.alarm_ids)
        self._publish(res.events)
        return response

    def _call(self, what: str, request: Any, response: Any,
              call: Callable[[str, float, str], Any]) -> Any:
        try:
            aid = str(request.alarm_id).strip()
            if not aid:
                response.success = False
                response.message = "alarm_id is empty (give an alarm id or 'all')"
            else:
                self._answer(call(aid, self._meas_now(), request.operator_name), response)
        except Exception as exc:  # a bad request must not kill the node
            response.success = False
            response.message = _cut(f"request failed: {exc!r}")
        carried = f"alarm_id={clip_text(request.alarm_id)}, operator=" \
                  f"{clip_text(request.operator_name)}"
        if what == "shelve":
            carried += f", duration_s={clip_text(request.duration_s)}"
        line = (f"operator {what}: {carried}: {'done' if response.success else 'refused'}: "
                f"{clip_text(response.message, 300)}")
        # (rclpy refuses two severities from one call site: one call each)
        if response.success:
            self._log.info(line)
        else:
            self._log.warning(line)
        return response

    def acknowledge(self, request: Any, response: Any) -> Any:
        """``seal/alarm/acknowledge``: ``alarm_id`` or "all", ``operator_name``."""
        return self._call("acknowledge", request, response, self._alarms.acknowledge)

    def reset(self, request: Any, response: Any) -> Any:
        """``seal/alarm/reset``: latched alarms whose condition returned."""
        return self._call("reset", request, response, self._alarms.reset)

    def shelve(self, request: Any, response: Any) -> Any:
        """``seal/alarm/shelve``: for ``duration_s`` [s]; 0 unshelves. A DANGER only with
        ``allow_weakening``."""
        d = request.duration_s
        mgr = self._alarms
        if d == 0.0:
            return self._call("unshelve", request, response, mgr.unshelve)

        def shelve(aid: str, t: float, op: str) -> Any:
            if not self.allow_weakening and _is_danger(aid):
                return ManagementResult(
                    False, f"{clip_text(aid)}: a DANGER cannot be shelved here (it weakens "
                           "protection); start the node with allow_runtime_weakening:=true "
                           "to allow it")
            return mgr.shelve(aid, d, t, op)
        return self._call("shelve", request, response, shelve)


def _is_danger(alarm_id: str) -> bool:
    parts = alarm_id.split(".")
    return len(parts) >= 2 and parts[1] == AlarmLevel.DANGER.name


def _cut(text: str) -> str:
    if len(text) <= MAX_MESSAGE_CHARS:
        return text
    return f"{text[:MAX_MESSAGE_CHARS]}... ({len(text)} characters)"
