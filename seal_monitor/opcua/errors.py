"""The OPC UA layer's one error type.

Everything :mod:`seal_monitor.opcua` raises on purpose derives from :class:`OpcUaError`;
:class:`ConfigError` is also a ``ValueError`` (a bad configuration file is a bad value).
"""

from __future__ import annotations

__all__ = ["OpcUaError", "ConfigError"]


class OpcUaError(Exception):
    """Base of the errors the OPC UA server layer raises."""


class ConfigError(OpcUaError, ValueError):
    """The OPC UA configuration file is unusable (the message names the key and why)."""
