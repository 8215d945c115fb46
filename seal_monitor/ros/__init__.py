"""The ROS layer: everything that imports rclpy lives here (layer: ros -> twin -> physics,
beside bags/, which it does not import; the commands reach rclpy only through this package
and compose it with the bag layer, as ``seal-monitor replay`` does).

- :mod:`.node`: the live node (``SealMonitorNode``, ``main``), a thin adapter over the
  twin's monitor, with its collaborators :mod:`.params` (declare, validate in on_set, apply
  in post_set), :mod:`.qos` (the profiles), :mod:`.services` (the alarm services),
  :mod:`.diagnostics` (the DiagnosticArray) and :mod:`.state_file`;
- :mod:`.watch`, :mod:`.alarm_client`, :mod:`.demo`: the consoles (``seal-monitor watch``,
  ``alarm``, ``demo``);
- :mod:`.replay`: publishing a bag into the graph (``seal-monitor replay``);
- :mod:`.env`: an isolated DDS environment for tests and the demo (no rclpy).

Importing this package imports nothing heavy: each name below is loaded from its module on
first use, so ``seal_monitor.ros.env`` stays usable without rclpy.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module (relative to this package) that defines it
_EXPORTS = {
    "RosError": "errors", "StartupError": "errors",
    "SealMonitorNode": "node", "main": "node", "run_nodes": "node",
    "load_plant": "plant", "publish": "replay", "NoSubscribers": "replay",
    "NodeParameters": "params", "PARAMS": "params", "Param": "params",
    "AlarmServices": "services", "NodeDiagnostics": "diagnostics",
    "node_profiles": "qos", "AlarmStateFile": "state_file",
    "Watcher": "watch", "run_watch": "watch",
    "call": "alarm_client", "CallResult": "alarm_client",
    "DemoGraph": "demo",
    "claim_domain_id": "env", "isolated_dds_env": "env", "DomainClaim": "env",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
