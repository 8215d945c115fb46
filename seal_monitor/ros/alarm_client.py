"""Call a seal_monitor node's alarm services from a shell (there is no ``ros2`` CLI on a
pip-only machine): acknowledge, reset, shelve. Discovery is waited for with a timeout."""

from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field

import rclpy
from seal_monitor_msgs.srv import AcknowledgeAlarm, ResetAlarms, ShelveAlarm

from ..twin.names import ACK_SERVICE, RESET_SERVICE, SHELVE_SERVICE

__all__ = ["SERVICES", "ALARM_NODE_NAME", "CallResult", "call", "full_name", "namespace_error"]

#: action -> (service name relative to the seal's namespace, service type)
SERVICES = {
    "ack": (ACK_SERVICE, AcknowledgeAlarm),
    "reset": (RESET_SERVICE, ResetAlarms),
    "shelve": (SHELVE_SERVICE, ShelveAlarm),
}
#: The client's node name (``_<pid>`` appended).
ALARM_NODE_NAME = "seal_monitor_alarm"


_NS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def namespace_error(ns: str) -> str:
    """Why ``ns`` is not a ROS namespace (``""``: it is): ROS name rules, checked before
    rclpy sees a name built from it (it raises with a traceback)."""
    inner = ns.strip("/")
    tokens = inner.split("/") if inner else []
    if len(ns) > 200 or any(not _NS_TOKEN.fullmatch(t) for t in tokens):
        return (f"--ns {ns[:80]!r}: not a ROS namespace (names of letters, digits and _, "
                "not starting with a digit, separated by single /)")
    return ""


def full_name(ns: str, relative: str) -> str:
    """``/train_a/k1_de`` + ``seal/gap`` -> ``/train_a/k1_de/seal/gap``."""
    ns = "/" + ns.strip("/") if ns.strip("/") else ""
    return f"{ns}/{relative}"


@dataclass
class CallResult:
    """What the node answered (or why there was no answer: ``error``)."""

    success: bool
    message: str
    alarm_ids: list[str] = field(default_factory=list)
    error: str = ""


def call(action: str, ns: str, alarm_id: str, *, duration_s: float | None = None,
         operator: str = "", timeout_s: float = 10.0,
         ros_args: list[str] | None = None) -> CallResult:
    """Call one alarm service of the node in namespace ``ns`` and wait for its answer.

    action: ack | reset | shelve (shelve needs ``duration_s`` [s]; 0 unshelves).
    timeout_s: for discovery and for the answer together [s].
    """
    if action not in SERVICES:
        return CallResult(False, "", error=f"unknown action {action!r} (ack, reset, shelve)")
    if action == "shelve":
        if duration_s is None:
            return CallResult(False, "", error="shelve needs --duration S (0 unshelves)")
        if not math.isfinite(duration_s):
            return CallResult(False, "", error=f"duration must be finite, got {duration_s}")
    if namespace_error(ns):
        return CallResult(False, "", error=namespace_error(ns))
    rel, srv_type = SERVICES[action]
    name = full_name(ns, rel)
    rclpy.init(args=[ALARM_NODE_NAME, *(ros_args or [])])
    try:
        node = rclpy.create_node(f"{ALARM_NODE_NAME}_{os.getpid()}")
        try:
            client = node.create_client(srv_type, name)
            deadline = time.monotonic() + timeout_s
            if not client.wait_for_service(timeout_sec=timeout_s):
                return CallResult(False, "", error=(
                    f"no node offers {name} (waited {timeout_s:g} s): is seal_monitor running "
                    "in that namespace, on this ROS_DOMAIN_ID?"))
            req = srv_type.Request()
            req.alarm_id = alarm_id
            req.operator_name = operator
            if action == "shelve":
                req.duration_s = float(duration_s)  # type: ignore[arg-type]
            fut = client.call_async(req)
            rclpy.spin_until_future_complete(node, fut,
                                             timeout_sec=max(deadline - time.monotonic(), 1.0))
            if not fut.done() or fut.result() is None:
                return CallResult(False, "", error=f"{name} did not answer within "
                                  f"{timeout_s:g} s")
            res = fut.result()
            return CallResult(bool(res.success), str(res.message), list(res.alarm_ids))
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
