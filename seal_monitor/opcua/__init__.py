"""The control room's view of the seal monitors over OPC UA (asyncua; no rclpy here).

:class:`SealOpcUaServer` serves, per seal, the minimum gap, lift-off, margin, twin status and
standing alarms as variables, and the alarms as OPC UA Alarms & Conditions whose Acknowledge
and shelving methods call the node's services through an :class:`AlarmBackend` (the ROS side,
``seal_monitor.ros.opcua_bridge``). Configuration: :func:`load_config`; see docs/opcua.md.
"""

from __future__ import annotations

from .config import (
    DEFAULT_SEVERITY,
    POLICIES,
    CertUserEntry,
    OpcUaConfig,
    SealEntry,
    SecurityConfig,
    UserEntry,
    load_config,
    parse_config,
)
from .errors import ConfigError, OpcUaError
from .passwords import hash_password, verify_password
from .records import (
    AlarmBackend,
    AlarmEventNote,
    AlarmRecord,
    DiagUpdate,
    GapUpdate,
    ServiceAnswer,
    StateUpdate,
)
from .server import SealOpcUaServer

__all__ = [
    "SealOpcUaServer", "OpcUaConfig", "SealEntry", "SecurityConfig", "UserEntry",
    "CertUserEntry", "load_config", "parse_config", "POLICIES", "DEFAULT_SEVERITY",
    "OpcUaError", "ConfigError", "hash_password", "verify_password", "AlarmBackend",
    "AlarmRecord", "GapUpdate", "StateUpdate", "DiagUpdate", "AlarmEventNote",
    "ServiceAnswer",
]
